"""Final state of coupled scenes, saved or compared bit for bit (refactor guard).

Runs the channel of ``benchmarks/coupling_cost.py`` (a 2 m grid at 25°, 1 m of dry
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

import math
import sys

import numba
import numpy as np
from landlab import RasterModelGrid

FIELDS = (
    "flow__thickness",
    "flow__velocity_x",
    "flow__velocity_y",
    "flow__thickness_max",
    "flow__speed_max",
    "flow__arrival_time",
    "deposit__thickness",
)
BULK = 0.6 * 2650.0
ZONES = {
    "in the path": [(60.5, -1.0), (90.0, -1.0), (90.0, 30.0), (60.5, 30.0)],
    "on the bank": [(40.0, 19.5), (90.0, 19.5), (90.0, 30.0), (40.0, 30.0)],
}


def channel() -> RasterModelGrid:
    grid = RasterModelGrid((12, 60), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = (120.0 - x) * math.tan(math.radians(25.0)) + np.where(np.abs(y - 11.0) > 8.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > 10.0) & (x < 30.0) & (np.abs(y - 11.0) < 6.0)] = 1.0
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    return grid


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


def compare(saved: dict[str, np.ndarray], now: dict[str, np.ndarray]) -> int:
    changed = 0
    for key in sorted(set(saved) | set(now)):
        if key not in saved or key not in now:
            print(f"{key}: only in {'the saved run' if key in saved else 'this run'}")
            changed += 1
            continue
        a, b = saved[key], now[key]
        if a.shape == b.shape and np.array_equal(a, b, equal_nan=True):
            print(f"{key}: identical")
            continue
        changed += 1
        if a.shape != b.shape:
            print(f"{key}: shape {a.shape} -> {b.shape}")
        else:
            print(f"{key}: largest difference {np.nanmax(np.abs(a - b)):.6g}")
    print("all identical" if not changed else f"{changed} of {len(saved)} arrays changed")
    return changed


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("save", "compare"):
        print(__doc__)
        return 2
    fields = run_all()
    if argv[0] == "save":
        np.savez_compressed(argv[1], **fields)
        print(f"saved {len(fields)} arrays to {argv[1]}")
        return 0
    with np.load(argv[1]) as saved:
        return 1 if compare(dict(saved), fields) else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
