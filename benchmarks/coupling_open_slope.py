"""Open slope: a DEM zone on an obstacle-free slope against the continuum alone (issue 14).

1. Calibration: a layer of the zone's grains (default material, bulk-density rule) slides
   on a periodic planar heightfield strip at 25°, 30° and 35° (0.5 m) and at 30° with
   0.15 m and 1 m; ``μ_eff = tan θ − a / (g cos θ)``; with contact and rolling friction
   0.35, and without rolling friction for comparison.
2. The comparison: 30° on 2 m cells down to x = 100 m, then flat to 220 m, 64 m wide
   (closed edges the flow does not reach); 2 m released over x 10–30 m, 12 m wide; a
   zone over the whole width at x 50–70 m; the continuum Coulomb with tan δ = μ_eff.
   Both runs to rest (or ``--end``): the runout (the farthest node whose peak thickness
   exceeds 0.01 m; also 0.05 and 0.1 m) and the volume deposited beyond the zone
   (x > 70 m), their relative differences, the ledger (pending left, remainders passed
   on, energy discarded at release against the energy at birth) and the wall times.

Run from the repository root::

    python benchmarks/coupling_open_slope.py              # 0.4 m grains
    python benchmarks/coupling_open_slope.py --grain 0.8  # coarser, faster

Results go to ``benchmarks/results/coupling_open_slope.json``.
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

from runout.coupling import (  # noqa: E402
    CoupledFlow,
    Zone,
    calibrate_friction,
    default_grain_material,
)
from runout.depthavg import DepthAveragedFlow  # noqa: E402
from runout.depthavg._layout import PAD  # noqa: E402
from runout.rheology import Coulomb  # noqa: E402

BULK = 0.6 * 2650.0
ZONE = (50.5, 70.0)
THRESHOLD = 0.01


def scene() -> RasterModelGrid:
    """The open slope with its release."""
    grid = RasterModelGrid((32, 111), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field(
        "topographic__elevation", np.maximum(100.0 - x, 0.0) * math.tan(math.radians(30.0)),
        at="node",
    )  # fmt: skip
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > 10.0) & (x < 30.0) & (np.abs(y - 31.0) < 6.0)] = 2.0
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def runout(grid, threshold: float = THRESHOLD) -> float:
    """The farthest x (m) whose peak thickness exceeds ``threshold`` (m)."""
    return float(grid.x_of_node[grid.at_node["flow__thickness_max"] > threshold].max())


def volume_beyond(flow, x0: float) -> float:
    """Bulk volume (m³) of the deposit beyond x0."""
    grid = flow.grid
    nc = grid.shape[1]
    nodes = np.flatnonzero(grid.x_of_node > x0)
    cth = flow._geometry.cth[nodes // nc + PAD, nodes % nc + PAD]
    return float((grid.at_node["deposit__thickness"][nodes] / cth).sum() * grid.dx * grid.dy)


def table(cal) -> list[dict]:
    return [
        {"slope": lay.slope, "thickness": lay.thickness, "mu_eff": round(lay.friction, 4),
         "grains": lay.grains, "sliding": lay.sliding}
        for lay in cal.layers
    ]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grain", type=float, default=0.4, help="grain diameter (m)")
    ap.add_argument("--friction", type=float, default=0.35, help="contact = rolling friction")
    ap.add_argument("--end", type=float, default=60.0)
    args = ap.parse_args()
    d, mu_c = args.grain, args.friction
    out: dict = {"grain_diameter": d, "contact_friction": mu_c, "rolling_friction": mu_c}
    cal_kw = {"slopes": (25.0, 30.0, 35.0), "thicknesses": (0.5, 0.15, 1.0)}
    clock = time.perf_counter()
    free = calibrate_friction(d, BULK, material=default_grain_material(d, BULK, mu_c), **cal_kw)
    material = default_grain_material(d, BULK, mu_c, mu_c)
    cal = calibrate_friction(d, BULK, material=material, **cal_kw)
    out["calibration"] = {
        "rolling": {"layers": table(cal), "mu_eff": cal.friction, "spread": cal.spread,
                    "coulomb": cal.coulomb},
        "no_rolling": {"layers": table(free), "mu_eff": free.friction, "spread": free.spread,
                       "coulomb": free.coulomb},
        "wall_s": time.perf_counter() - clock,
    }  # fmt: skip
    for name, c in (("rolling friction", cal), ("no rolling friction", free)):
        print(f"calibration, {name}: mu_eff {c.friction:.4f}, spread {100 * c.spread:.1f} %, "
              f"Coulomb-like {c.coulomb}")  # fmt: skip
        for lay in c.layers:
            print(f"  {lay.slope:4.0f}°  {lay.thickness:4.2f} m  {lay.friction:.4f}")
    rheology = Coulomb(friction_angle=math.degrees(math.atan(cal.friction)), density=BULK)
    runs = {}
    for coupled in (False, True):
        flow = DepthAveragedFlow(scene(), rheology)
        model = flow
        if coupled:
            zone = Zone(polygon=[(ZONE[0], -1), (ZONE[1], -1), (ZONE[1], 100), (ZONE[0], 100)],
                        grain_diameter=d, material=material)  # fmt: skip
            model = CoupledFlow(flow, [zone])
        clock = time.perf_counter()
        model.run_until(args.end)
        rec = {
            "time_s": model.time,
            "steps": model.steps,
            "runout_m": runout(flow.grid),
            "runout_at_0.05_m": runout(flow.grid, 0.05),
            "runout_at_0.1_m": runout(flow.grid, 0.1),
            "volume_beyond_zone_m3": volume_beyond(flow, ZONE[1]),
            "wall_s": time.perf_counter() - clock,
        }
        if coupled:
            z = model.zones[0]
            led = z.ledger
            rec.update(
                born=led.born, removed=led.removed, captured_m3=led.captured,
                released_m3=led.released, pending_left_m3=z.pending_volume(),
                peak_pending_m3=led.peak_pending, passed_on_m3=led.passed_on,
                passed_out_m3=led.passed_out, born_energy_J=led.born_energy_grains,
                discarded_energy_J=led.discarded_energy,
                imbalance_m3=model.mass_balance()["imbalance"], timings_s=model.timings,
            )  # fmt: skip
        runs["coupled" if coupled else "continuum"] = rec
        print(("coupled  " if coupled else "continuum"), {k: v for k, v in rec.items()})
    a, b = runs["continuum"], runs["coupled"]
    out["runs"] = runs
    out["difference_percent"] = {
        "runout": 100.0 * (b["runout_m"] - a["runout_m"]) / a["runout_m"],
        "volume_beyond_zone": 100.0
        * (b["volume_beyond_zone_m3"] - a["volume_beyond_zone_m3"])
        / a["volume_beyond_zone_m3"],
        "stop_time": 100.0 * (b["time_s"] - a["time_s"]) / a["time_s"],
    }
    print("difference %", out["difference_percent"])
    path = ROOT / "benchmarks" / "results" / "coupling_open_slope.json"
    path.write_text(json.dumps(out, indent=2, default=float) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
