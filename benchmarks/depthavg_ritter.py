"""Ritter dam break on a 500 × 400 raster: runout against ANUGA and landlab's OverlandFlow.

The same problem for every code: cells of 0.05 m, x from −10 to 15 m and y from 0 to
20 m, water 1 m deep for x < 0 and a dry bed beyond, walls all round, frictionless,
t = 2 s (the front reaches x ≈ 12.5 m and the rarefaction x ≈ −6.3 m, so the walls
are never touched). Reported per run: wall time (best of ``--repeat``, compilation
excluded and reported apart), steps, cell updates per second (cells × steps / wall
time; ANUGA counts its triangles) and the relative L1 error of the depth against
Ritter's solution. ANUGA (``pip install anuga``) runs its DE0 algorithm on a
``rectangular_cross`` mesh of the same cells (4 triangles each).

Run: ``python benchmarks/depthavg_ritter.py [--repeat 3] [--skip-anuga]``; the table
is printed and written to ``benchmarks/results/depthavg_ritter.json`` with a chart.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from landlab import RasterModelGrid

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # runout from this tree

from runout.bench import best_of, speed_accuracy_chart
from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import ritter
from runout.rheology import Frictionless

NX, NY, DX = 500, 400, 0.05
X0, T_END, H0 = -10.0, 2.0, 1.0
RESULTS = Path(__file__).parent / "results"


def l1_error(x: np.ndarray, h: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Relative L1 error of depths ``h`` at positions ``x`` against Ritter at ``T_END``."""
    exact, _ = ritter(x, T_END, H0)
    w = np.ones_like(h) if weights is None else weights
    return float((np.abs(h - exact) * w).sum() / (exact * w).sum())


def _runout_grid() -> RasterModelGrid:
    grid = RasterModelGrid((NY + 2, NX + 2), xy_spacing=DX, xy_of_lower_left=(X0 - DX / 2, -DX / 2))
    grid.add_zeros("topographic__elevation", at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    core = grid.core_nodes
    h[core[grid.x_of_node[core] < 0.0]] = H0
    return grid


def run_runout(order: int, threads: int, repeat: int) -> dict:
    """Our solver at one order and thread count."""
    # compile (and warm the cache) on a small grid first, so that the timing is run time
    start = time.perf_counter()
    small = RasterModelGrid((12, 12), xy_spacing=DX)
    small.add_zeros("topographic__elevation", at="node")
    small.add_zeros("flow__thickness", at="node")[66] = 1.0
    DepthAveragedFlow(small, Frictionless(), order=order, threads=threads).run_until(0.05)
    compile_s = time.perf_counter() - start

    def once():
        grid = _runout_grid()
        flow = DepthAveragedFlow(grid, Frictionless(), order=order, cfl=0.45, threads=threads,
                                 wet_threshold=1e-6)  # fmt: skip
        flow.run_until(T_END)
        return grid, flow

    timing = best_of(once, repeat)
    grid, flow = timing.result
    core = grid.core_nodes
    err = l1_error(grid.x_of_node[core], grid.at_node["flow__thickness"][core])
    cells = NX * NY
    return {
        "code": "runout",
        "label": f"runout order {order}, {threads} thread{'s' if threads > 1 else ''}",
        "order": order,
        "threads": threads,
        "wall_time": timing.best,
        "wall_times": timing.all,
        "first_call_compile_s": compile_s,
        "steps": flow.steps,
        "cells": cells,
        "updates_per_s": cells * flow.steps / timing.best,
        "error": err,
        "mass_imbalance": flow.mass_balance()["imbalance"],
    }


def run_anuga(repeat: int) -> dict:
    """ANUGA's DE0 on the same cells (rectangular_cross mesh)."""
    import anuga

    def once():
        domain = anuga.rectangular_cross_domain(NX, NY, len1=NX * DX, len2=NY * DX,
                                                origin=(X0, 0.0))  # fmt: skip
        domain.set_flow_algorithm("DE0")
        domain.set_store(False)
        domain.set_quantity("elevation", 0.0)
        domain.set_quantity("friction", 0.0)
        domain.set_quantity("stage", lambda x, y: np.where(x < 0.0, H0, 0.0))
        wall = anuga.Reflective_boundary(domain)
        domain.set_boundary({"left": wall, "right": wall, "top": wall, "bottom": wall})
        steps = 0
        for _ in domain.evolve(yieldstep=T_END, finaltime=T_END):
            steps = domain.number_of_steps
        return domain, steps

    timing = best_of(once, repeat)
    domain, steps = timing.result
    stage = domain.quantities["stage"].centroid_values
    bed = domain.quantities["elevation"].centroid_values
    x = domain.centroid_coordinates[:, 0]
    area = domain.areas
    err = l1_error(x, stage - bed, area)
    triangles = len(area)
    return {
        "code": "anuga",
        "label": "ANUGA DE0, 1 process",
        "threads": 1,
        "wall_time": timing.best,
        "wall_times": timing.all,
        "steps": int(steps),
        "cells": triangles,
        "updates_per_s": triangles * steps / timing.best,
        "error": err,
    }


def run_overland(repeat: int) -> dict:
    """landlab's OverlandFlow (de Almeida local inertial) with n = 0."""
    from landlab.components import OverlandFlow

    def once():
        grid = RasterModelGrid((NY + 2, NX + 2), xy_spacing=DX,
                               xy_of_lower_left=(X0 - DX / 2, -DX / 2))  # fmt: skip
        grid.add_zeros("topographic__elevation", at="node")
        depth = grid.add_zeros("surface_water__depth", at="node")
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
        core = grid.core_nodes
        depth[core[grid.x_of_node[core] < 0.0]] = H0
        flow = OverlandFlow(grid, mannings_n=0.0, steep_slopes=True)
        t, steps = 0.0, 0
        while t < T_END:
            dt = min(flow.calc_time_step(), T_END - t)
            flow.run_one_step(dt=dt)
            t += dt
            steps += 1
        return grid, steps

    timing = best_of(once, repeat)
    grid, steps = timing.result
    core = grid.core_nodes
    err = l1_error(grid.x_of_node[core], grid.at_node["surface_water__depth"][core])
    return {
        "code": "overlandflow",
        "label": "landlab OverlandFlow",
        "threads": 1,
        "wall_time": timing.best,
        "wall_times": timing.all,
        "steps": steps,
        "cells": NX * NY,
        "updates_per_s": NX * NY * steps / timing.best,
        "error": err,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--skip-anuga", action="store_true")
    args = parser.parse_args()
    rows = []
    for order in (1, 2):
        for threads in (1, 2):
            rows.append(run_runout(order, threads, args.repeat))
            print(rows[-1]["label"], f"{rows[-1]['wall_time']:.2f} s", flush=True)
    rows.append(run_overland(args.repeat))
    print(rows[-1]["label"], f"{rows[-1]['wall_time']:.2f} s", flush=True)
    if not args.skip_anuga:
        try:
            rows.append(run_anuga(1))
            print(rows[-1]["label"], f"{rows[-1]['wall_time']:.2f} s", flush=True)
        except ImportError:
            print("ANUGA not installed (pip install anuga): skipped")
    print()
    print(f"{'code':36s} {'wall s':>8s} {'steps':>6s} {'updates/s':>11s} {'L1 err':>8s}")
    for r in rows:
        print(f"{r['label']:36s} {r['wall_time']:8.2f} {r['steps']:6d} "
              f"{r['updates_per_s']:11.3e} {r['error']:8.4f}")  # fmt: skip
    anuga_row = next((r for r in rows if r["code"] == "anuga"), None)
    overland = next(r for r in rows if r["code"] == "overlandflow")
    targets = {}
    for r in rows:
        if r["code"] != "runout":
            continue
        key = r["label"]
        targets[key] = {"updates_vs_overlandflow": r["updates_per_s"] / overland["updates_per_s"]}
        if anuga_row:
            targets[key]["time_fraction_of_anuga"] = r["wall_time"] / anuga_row["wall_time"]
            targets[key]["error_ratio_to_anuga"] = r["error"] / anuga_row["error"]
    print()
    for key, t in targets.items():
        print(key, {k: round(v, 4) for k, v in t.items()})
    RESULTS.mkdir(exist_ok=True)
    meta = {
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "problem": __doc__.splitlines()[0],
    }
    (RESULTS / "depthavg_ritter.json").write_text(
        json.dumps({"meta": meta, "rows": rows, "targets": targets}, indent=1, default=float)
    )
    speed_accuracy_chart(rows, RESULTS / "depthavg_ritter.png",
                         title="Ritter dam break, 500 × 400 cells, t = 2 s")  # fmt: skip


if __name__ == "__main__":
    main()
