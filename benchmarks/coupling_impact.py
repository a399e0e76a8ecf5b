"""A steady stream against a wall in a coupled run: the force against the reflected jump.

Scene (``tests/coupling/scenes.py``, :func:`wall_channel`): a 2 m wide channel of 2 m
cells, a ramp onto a level bed, a constant inflow entering at rest; a DEM zone from
x = 29 m holding a wall across the channel (a :class:`runout.dem.Box`) and the channel's
sides (two planes). The continuum is Coulomb; the grains (0.15–0.3 m: about a fifth of
the stream's depth or less, see :data:`CASES`) take the zone's default contact law (contact and
rolling friction the continuum's ``tan φ``) made for an impact at :data:`IMPACT_SPEED`.
Each case's inflow, drop and friction angle set the Froude number of the stream reaching
the zone: φ = 0.25° keeps the stream on the level bed nearly steady; the slower cases
need more friction (a Coulomb stream on a level bed decelerates, so that they are not
steady).

Measured over the steady window (see :func:`analyse_impact`): the incoming h and u on
the level bed just upstream of the disturbance, the wall's mean force,
α = F / (ρ u² h w), the deposit's h₂ and the bore's speed c; predicted by
:func:`runout.coupling.analytic.reflected_jump` with K = 1 (hydrostatic, as the
continuum) for the measured h and u. A case whose window cannot be found is recorded
with the reason.

Beside each coupled case, the same scene runs continuum-only (:func:`continuum_case`): no
zone, the cells from the wall on closed, the wall's force the solver's own pressure on
the closed face, measured the same way (window, probe, prediction). It says what the
scene itself gives: where the continuum alone falls short of the jump's balance, the
stream is not the steady one the balance assumes (a Coulomb stream slow enough on the
level bed decelerates and deposits against the wall, its bed holding part of the thrust).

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

import numpy as np  # noqa: E402

from runout.constants import GRAVITY  # noqa: E402
from runout.coupling.analytic import reflected_jump  # noqa: E402
from runout.depthavg._riemann import wall_flux  # noqa: E402
from tests.coupling.scenes import (  # noqa: E402
    DRY_BULK,
    analyse_impact,
    inflow_channel,
    measure_impact,
    wall_channel,
)

RESULTS = ROOT / "benchmarks" / "results"

CASES = [  # (inflow m³/s, drop m, wall x m, t_end s, friction angle °, grain diameter m)
    (10.0, 2.0, 70.0, 17.0, 0.25, 0.15),
    (14.0, 1.5, 70.0, 18.0, 0.25, 0.2),
    (16.0, 0.3, 70.0, 20.0, 0.25, 0.3),
    (20.0, 0.0, 70.0, 20.0, 0.25, 0.3),
    (16.0, 0.0, 70.0, 20.0, 1.0, 0.3),
    (12.0, 0.0, 70.0, 24.0, 2.0, 0.3),
    (8.0, 0.0, 70.0, 26.0, 3.0, 0.3),
]
"""The grains are about a fifth of the stream's depth or less, 4.9–6.1 grains deep (the
stream 0.74 m and 1.06 m deep in the first two cases, about 1.5–1.8 m in the others).
With 0.3 m grains the 0.74 m stream, 2.5 grains deep, formed no bore: the pack slowed as
a whole, its deceleration running upstream at 12.5 m/s against the jump's 2.1 m/s; 0.15 m
grains (4.9 deep) made one at 2.02 m/s. Depth in grains is not all of it: the 0.3 m
grains of the slower cases, 4.9–6.1 deep, still slow as a pile whose edge runs at
5.6–22 m/s."""

IMPACT_SPEED = 8.0
"""m/s the grains' stiffness is made for (the zone's default is made for the fastest
continuum when it wakes, about 6 m/s here: 0.3 m grains then overlapped the wall past the
DEM's limit when the stream, at 7–8 m/s, struck it)."""


def run_case(case: tuple[float, float, float, float, float, float]) -> dict:
    """One case: the measured impact and the reflected jump's prediction."""
    inflow, drop, wall_x, t_end, phi, diameter = case
    coupled, width = wall_channel(
        inflow,
        drop,
        wall_x=wall_x,
        grain_diameter=diameter,
        friction_angle=phi,
        impact_speed=IMPACT_SPEED,
    )
    head = {"inflow": inflow, "drop": drop, "wall_x": wall_x, "friction_angle": phi,
            "grain_diameter": diameter, "width": width}  # fmt: skip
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
    m["continuum"] = continuum_case(case)
    return m


CONTINUUM_END = 60.0
"""s: the continuum-only runs go on until their bore has left the window (cheap)."""


def continuum_case(case: tuple, ramp: float = 16.0) -> dict:
    """The case's scene continuum-only, measured as the coupled case is.

    The grid, ramp, inflow and rheology of :func:`~tests.coupling.scenes.wall_channel`
    without the zone; the nodes from ``wall_x`` on are closed (the wall's face 1 m
    upstream of the coupled wall's), run to :data:`CONTINUUM_END` (the coupled runs stop
    earlier, when the grains' pile reaches the inlet). Every 0.25 s the wall's force is
    the pressure the solver puts on the closed face (the HLL flux of the mirror state,
    level bed) times the bulk density and the width; the window, probe and measures are
    :func:`~tests.coupling.scenes.analyse_impact`'s, with the coupled zone's inlet
    (x = 29 m) as the window's end.
    """
    inflow, drop, wall_x, _, phi, _ = case
    flow = inflow_channel(inflow, drop, phi, ramp=ramp, closed_from=wall_x)
    grid = flow.grid
    x = grid.x_of_node
    core = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE
    row = np.flatnonzero(core & (grid.y_of_node == 2.0))
    width = 2.0
    rec: list[tuple] = []

    def sample(model) -> None:
        h = grid.at_node["flow__thickness"][row]
        u = grid.at_node["flow__velocity_x"][row]
        _, p, _ = wall_flux(float(h[-1]), float(u[-1]), 1.0, GRAVITY, True)
        rec.append((model.time, DRY_BULK * width * p, h.tolist(), u.tolist()))

    flow.run_until(CONTINUUM_END, output_interval=0.25, callback=sample, stop_at_rest=False)
    series = {"t": [r[0] for r in rec], "force": [r[1] for r in rec],
              "x": x[row].tolist(), "thickness": [r[2] for r in rec],
              "speed": [r[3] for r in rec]}  # fmt: skip
    try:
        m = analyse_impact(series, float(x[row][-1]) + 1.0, 29.0, ramp, width)
    except RuntimeError as err:
        return {"failed": str(err)}
    m.pop("series")
    jump = reflected_jump(m["h"], m["u"], earth_pressure=1.0, density=DRY_BULK)
    m.update(predicted_force=jump.force_per_width * width, predicted_h2=jump.h2,
             predicted_c=jump.c, ratio=m["force"] / (jump.force_per_width * width))  # fmt: skip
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
            f"φ {r['friction_angle']:.2f}  d {r['grain_diameter']:.2f} m  "
            f"Fr {r['froude']:.2f}  h {r['h']:.2f} m  u "
            f"{r['u']:.2f} m/s  F {r['force'] / 1e3:.1f} kN (pred "
            f"{r['predicted_force'] / 1e3:.1f}, ratio {r['ratio']:.3f})  α {r['alpha']:.2f} "
            f"(pred {r['predicted_alpha']:.2f})  h2 {r['h2']:.2f} (pred "
            f"{r['predicted_h2']:.2f})  c {r['c']:.2f} (pred {r['predicted_c']:.2f})  window "
            f"{r['window'][0]:.2f}–{r['window'][1]:.2f} s  grains {r['grains']}  cpu "
            f"{r['cpu_s']:.0f} s",
            flush=True,
        )
        c = r["continuum"]
        if "failed" in c:
            print(f"    continuum-only: {c['failed']}")
        else:
            print(
                f"    continuum-only: Fr {c['froude']:.2f}  F {c['force'] / 1e3:.1f} kN (pred "
                f"{c['predicted_force'] / 1e3:.1f}, ratio {c['ratio']:.3f})  h2 {c['h2']:.2f} "
                f"(pred {c['predicted_h2']:.2f})  c {c['c']:.2f} (pred {c['predicted_c']:.2f})",
                flush=True,
            )
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {
        "scene": "tests/coupling/scenes.py wall_channel: 2 m channel, 2 m cells, grains "
        f"0.15-0.3 m (per case), default_grain_material at {IMPACT_SPEED} m/s, "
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
