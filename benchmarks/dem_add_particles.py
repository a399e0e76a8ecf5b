"""Cost of adding a few particles to a large DEM scene (issue 13, item 4), as ratios.

Scene: N spheres (radius 0.01 m) on a cubic lattice (spacing 2.5 R) on a plane, after one
step (so that a neighbour list and its cell grid exist). Timed: ``add_particles`` of 10
spheres above the packing, repeated (each batch higher than the last, so none overlaps),
median of ``--repeats`` batches, for N = 1e4 and 1e5. The same is run in a subprocess for
every source tree given (the current one and ``--baseline`` trees, e.g. an older commit),
so the numbers compare on one machine at one time.

Run from the repository root::

    git archive <commit> runout | tar -x -C /tmp/base
    python benchmarks/dem_add_particles.py --baseline /tmp/base

Results: ``benchmarks/results/dem_add_particles.json`` and a table on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
import numpy as np
import runout
from runout.dem import LinearSpringDashpot, Plane, Simulation

mat = LinearSpringDashpot(normal_stiffness=1e5, damping_ratio=0.3, friction=0.5)
out = {}
for n in [int(a) for a in sys.argv[2].split(",")]:
    side = round(n ** (1 / 3))
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    g = g * 0.025 + 0.0125
    sim = Simulation(dim=3, dt=1e-5)
    sim.add_particles(g, 0.01, density=2500.0, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.step(1)
    top = side * 0.025
    times = []
    for rep in range(int(sys.argv[1])):
        z = top + 0.05 + 0.03 * rep
        new = np.column_stack(
            [np.linspace(0.02, top - 0.02, 10), np.full(10, top / 2), np.full(10, z)]
        )
        t = time.perf_counter()
        sim.add_particles(new, 0.01, density=2500.0, material=mat)
        times.append(time.perf_counter() - t)
    out[str(sim.n_particles - 10 * int(sys.argv[1]))] = float(np.median(times[1:]))
out["source"] = runout.__file__
print(json.dumps(out))
"""


def run_tree(tree: Path, repeats: int, sizes: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    res = subprocess.run(
        [sys.executable, "-c", CHILD, str(repeats), sizes],
        env=env,
        cwd=tree,  # `python -c` puts the working directory first on sys.path
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", action="append", default=[], help="another source tree")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument(
        "--output", default=str(ROOT / "benchmarks" / "results" / "dem_add_particles.json")
    )
    args = ap.parse_args(argv)
    trees = {"current": ROOT, **{f"baseline {i}": Path(b) for i, b in enumerate(args.baseline)}}
    results = {name: run_tree(tree, args.repeats, args.sizes) for name, tree in trees.items()}
    sizes = [k for k in results["current"] if k != "source"]
    for name, r in results.items():
        print(f"{name}: imported {r['source']}")
    print("| tree | " + " | ".join(f"N = {n} (ms)" for n in sizes) + " | ratio N=max/N=min |")
    print("|---|" + "---|" * (len(sizes) + 1))
    for name, r in results.items():
        ms = [1e3 * r[n] for n in sizes]
        print(
            f"| {name} ({trees[name]}) | "
            + " | ".join(f"{m:.3f}" for m in ms)
            + f" | {ms[-1] / ms[0]:.2f} |"
        )
    for name in results:
        if name == "current":
            continue
        ratios = {n: results[name][n] / results["current"][n] for n in sizes}
        print(
            f"speed-up of the current tree over {name}: "
            + ", ".join(f"N = {n}: {v:.1f}x" for n, v in ratios.items())
        )
    Path(args.output).write_text(
        json.dumps(
            {"median_seconds": results, "trees": {k: str(v) for k, v in trees.items()}}, indent=2
        )
        + "\n"
    )
    print(f"written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
