"""What a DEM zone costs: grain size against grains, DEM time and exchange overhead.

Scene (the tests' channel): a 2 m grid falling at 25° towards +x, side walls, 1 m of
dry grains' bulk (1590 kg/m³, Coulomb 20°) released over x 10–30 m; a zone over
x 60–90 m across the channel. For each grain diameter the coupled run goes to
``--end`` s and reports: the largest number of grains at once, the DEM's particle-steps
and their rate, the wall time per component (``CoupledFlow.timings``), the exchange's
share of the DEM's time, and the whole run against the continuum-only run of the same
scene (best of ``--repeats`` runs, coupled and continuum alike).

Run from the repository root::

    python benchmarks/coupling_cost.py            # diameters 0.8, 0.6, 0.4, 0.3 m
    python benchmarks/coupling_cost.py --quick    # 0.8 and 0.6 m, a shorter run

Results go to ``benchmarks/results/coupling_cost.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupling_channel import BULK, channel  # noqa: E402

from runout.coupling import CoupledFlow, Zone  # noqa: E402
from runout.depthavg import DepthAveragedFlow  # noqa: E402
from runout.rheology import Coulomb  # noqa: E402


def flow_of(grid) -> DepthAveragedFlow:
    return DepthAveragedFlow(grid, Coulomb(friction_angle=20.0, density=BULK))


def continuum(end: float) -> float:
    grid = channel()
    f = flow_of(grid)
    t0 = time.perf_counter()
    f.run_until(end, stop_at_rest=False)
    return time.perf_counter() - t0


def coupled(diameter: float, end: float) -> dict:
    grid = channel()
    zone = Zone(polygon=[(60.5, -1), (90, -1), (90, 30), (60.5, 30)], grain_diameter=diameter)
    model = CoupledFlow(flow_of(grid), [zone])
    most = [0]
    steps = [0]
    z = model.zones[0]
    run_dem = z.run_dem

    def counted(t):
        n = 0 if z.sim is None else z.sim.positions.shape[0]
        before = 0 if z.sim is None else z.sim._nsteps
        run_dem(t)
        if z.sim is not None:
            steps[0] += n * (z.sim._nsteps - before)
        most[0] = max(most[0], n)

    z.run_dem = counted
    t0 = time.perf_counter()
    model.run_until(end, stop_at_rest=False)
    wall = time.perf_counter() - t0
    tm = dict(model.timings)
    return {
        "grain_diameter_m": diameter,
        "grains_max": most[0],
        "grains_born": z.ledger.born,
        "particle_steps": steps[0],
        "dem_rate_particle_steps_per_s": steps[0] / tm["dem"] if tm["dem"] > 0 else None,
        "wall_s": wall,
        "timings_s": tm,
        "exchange_over_dem": tm["exchange"] / tm["dem"] if tm["dem"] > 0 else None,
        "dem_dt_s": float(z.sim.dt) if z.sim is not None and z.sim.positions.shape[0] else None,
        "imbalance_m3": model.mass_balance()["imbalance"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--end", type=float, default=None, help="simulated time (s)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    end = args.end or (8.0 if args.quick else 14.0)
    diameters = (0.8, 0.6) if args.quick else (0.8, 0.6, 0.4, 0.3)
    coupled(0.8, 1.0)  # compile both solvers
    alone = min(continuum(end) for _ in range(args.repeats))
    rows = []
    for d in diameters:
        # best of the repeats (the runs are deterministic: only their times differ)
        row = min((coupled(d, end) for _ in range(args.repeats)), key=lambda r: r["wall_s"])
        row["wall_over_continuum"] = row["wall_s"] / alone
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = {
        "scene": "tests/coupling channel: 2 m cells, 25°, Coulomb 20°, zone x 60–90 m",
        "end_time_s": end,
        "continuum_only_wall_s": alone,
        "runs": rows,
    }
    path = ROOT / "benchmarks" / "results" / "coupling_cost.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"continuum only {alone:.3f} s; written {path}")


if __name__ == "__main__":
    main()
