"""The deposit angle and the basal friction of a zone's default grains (issue 14).

The check dam of ``tests/coupling/check_dam_small.toml`` needs a bed clearly steeper than
the angle at which the zone's grains come to rest; this measures both for the grains a
zone builds for a Voellmy continuum of ``μ = 0.1``
(:func:`runout.coupling.default_grain_material` with contact and rolling friction 0.1,
the stiffness for a 10 m/s impact, the grain density ``ρ_bulk / φ`` = 2000 / 0.6061):

1. *Deposit angle against a wall*: a block of grains (six layers on a jittered lattice)
   slides down a flat heightfield bed tilted at ``θ`` (gravity tilted, the bed's frame,
   as :mod:`runout.coupling.calibration`) in a strip 4 m wide periodic across, onto a
   wall whose face is vertical in the world frame; at rest (the 99th percentile of the
   speeds below 0.02 m/s, after at least 3 s; at most 20 s) the top of the highest grain
   in bins one diameter wide along the world's horizontal, fitted by a line over the bins
   at least two (and three) diameters deep normal to the bed, short of the wall by a
   diameter: the angle of the deposit's surface to the horizontal and the fit's RMS.
2. *Basal friction*: :func:`runout.coupling.calibrate_friction` on 1 m cells at 15°,
   25°, 30° (1 m) and 25° (2 m).

Run from the repository root::

    python benchmarks/coupling_deposit_angle.py          # about 1 min

Results: ``benchmarks/results/coupling_deposit_angle.json``.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from landlab import RasterModelGrid  # noqa: E402

from runout.constants import GRAVITY  # noqa: E402
from runout.coupling import calibrate_friction, default_grain_material  # noqa: E402
from runout.dem import Heightfield, Plane, Simulation  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
MU = 0.1
"""The continuum's Voellmy ``μ``: the grains' contact and rolling friction."""
BULK = 2000.0
PHI = 0.6061
IMPACT = 10.0
"""The speed (m/s) the stiffness is made for: a zone's floor (2 × 5 m/s), as in
check_dam_small.toml."""


def material(d: float):
    """The zone's default material for grains of ``d``."""
    return default_grain_material(d, BULK, MU, impact_speed=IMPACT, grain_density=BULK / PHI)


def deposit(theta: float, d: float, n: int, width: float = 4.0, wall: float = 30.0) -> dict:
    """The deposit of ``n`` grains of ``d`` against a wall on a bed at ``theta``."""
    th = math.radians(theta)
    mat = material(d)
    sim = Simulation(
        dim=3,
        gravity=(GRAVITY * math.sin(th), 0.0, -GRAVITY * math.cos(th)),
        domain=((-60.0, 0.0, -2.0), (wall + 5.0, width, 40.0)),
        periodic=(False, True, False),
    )
    bed = RasterModelGrid((int(width) + 3, int(wall + 70.0) + 1), xy_of_lower_left=(-62.0, -1.0))
    bed.add_zeros("topographic__elevation", at="node")
    sim.add_wall(Heightfield(bed), material=mat)
    sim.add_wall(
        Plane(point=(wall, 0.0, 0.0), normal=(-math.cos(th), 0.0, -math.sin(th))), material=mat
    )
    spacing, layers = 1.05 * d, 6
    per = int(width // spacing)
    k = np.arange(n)
    i, j, lay = k // (per * layers), (k // layers) % per, k % layers
    pos = np.column_stack(
        (wall - 2.0 - 5.0 * d - i * spacing, (j + 0.5) * spacing, 0.51 * d + lay * spacing)
    )
    pos[:, :2] += np.random.default_rng(0).uniform(-0.02 * d, 0.02 * d, size=(n, 2))
    sim.add_particles(pos, 0.5 * d, density=BULK / PHI, material=mat)
    start = time.perf_counter()
    every = max(round(0.1 / sim.dt), 1)
    while sim.time < 20.0:
        sim.step(every)
        speed = np.sqrt((sim.velocities**2).sum(axis=1))
        if sim.time > 3.0 and np.quantile(speed, 0.99) < 0.02:
            break
    p, r = sim.positions, sim.radii
    s = p[:, 0] * math.cos(th) + p[:, 2] * math.sin(th)  # world horizontal
    top = -p[:, 0] * math.sin(th) + p[:, 2] * math.cos(th) + r  # world height of the top
    xs, tops, depth = [], [], []
    face = wall * math.cos(th)  # the wall's face, vertical at this world x
    for b in np.arange(math.floor(s.min()), face - d, d):
        m = (s >= b) & (s < b + d)
        if m.any():
            kk = int(np.argmax(top[m]))
            xs.append(float(s[m][kk]))
            tops.append(float(top[m][kk]))
            depth.append(float((p[m, 2] + r[m]).max()))
    xs, tops, depth = map(np.asarray, (xs, tops, depth))
    out = {
        "bed_deg": theta,
        "diameter_m": d,
        "grains": n,
        "time_s": float(sim.time),
        "speed_q99_m_s": float(np.quantile(speed, 0.99)),
        "wall_s": time.perf_counter() - start,
    }
    for deep in (2, 3):
        m = depth >= deep * d
        if m.sum() >= 3:
            c = np.polyfit(xs[m], tops[m], 1)
            rms = float(np.sqrt(np.mean((np.polyval(c, xs[m]) - tops[m]) ** 2)))
            out[f"angle_deg_{deep}d"] = math.degrees(math.atan(-c[0]))
            out[f"rms_m_{deep}d"] = rms
            out[f"bins_{deep}d"] = int(m.sum())
    return out


def main() -> dict:
    cases = []
    for d, n in ((0.8, 600), (0.6, 1400)):
        for theta in (0.0, 15.0, 28.0, 35.0):
            row = deposit(theta, d, n)
            cases.append(row)
            print(
                f"d {d} m, bed {theta:4.1f}°: deposit {row.get('angle_deg_2d', math.nan):5.1f}° "
                f"(≥ 2 d, RMS {row.get('rms_m_2d', math.nan):.2f} m), "
                f"{row.get('angle_deg_3d', math.nan):5.1f}° (≥ 3 d), at {row['time_s']:.1f} s"
            )
    friction = {}
    for d in (0.8, 0.6):
        cal = calibrate_friction(
            d, BULK, slopes=(15.0, 25.0, 30.0), thicknesses=(1.0, 2.0),
            material=material(d), solid_fraction=PHI, cell=1.0,
        )  # fmt: skip
        friction[str(d)] = {
            "mu_eff": cal.friction,
            "spread": cal.spread,
            "coulomb": cal.coulomb,
            "layers": [vars(lay) for lay in cal.layers],
        }
        print(f"d {d} m: basal μ_eff {cal.friction:.4f} (spread {100 * cal.spread:.1f} %)")
    out = {
        "meta": {
            "python": platform.python_version(),
            "machine": platform.machine(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "mu": MU,
            "impact_speed_m_s": IMPACT,
        },
        "deposit_against_a_wall": cases,
        "basal_friction": friction,
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "coupling_deposit_angle.json").write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
