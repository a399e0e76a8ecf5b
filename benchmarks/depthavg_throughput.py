"""Depth-averaged solver throughput: cell updates/s, active-set scaling, compile time.

Three measurements, each best of ``--repeat`` with compilation excluded:

1. **Fully wet grid.** 1000 × 1000 cells of 1 m, a lake 1 m deep with a 0.5 m Gaussian
   hump (so that every face carries a flux), frictionless, walls; ``--steps`` steps of a
   fixed dt in one ``run_until`` call, at first and second order on 1 and 2 threads;
   again at first order with Voellmy friction (μ = 0.2, ξ = 500 m/s², on a flat bed).
   Cell updates per second = cells × steps / wall time.
2. **Active-set scaling.** The same release (a 2 m cylinder of radius 10 m, Voellmy
   μ = 0.2, ξ = 500 m/s²) on a 20° plane, run for 20 s on a 500 × 500 and a 2000 × 2000
   raster (cells of 1 m, the release 100 m from the upper edge on both). The ratio of the
   wall times of the run (``run_until``) is the figure of merit (target ≤ 1.3); the
   construction of the component, which reads the whole map once, is reported apart.
3. **First-call compile time.** A fresh interpreter with an empty Numba cache
   (``NUMBA_CACHE_DIR`` pointed at a new directory) runs a tiny scene at each order;
   a second fresh interpreter runs it again from the cache. The cold one also counts the
   compiled versions of the stage and its passes (:data:`VERSIONS_OF`): one each.

Run from the repository root: ``python benchmarks/depthavg_throughput.py``. Results go
to ``benchmarks/results/depthavg_throughput.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from landlab import RasterModelGrid

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # runout from this tree

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Frictionless, Voellmy

RESULTS = Path(__file__).parent / "results"


def _wet_grid(n: int) -> RasterModelGrid:
    grid = RasterModelGrid((n + 2, n + 2), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    x, y = grid.x_of_node - n / 2, grid.y_of_node - n / 2
    h[grid.core_nodes] = (1.0 + 0.5 * np.exp(-(x**2 + y**2) / (0.1 * n) ** 2))[grid.core_nodes]
    return grid


def fully_wet(n: int, steps: int, order: int, threads: int, repeat: int, rheology=None) -> dict:
    """Cell updates per second on an ``n`` × ``n`` wet grid."""
    rheology = Frictionless() if rheology is None else rheology
    warm = _wet_grid(16)
    DepthAveragedFlow(warm, rheology, order=order, threads=threads).run_until(0.5)

    dt = 0.4 / (2.0 * np.sqrt(9.81 * 1.5))  # below the CFL limit at the hump's crest

    def once():
        grid = _wet_grid(n)
        flow = DepthAveragedFlow(grid, rheology, order=order, threads=threads, fixed_dt=dt)
        start = time.perf_counter()
        flow.run_until(steps * dt, stop_at_rest=False)  # one call: steps without Python
        return time.perf_counter() - start, flow.steps

    wall, taken = min(once() for _ in range(repeat))
    return {
        "case": "fully_wet",
        "rheology": type(rheology).__name__,
        "n": n,
        "order": order,
        "threads": threads,
        "steps": taken,
        "run_s": wall,
        "updates_per_s": n * n * taken / wall,
    }


def _plane(n: int) -> RasterModelGrid:
    grid = RasterModelGrid((n, n), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", -np.tan(np.radians(20.0)) * x, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, False, True)
    h[(x - 100.0) ** 2 + (y - n / 2) ** 2 < 100.0] = 2.0
    return grid


def active_set(n: int, repeat: int, order: int = 1) -> dict:
    """A small release on an ``n`` × ``n`` plane: construction and run time."""
    rheology = Voellmy(friction_coefficient=0.2, turbulence_coefficient=500.0)
    DepthAveragedFlow(_plane(60), rheology, order=order).run_until(1.0)  # compile

    def once():
        grid = _plane(n)
        start = time.perf_counter()
        flow = DepthAveragedFlow(grid, rheology, order=order)
        built = time.perf_counter()
        flow.run_until(20.0, stop_at_rest=False)
        done = time.perf_counter()
        wet = int(np.count_nonzero(grid.at_node["flow__thickness_max"] > 0.0))
        return built - start, done - built, flow.steps, wet

    runs = [once() for _ in range(repeat)]
    build, run, steps, wet = min(runs, key=lambda r: r[1])
    return {
        "case": "active_set",
        "n": n,
        "order": order,
        "construct_s": build,
        "run_s": run,
        "steps": steps,
        "cells_reached": wet,
    }


VERSIONS_OF = (
    ("_driver", "_stage"),
    ("_stage", "sweep_rows"),
    ("_mass", "_mass_row"),
    ("_measures", "measure_row"),
    ("_active", "update_active"),
)
"""Functions (module of :mod:`runout.depthavg`, name) whose compiled versions the cold run
counts: one each, whatever the order (Numba compiles a function once per literal
argument; the time loop once passed the literals True and False as the stage flags and
compiled the whole stage twice)."""

COMPILE_SNIPPET = f"""
import time
start = time.perf_counter()
import importlib
import numpy as np
from landlab import RasterModelGrid
from runout.depthavg import DepthAveragedFlow
from runout.rheology import Voellmy
imported = time.perf_counter()
for order in (1, 2):
    grid = RasterModelGrid((20, 20), xy_spacing=1.0)
    grid.add_field("topographic__elevation", -0.3 * grid.x_of_node, at="node")
    grid.add_zeros("flow__thickness", at="node")[grid.core_nodes[:40]] = 1.0
    DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.2, turbulence_coefficient=500.0),
                      order=order).run_until(2.0)
done = time.perf_counter()
for module, name in {VERSIONS_OF!r}:
    f = getattr(importlib.import_module("runout.depthavg." + module), name)
    print("versions", name, len(f.signatures))
print(imported - start, done - imported)
"""


def compile_time() -> dict:
    """First call with an empty Numba cache, then from the cache, each in a fresh process."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(root))
        out = {}
        for key in ("cold", "cached"):
            res = subprocess.run([sys.executable, "-c", COMPILE_SNIPPET], env=env,
                                 capture_output=True, text=True, check=True)  # fmt: skip
            imp, first = (float(v) for v in res.stdout.split()[-2:])
            out[key] = {"import_s": imp, "first_runs_s": first}
            if key == "cold":
                out["compiled_versions"] = {
                    name: int(n)
                    for _, name, n in (
                        line.split() for line in res.stdout.splitlines()
                        if line.startswith("versions")
                    )
                }  # fmt: skip
    return {"case": "compile", **out}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--n", type=int, default=1000, help="side of the fully wet grid")
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--small", type=int, default=500)
    parser.add_argument("--large", type=int, default=2000)
    parser.add_argument("--skip-compile", action="store_true")
    args = parser.parse_args()
    rows = []
    if not args.skip_compile:
        rows.append(compile_time())
        c = rows[-1]
        print(f"compile: cold {c['cold']['first_runs_s']:.1f} s, "
              f"cached {c['cached']['first_runs_s']:.2f} s (import {c['cold']['import_s']:.1f} s); "
              f"compiled versions {c['compiled_versions']}",
              flush=True)  # fmt: skip
        twice = {k: v for k, v in c["compiled_versions"].items() if v != 1}
        if twice:
            print(f"WARNING: compiled more than once (literal arguments?): {twice}", flush=True)
    for order in (1, 2):
        for threads in (1, 2):
            r = fully_wet(args.n, args.steps, order, threads, args.repeat)
            rows.append(r)
            print(f"fully wet {args.n}^2 order {order} threads {threads}: "
                  f"{r['updates_per_s'] / 1e6:.1f} M cell updates/s", flush=True)  # fmt: skip
    voellmy = Voellmy(friction_coefficient=0.2, turbulence_coefficient=500.0)
    for threads in (1, 2):
        r = fully_wet(args.n, args.steps, 1, threads, args.repeat, voellmy)
        rows.append(r)
        print(f"fully wet {args.n}^2 Voellmy order 1 threads {threads}: "
              f"{r['updates_per_s'] / 1e6:.1f} M cell updates/s", flush=True)  # fmt: skip
    small = active_set(args.small, args.repeat)
    large = active_set(args.large, args.repeat)
    rows += [small, large]
    ratio = large["run_s"] / small["run_s"]
    for r in (small, large):
        print(f"active set {r['n']}^2: run {r['run_s']:.2f} s, build {r['construct_s']:.2f} s")
    print(f"active-set ratio (run time, large/small): {ratio:.3f}", flush=True)
    RESULTS.mkdir(exist_ok=True)
    meta = {
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "active_set_ratio": ratio,
    }
    path = RESULTS / "depthavg_throughput.json"
    path.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1, default=float))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
