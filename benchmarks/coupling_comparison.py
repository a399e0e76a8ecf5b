"""Final state of coupled scenes, saved or compared bit for bit (refactor guard).

Runs the channel of ``benchmarks/coupling_channel.py`` (a 2 m grid at 25°, 1 m of dry
grains' bulk, Coulomb 20°) with a DEM zone in the flow's path (it wakes, grains are born
and leave) and with one on the bank beside it (it sleeps, or wakes late), on one Numba
thread, and saves or compares: the continuum's final fields, its step count and time,
the coupled ledger (:meth:`~runout.coupling.CoupledFlow.mass_balance`), each zone's
ledger counts and its grains' positions and velocities. ``np.array_equal`` (NaN equal
to NaN).

Usage, from the repository root::

    git archive <commit> runout | tar -x -C /tmp/before
    PYTHONPATH=/tmp/before python benchmarks/coupling_comparison.py save /tmp/before.npz
    PYTHONPATH=. python benchmarks/coupling_comparison.py compare /tmp/before.npz
"""

from __future__ import annotations

import sys
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from coupling_channel import BULK, channel
from field_comparison import FIELDS, main  # save / compare bit for bit, NaN = NaN

ZONES = {
    "in the path": [(60.5, -1.0), (90.0, -1.0), (90.0, 30.0), (60.5, 30.0)],
    "on the bank": [(40.0, 19.5), (90.0, 19.5), (90.0, 30.0), (40.0, 30.0)],
}


def run_scene(name: str, polygon, end: float = 12.0) -> dict[str, np.ndarray]:
    from runout.coupling import CoupledFlow, Zone
    from runout.depthavg import DepthAveragedFlow
    from runout.rheology import Coulomb

    grid = channel()
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=20.0, density=BULK))
    model = CoupledFlow(flow, [Zone(polygon=polygon, grain_diameter=0.8)])
    model.run_until(end, stop_at_rest=False)
    out = {f"{name}/{f}": np.asarray(grid.at_node[f]).copy() for f in FIELDS}
    out[f"{name}/steps_time"] = np.array([flow._steps, flow.time])
    balance = model.mass_balance()
    out[f"{name}/balance"] = np.array([float(balance[k]) for k in sorted(balance)])
    for k, z in enumerate(model.zones):
        led = z.ledger
        out[f"{name}/zone{k}/ledger"] = np.array([float(led.born), float(z.awake)])
        if z.sim is not None:
            out[f"{name}/zone{k}/positions"] = z.sim.positions.copy()
            out[f"{name}/zone{k}/velocities"] = z.sim.velocities.copy()
    return out


def run_all() -> dict[str, np.ndarray]:
    numba.set_num_threads(1)
    fields: dict[str, np.ndarray] = {}
    for name, polygon in ZONES.items():
        fields.update(run_scene(name, polygon))
        s, t = fields[f"{name}/steps_time"]
        awake = fields[f"{name}/zone0/ledger"]
        print(f"{name}: {int(s)} steps to t = {t:.4g} s, zone awake {bool(awake[1])}, "
              f"grains born {int(awake[0])}")  # fmt: skip
    return fields


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:], run=run_all, usage=__doc__))
