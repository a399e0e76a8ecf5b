"""A steady stream against a wall in a coupled run: the force against the reflected jump.

Scene (``tests/coupling/scenes.py``, :func:`wall_channel`): a 2 m wide channel of 2 m
cells, a ramp onto a level bed, a constant inflow entering at rest; a DEM zone from
x = 29 m holding a wall across the channel (a :class:`runout.dem.Box`) and the channel's
sides (two planes). The continuum is Coulomb; the grains (0.3 m) take the zone's default
contact law (contact and rolling friction the continuum's ``tan φ``) made for an impact at
:data:`IMPACT_SPEED`. Each case's inflow, drop and friction angle set the Froude number
of the stream reaching the zone: φ = 0.25° keeps the stream on the level bed nearly steady; the
slower cases need more friction (a Coulomb stream on a level bed decelerates, so that
they are not steady).

Measured over the steady window (see :func:`analyse_impact`): the incoming h and u on
the level bed just upstream of the disturbance, the wall's mean force,
α = F / (ρ u² h w), the deposit's h₂ and the bore's speed c; predicted by
:func:`runout.coupling.analytic.reflected_jump` with K = 1 (hydrostatic, as the
continuum) for the measured h and u. A case whose window cannot be found is recorded
with the reason.

Run: ``python benchmarks/coupling_impact.py [--quick] [--jobs N]``; the table is printed
and written to ``benchmarks/results/coupling_impact.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # runout and the test scenes from this tree

from runout.coupling.analytic import reflected_jump  # noqa: E402
from tests.coupling.scenes import DRY_BULK, measure_impact, wall_channel  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"

CASES = [  # (inflow m³/s, drop m, wall x m, t_end s, friction angle °)
    (10.0, 2.0, 70.0, 17.0, 0.25),
    (14.0, 1.5, 70.0, 18.0, 0.25),
    (16.0, 0.3, 70.0, 20.0, 0.25),
    (20.0, 0.0, 70.0, 20.0, 0.25),
    (16.0, 0.0, 70.0, 20.0, 1.0),
    (12.0, 0.0, 70.0, 24.0, 2.0),
    (8.0, 0.0, 70.0, 26.0, 3.0),
]
GRAIN_DIAMETER = 0.3
IMPACT_SPEED = 8.0
"""m/s the grains' stiffness is made for (the zone's default is made for the fastest
continuum when it wakes, about 6 m/s here: 0.3 m grains then overlapped the wall past the
DEM's limit when the stream, at 7–8 m/s, struck it)."""


def run_case(case: tuple[float, float, float, float, float]) -> dict:
    """One case: the measured impact and the reflected jump's prediction."""
    inflow, drop, wall_x, t_end, phi = case
    coupled, width = wall_channel(
        inflow,
        drop,
        wall_x=wall_x,
        grain_diameter=GRAIN_DIAMETER,
        friction_angle=phi,
        impact_speed=IMPACT_SPEED,
    )
    head = {"inflow": inflow, "drop": drop, "wall_x": wall_x, "friction_angle": phi,
            "width": width}  # fmt: skip
    try:
        m = measure_impact(coupled, t_end, width)
    except RuntimeError as err:
        return {**head, "failed": str(err)}
    jump = reflected_jump(m["h"], m["u"], earth_pressure=1.0, density=DRY_BULK)
    m.update(
        head, predicted_force=jump.force_per_width * width, predicted_alpha=jump.alpha,
        predicted_h2=jump.h2, predicted_c=jump.c,
        ratio=m["force"] / (jump.force_per_width * width),
        normal_stiffness=float(coupled.zones[0].material.normal_stiffness),
    )  # fmt: skip
    series = m.pop("series")
    m["force_series"] = {"t": series["t"], "force": series["force"], "bore": series["bore"]}
    return m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the first case only")
    parser.add_argument("--jobs", type=int, default=1, help="cases run at once")
    args = parser.parse_args()
    cases = CASES[:1] if args.quick else CASES
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(run_case, cases))
    for r in rows:
        if "failed" in r:
            print(f"inflow {r['inflow']} drop {r['drop']} φ {r['friction_angle']}: "
                  f"{r['failed']}")  # fmt: skip
            continue
        print(
            f"φ {r['friction_angle']:.2f}  Fr {r['froude']:.2f}  h {r['h']:.2f} m  u "
            f"{r['u']:.2f} m/s  F {r['force'] / 1e3:.1f} kN (pred "
            f"{r['predicted_force'] / 1e3:.1f}, ratio {r['ratio']:.3f})  α {r['alpha']:.2f} "
            f"(pred {r['predicted_alpha']:.2f})  h2 {r['h2']:.2f} (pred "
            f"{r['predicted_h2']:.2f})  c {r['c']:.2f} (pred {r['predicted_c']:.2f})  window "
            f"{r['window'][0]:.2f}–{r['window'][1]:.2f} s  grains {r['grains']}  cpu "
            f"{r['cpu_s']:.0f} s",
            flush=True,
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {
        "scene": "tests/coupling/scenes.py wall_channel: 2 m channel, 2 m cells, grains "
        f"{GRAIN_DIAMETER} m, default_grain_material at {IMPACT_SPEED} m/s, "
        "bulk density 1590 kg/m³, K = 1",
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load": os.getloadavg(),
        },
        "cases": rows,
    }
    (RESULTS / "coupling_impact.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
