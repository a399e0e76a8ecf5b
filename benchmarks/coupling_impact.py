"""A steady stream against a wall in a coupled run: the force against the reflected jump.

Scene (``tests/coupling/scenes.py``, :func:`wall_channel`): a 2 m wide channel of 2 m
cells, a ramp onto a level bed, a constant inflow entering at rest; a DEM zone from
x = 29 m holding a wall across the channel (a :class:`runout.dem.Box`) and the channel's
sides (two planes). The continuum is Coulomb with a friction angle of 0.25° (so that the
stream on the level bed stays nearly steady); the grains (0.3 m) take its contact
friction, tan 0.25°, and three times the zone's default normal stiffness. Each case's
inflow and drop set the Froude number of the stream reaching the zone.

Measured over the steady window (see :func:`measure_impact`): the incoming h and u just
upstream of the zone, the wall's mean force, α = F / (ρ u² h w), the deposit's h₂ and
the bore's speed c; predicted by :func:`runout.coupling.analytic.reflected_jump` with
K = 1 (hydrostatic, as the continuum) for the measured h and u.

Run: ``python benchmarks/coupling_impact.py [--quick]``; the table is printed and
written to ``benchmarks/results/coupling_impact.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # runout and the test scenes from this tree

from runout.coupling.analytic import reflected_jump  # noqa: E402
from tests.coupling.scenes import DRY_BULK, measure_impact, wall_channel  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"

CASES = [  # (inflow m³/s, drop m, wall x m, t_end s)
    (10.0, 2.0, 70.0, 17.0),
    (14.0, 1.5, 70.0, 18.0),
    (16.0, 0.3, 70.0, 20.0),
    (20.0, 0.0, 70.0, 20.0),
]
STIFFNESS = 3.0
"""The grains' normal stiffness over the zone's default (see :func:`wall_channel`)."""


def run_case(inflow: float, drop: float, wall_x: float, t_end: float) -> dict:
    """One case: the measured impact and the reflected jump's prediction."""
    coupled, width = wall_channel(inflow, drop, wall_x=wall_x, stiffness=STIFFNESS)
    m = measure_impact(coupled, t_end, width)
    jump = reflected_jump(m["h"], m["u"], earth_pressure=1.0, density=DRY_BULK)
    m.update(
        inflow=inflow, drop=drop, wall_x=wall_x, width=width,
        predicted_force=jump.force_per_width * width, predicted_alpha=jump.alpha,
        predicted_h2=jump.h2, predicted_c=jump.c,
        ratio=m["force"] / (jump.force_per_width * width),
    )  # fmt: skip
    return m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the first case only")
    args = parser.parse_args()
    rows = []
    for case in CASES[:1] if args.quick else CASES:
        r = run_case(*case)
        series = r.pop("series")
        r["force_series"] = {"t": series["t"], "force": series["force"], "h": series["h"],
                             "u": series["u"], "bore": series["bore"]}  # fmt: skip
        rows.append(r)
        print(
            f"Fr {r['froude']:.2f}  h {r['h']:.2f} m  u {r['u']:.2f} m/s  F {r['force'] / 1e3:.1f}"
            f" kN (pred {r['predicted_force'] / 1e3:.1f}, ratio {r['ratio']:.3f})  α "
            f"{r['alpha']:.2f} (pred {r['predicted_alpha']:.2f})  h2 {r['h2']:.2f} (pred "
            f"{r['predicted_h2']:.2f})  c {r['c']:.2f} (pred {r['predicted_c']:.2f})  window "
            f"{r['window'][0]:.2f}–{r['window'][1]:.2f} s  grains {r['grains']}  cpu "
            f"{r['cpu_s']:.0f} s",
            flush=True,
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {
        "scene": "tests/coupling/scenes.py wall_channel: 2 m channel, 2 m cells, grains 0.3 m, "
        "Coulomb 0.25°, bulk density 1590 kg/m³, K = 1",
        "stiffness_factor": STIFFNESS,
        "machine": {"python": platform.python_version(), "cpus": __import__("os").cpu_count()},
        "cases": rows,
    }
    (RESULTS / "coupling_impact.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
