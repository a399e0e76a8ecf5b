"""Convergence of the depth-averaged solver: error and cost at several resolutions.

Three exact solutions, each at first and second order, on one-cell-wide channels:

* **Ritter** dam break (flat, frictionless, h0 = 1 m, t = 1 s, 20 m): L1 depth error.
* **Mangeney et al. (2000)** dam break on a 30° plane with 20° Coulomb friction (t = 1 s,
  slope-parallel coordinates, 30 m): L1 depth error away from the upslope wall.
* A **smooth periodic wave** (h = 1 + 0.2 sin(2πx/10), at rest, t = 1 s, before it
  breaks): self-convergence, the L1 gap between successive resolutions with the finer
  run averaged onto the coarser cells.

Printed and written to ``benchmarks/results/depthavg_convergence.json``: per case, order
and resolution, the error, the wall time of the run (compilation excluded) and the
observed order ``log2(e_n / e_2n)``; the chart ``depthavg_convergence.png`` shows error
against wall time for each sweep.

Run from the repository root: ``python benchmarks/depthavg_convergence.py``.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from landlab import RasterModelGrid

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # runout from this tree

from runout.bench import speed_accuracy_chart
from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import mangeney, ritter
from runout.rheology import Coulomb, Frictionless

RESULTS = Path(__file__).parent / "results"


def _channel(n: int, length: float, x0: float, slope: float = 0.0, looped: bool = False):
    c = math.cos(math.radians(slope))
    dx = length / n * c
    grid = RasterModelGrid((3, n + 2), xy_spacing=dx, xy_of_lower_left=(x0 * c - 0.5 * dx, 0.0))
    grid.add_field(
        "topographic__elevation", -grid.x_of_node * math.tan(math.radians(slope)), at="node"
    )
    grid.add_zeros("flow__thickness", at="node")
    if looped:
        grid.set_looped_boundaries(False, True)
        grid.status_at_node[grid.nodes_at_top_edge] = grid.BC_NODE_IS_CLOSED
        grid.status_at_node[grid.nodes_at_bottom_edge] = grid.BC_NODE_IS_CLOSED
    else:
        # walls, but open at the downslope end of an inclined channel
        grid.set_closed_boundaries_at_grid_edges(slope == 0.0, True, True, True)
    return grid


def _row(grid: RasterModelGrid, name: str) -> np.ndarray:
    return grid.at_node[name].reshape(grid.shape)[1, 1:-1].copy()


def _run(grid, rheology, order: int) -> float:
    flow = DepthAveragedFlow(grid, rheology, order=order, cfl=0.45, wet_threshold=1e-6)
    start = time.perf_counter()
    flow.run_until(1.0, stop_at_rest=False)
    return time.perf_counter() - start


def ritter_case(n: int, order: int) -> tuple[float, float]:
    grid = _channel(n, 20.0, -10.0)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core & (grid.x_of_node < 0.0)] = 1.0
    wall = _run(grid, Frictionless(), order)
    x = grid.x_of_node.reshape(grid.shape)[1, 1:-1]
    exact, _ = ritter(x, 1.0, 1.0)
    h = _row(grid, "flow__thickness")
    return float(np.abs(h - exact).sum() / exact.sum()), wall


def mangeney_case(n: int, order: int, slope: float = 30.0, friction: float = 20.0):
    grid = _channel(n, 30.0, -15.0, slope=slope)
    xi = grid.x_of_node / math.cos(math.radians(slope))
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core & (xi < 0.0)] = 1.0
    wall = _run(grid, Coulomb(friction_angle=friction), order)
    xi_row = xi.reshape(grid.shape)[1, 1:-1]
    exact, _ = mangeney(xi_row, 1.0, 1.0, slope, friction)
    h = _row(grid, "flow__thickness")
    fan = xi_row > -8.0
    return float(np.abs(h - exact)[fan].sum() / exact[fan].sum()), wall


def smooth_case(n: int, order: int) -> tuple[np.ndarray, float]:
    length = 10.0
    grid = _channel(n, length, 0.0, looped=True)
    dx = length / n
    k = 2.0 * math.pi / length
    x = grid.x_of_node
    mean_sin = (np.cos(k * (x - dx / 2)) - np.cos(k * (x + dx / 2))) / (k * dx)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core] = (1.0 + 0.2 * mean_sin)[core]
    wall = _run(grid, Frictionless(), order)
    return _row(grid, "flow__thickness"), wall


def main() -> None:
    for order in (1, 2):  # compile first
        ritter_case(20, order)
        mangeney_case(20, order)
        smooth_case(20, order)
    rows = []
    sweeps = {"Ritter": (100, 200, 400, 800), "Mangeney": (150, 300, 600, 1200)}
    for case, sizes in sweeps.items():
        run = ritter_case if case == "Ritter" else mangeney_case
        for order in (1, 2):
            errors = []
            for n in sizes:
                err, wall = run(n, order)
                errors.append(err)
                rows.append({"case": case, "order": order, "n": n, "error": err,
                             "wall_time": wall, "series": f"{case}, order {order}",
                             "label": f"{case} {order} n={n}"})  # fmt: skip
            observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
            print(
                f"{case} order {order}: L1 {np.round(errors, 5)}, observed {np.round(observed, 3)}"
            )
    for order in (1, 2):
        sizes = (50, 100, 200, 400, 800)
        runs = [smooth_case(n, order) for n in sizes]
        gaps = []
        for (coarse, wall), (fine, _) in itertools.pairwise(runs):
            gaps.append(float(np.abs(coarse - fine.reshape(-1, 2).mean(axis=1)).mean()))
            rows.append({"case": "smooth wave", "order": order, "n": sizes[len(gaps) - 1],
                         "error": gaps[-1], "wall_time": wall,
                         "series": f"smooth wave, order {order}",
                         "label": f"smooth {order}"})  # fmt: skip
        observed = np.log2(np.array(gaps[:-1]) / np.array(gaps[1:]))
        print(f"smooth wave order {order}: gaps {np.array(gaps)}, observed {np.round(observed, 3)}")
    RESULTS.mkdir(exist_ok=True)
    meta = {"machine": platform.platform(), "cpus": os.cpu_count(),
            "date": time.strftime("%Y-%m-%d %H:%M")}  # fmt: skip
    (RESULTS / "depthavg_convergence.json").write_text(
        json.dumps({"meta": meta, "rows": rows}, indent=1, default=float)
    )
    speed_accuracy_chart(rows, RESULTS / "depthavg_convergence.png",
                         title="Depth-averaged solver: error against cost")  # fmt: skip
    print(f"wrote {RESULTS / 'depthavg_convergence.json'}")


if __name__ == "__main__":
    main()
