"""Insertion under stress: a dense inflow at about 8 m/s into a DEM zone for 60 s.

Scene: a 2 m grid falling at 22° towards an open east edge, side walls; a constant
inflow of 30 m³/s across the channel at its top for the whole run (Coulomb 20°, dry
grains' bulk density 1590 kg/m³); a zone over x 60–90 m. Checked at every birth: the
largest overlap of a newborn grain with any other grain (target ≤ 1 % of a radius); at
the end: no instability, the born grains' kinetic energy against the continuum's
(target within 1 %), the ledger's imbalance, and the backlog (peak pending volume).

Run from the repository root::

    python benchmarks/coupling_insertion.py           # 60 s
    python benchmarks/coupling_insertion.py --end 10  # shorter

Results go to ``benchmarks/results/coupling_insertion.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from landlab import RasterModelGrid  # noqa: E402

from runout.coupling import CoupledFlow, Zone  # noqa: E402
from runout.coupling._insertion import largest_overlap  # noqa: E402
from runout.depthavg import DepthAveragedFlow  # noqa: E402
from runout.rheology import Coulomb  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--end", type=float, default=60.0)
    ap.add_argument("--discharge", type=float, default=30.0, help="m³/s, total")
    ap.add_argument("--grain", type=float, default=0.5, help="grain diameter (m)")
    args = ap.parse_args()
    grid = RasterModelGrid((12, 60), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = (120.0 - x) * math.tan(math.radians(22.0)) + np.where(np.abs(y - 11.0) > 8.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=20.0, density=0.6 * 2650.0))
    inlet = np.flatnonzero((x == 4.0) & (np.abs(y - 11.0) < 7.0))
    flow.add_inflow(inlet, [0.0, args.end + 1.0], [args.discharge] * 2)
    model = CoupledFlow(flow, [Zone(polygon=[(60.5, -1), (90, -1), (90, 30), (60.5, 30)],
                                    grain_diameter=args.grain)])  # fmt: skip
    zone = model.zones[0]
    worst = [0.0]
    births = [0]
    original = zone.birth

    def birth_and_check():
        k = original()
        if k:
            sim = zone.sim
            rows = sim.rows_of(sim.particle_ids[-k:])
            worst[0] = max(worst[0], largest_overlap(sim.positions, sim.radii, rows))
            births[0] += 1
        return k

    zone.birth = birth_and_check
    speeds = []

    def sample(m):
        at = m.grid.at_node
        entry = (x == 58.0) & (at["flow__thickness"] > 0.05)
        if entry.any():
            speeds.append(float(np.median(at["flow__speed"][entry])))

    t0 = time.perf_counter()
    model.run_until(args.end, output_interval=1.0, callback=sample, stop_at_rest=False)
    wall = time.perf_counter() - t0
    led = zone.ledger
    b = model.mass_balance()
    out = {
        "end_time_s": args.end,
        "discharge_m3_s": args.discharge,
        "grain_diameter_m": args.grain,
        "inflow_speed_median_m_s": float(np.median(speeds)) if speeds else None,
        "grains_born": led.born,
        "grains_now": int(zone.sim.positions.shape[0]) if zone.sim is not None else 0,
        "largest_birth_overlap_over_radius": worst[0],
        "born_energy_ratio": led.born_energy_grains / led.born_energy_continuum,
        "peak_pending_m3": led.peak_pending,
        "imbalance_m3": b["imbalance"],
        "imbalance_relative": b["imbalance"] / max(b["inflow"], 1e-300),
        "wall_s": wall,
        "timings_s": model.timings,
    }
    print(json.dumps(out, indent=2))
    path = ROOT / "benchmarks" / "results" / "coupling_insertion.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
