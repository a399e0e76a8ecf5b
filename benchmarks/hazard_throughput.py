"""Ensemble throughput: scenarios per minute on 1 and 2 dask workers, dask's overhead.

Runs the demo scene at a coarse resolution (``terrain.coarsen``) over a Latin-hypercube
sample of the Voellmy friction coefficient, in this process (the reference, no dask)
and on LocalClusters of 1 and 2 process workers, each into a fresh folder. The Numba
cache is warmed once in the parent first (its time is printed). On each cluster the
workers then load the cached kernels (``client.run(warm_cache)``, timed apart: a fixed
cost per worker and ensemble, not per scenario) before the scenarios are timed. The
overhead per scenario is (wall time on one worker − the in-process wall time) /
scenarios; cluster start-up and the workers' warm-up are reported apart.

    python benchmarks/hazard_throughput.py [--n 16] [--coarsen 4]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from runout.hazard import Ensemble, warm_cache
from runout.hazard._client import WORKER_ENV


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16)
    parser.add_argument("--coarsen", type=int, default=4)
    args = parser.parse_args()
    t0 = time.perf_counter()
    warm = warm_cache()
    print(f"numba cache warm-up in the parent: {warm:.1f} s (once per ensemble)")

    def ensemble():
        return Ensemble(
            "demo",
            sample={"rheology.friction_coefficient": (0.12, 0.25)},
            n=args.n,
            seed=1,
            overrides=[f"terrain.coarsen={args.coarsen}"],
        )

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        recs = ensemble().run(None, directory=Path(tmp) / "serial")
        serial = time.perf_counter() - start
        rows["in-process"] = (serial, 0.0, sum(float(r["wall_time"]) for r in recs), 0.0)
        for workers in (1, 2):
            start = time.perf_counter()
            with (
                LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                             dashboard_address=None, env=dict(WORKER_ENV)) as cluster,
                Client(cluster) as client,
            ):  # fmt: skip
                client.wait_for_workers(workers)
                startup = time.perf_counter() - start
                start = time.perf_counter()
                client.run(warm_cache)
                warmup = time.perf_counter() - start
                start = time.perf_counter()
                recs = ensemble().run(client, directory=Path(tmp) / f"w{workers}")
                wall = time.perf_counter() - start
            runs = sum(float(r["wall_time"]) for r in recs)
            rows[f"{workers} worker(s)"] = (wall, startup, runs, warmup)
            assert all(r["status"] == "complete" for r in recs)
    n = args.n
    print(f"demo scene, coarsen={args.coarsen}, {n} scenarios")
    print(
        f"{'':14s} {'wall s':>8s} {'startup s':>10s} {'warm-up s':>10s} {'scen/min':>9s} "
        f"{'sum of runs s':>14s}"
    )
    for name, (wall, startup, total, warmup) in rows.items():
        print(
            f"{name:14s} {wall:8.2f} {startup:10.2f} {warmup:10.2f} {60 * n / wall:9.1f} "
            f"{total:14.2f}"
        )
    w1, w2 = rows["1 worker(s)"][0], rows["2 worker(s)"][0]
    print(f"speed-up 2 vs 1 worker: {w1 / w2:.2f}x")
    print(f"dask overhead per scenario (1 worker vs in-process): {(w1 - serial) / n:.3f} s")
    print(f"total benchmark time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
