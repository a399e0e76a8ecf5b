"""Slumps held by a friction angle or a yield stress: deposits that are true equilibria.

A column collapses against a wall on a flat bed and comes to rest, with default
settings (the run ends at rest, not at a fraction of its kinetic energy). At rest the
deposit must be statically admissible face by face (surface slope at most tanδ;
``ρ g h |∂h/∂x|`` at most ``τ_y``), within 5 %, on faces whose two cells are wet, and at
least as long as the shortest pile the material can hold against the wall:
``sqrt(2A / tanδ)`` for a Coulomb section of area ``A``, ``(3A / (2 sqrt(2τ_y/ρg)))^(2/3)``
for a Bingham one (the yield profile ``h² = 2τ_y (L − x)/(ρ g)``).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from runout.constants import GRAVITY
from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import lubrication_layer
from runout.rheology import Coulomb
from tests.depthavg.scenes import BINGHAM_COLUMN, BINGHAM_MUD, slump

WET = 1e-4  # m: the default wet threshold


def _slump(rheology, length, height, dx, extent, t_end, snapshot_at=math.inf):
    """Run :func:`~tests.depthavg.scenes.slump` to rest (at most ``t_end``) with the
    defaults. Returns the flow, a reader of the middle row's fields, the end time, t95,
    the final front, the fronts ``(t, x)`` every 0.05 s, and the row's thickness at the
    first record from ``snapshot_at`` on (the final state if it rests before)."""
    grid = slump(length, height, dx, extent)
    flow = DepthAveragedFlow(grid, rheology)  # the defaults
    x = grid.x_of_node.reshape(3, -1)[1, 1:-1]
    fronts = []
    snapshot = {}

    def row(name):
        return grid.at_node[name].reshape(3, -1)[1, 1:-1]

    def front(f):
        fronts.append((f.time, x[row("flow__thickness") > WET].max() + 0.5 * dx))
        if f.time >= snapshot_at and not snapshot:
            snapshot.update(time=f.time, thickness=row("flow__thickness").copy(), x=x)

    end = flow.run_until(t_end, output_interval=0.05, callback=front)
    if not snapshot:  # at rest before ``snapshot_at``: its final state
        snapshot.update(time=end, thickness=row("flow__thickness").copy(), x=x)
    fronts = np.array(fronts)
    times, positions = fronts.T
    t95 = times[np.argmax(positions >= 0.95 * positions[-1])]
    return SimpleNamespace(flow=flow, row=row, end=end, t95=t95, front=positions[-1],
                           fronts=fronts, snapshot=snapshot)  # fmt: skip


def _face_ratio(h, dx, holdable):
    """Largest ``|∂h/∂x|`` over what the material holds, on faces with two wet cells."""
    both = (h[1:] > WET) & (h[:-1] > WET)
    return float(np.max(np.abs(np.diff(h))[both] / (dx * holdable(0.5 * (h[1:] + h[:-1])[both]))))


def test_coulomb_slump_comes_to_rest_statically_admissible():
    friction, length, height, dx = 30.0, 1.0, 1.5, 0.02
    run = _slump(Coulomb(friction_angle=friction), length, height, dx, 8.0, 60.0)
    flow, row, end, t95, front = run.flow, run.row, run.end, run.t95, run.front
    tan = math.tan(math.radians(friction))
    ratio = _face_ratio(row("flow__thickness"), dx, lambda hf: tan + 0.0 * hf)
    static_min = math.sqrt(2.0 * length * height / tan)
    print(f"coulomb: rest at {end:.2f} s, front {front:.3f} m (static minimum {static_min:.3f}),"
          f" t95 {t95:.2f} s, surface slope / tanδ {ratio:.3f}")  # fmt: skip
    assert end < 60.0 and np.all(row("flow__speed") == 0.0)
    assert ratio <= 1.05
    assert front >= static_min
    assert end <= 2.0 * t95
    h = row("flow__thickness").copy()
    for _ in range(200):
        flow.run_one_step(0.01)
    np.testing.assert_array_equal(row("flow__thickness"), h)  # a true equilibrium


MUD = BINGHAM_MUD


@pytest.fixture(scope="module")
def bingham_slump():
    length, height, dx = BINGHAM_COLUMN
    return _slump(MUD, length, height, dx, 20.0, 200.0, snapshot_at=30.0)


def test_bingham_slump_comes_to_rest_statically_admissible(bingham_slump):
    flow, row, end, t95, front = (bingham_slump.flow, bingham_slump.row, bingham_slump.end,
                                  bingham_slump.t95, bingham_slump.front)  # fmt: skip
    length, height, dx = BINGHAM_COLUMN
    tau, rho, area = MUD.yield_stress, MUD.density, length * height
    ratio = _face_ratio(row("flow__thickness"), dx, lambda hf: tau / (rho * GRAVITY * hf))
    static_min = (3.0 * area / (2.0 * math.sqrt(2.0 * tau / (rho * GRAVITY)))) ** (2.0 / 3.0)
    print(f"bingham: rest at {end:.2f} s, front {front:.3f} m (static minimum {static_min:.3f}),"
          f" t95 {t95:.2f} s, rho g h |dh/dx| / tau_y {ratio:.3f}")  # fmt: skip
    assert end < 200.0 and np.all(row("flow__speed") == 0.0)
    assert ratio <= 1.05
    assert front >= static_min
    h = row("flow__thickness").copy()
    for _ in range(200):
        flow.run_one_step(0.05)
    np.testing.assert_array_equal(row("flow__thickness"), h)


@pytest.mark.xfail(
    strict=True,
    reason="at rest at 71.7 s, 2.6 times t95 = 27.6 s (dx = 5 cm); the front advances "
    "9.28 -> 9.68 m after 30 s, where the inertia-less limit of the same closure keeps it "
    "(test below). That limit itself does not meet this criterion either: run from the "
    "released column (lubrication_layer; benchmarks/depthavg_bingham_creep.py), its front "
    "reaches 95 % of its 300 s value at 52.5 s (dx 5 cm; 51.0 s at 2.5 cm) and still "
    "advances at 300 s (9.45 -> 9.50 m from 200 to 300 s; 9.40 -> 9.475 m), cells at "
    "0.4-1.3 mm/s: near the yield profile the flux goes as "
    "the square of the sheared depth Y, which vanishes there, so the approach to rest "
    "slows as it nears it. Nor does the solver's own rest time settle as its cells shrink: "
    "at rest at 43.7 / 71.7 / "
    "121.5 s, 2.12 / 2.60 / 3.27 x its t95, at dx 10 / 5 / 2.5 cm (the same benchmark). "
    "Tried before: no "
    "diffusion on faces the yield stress holds (77.9 s); locking every face between two "
    "held cells (66.3 s, but the deposit then holds 1.18 x what the yield stress can)",
)
def test_bingham_slump_comes_to_rest_within_twice_its_front_time(bingham_slump):
    assert bingham_slump.end <= 2.0 * bingham_slump.t95


@pytest.mark.xfail(
    strict=True,
    reason="the slow phase is faster than its inertia-less limit: from the solver's own "
    "state at 30 s (front 9.275 m), the lubrication limit of the same closure keeps the "
    "front at 9.275 m for the next 40 s, while the solver's front reaches 9.575 m at 50 s "
    "and 9.675 m at 70 s (dx = 5 cm): HLL's inviscid diffusion moves mass across faces "
    "that the yield stress nearly holds, faster than a slow Bingham layer can",
)
def test_bingham_slump_creeps_no_faster_than_its_inertia_less_limit(bingham_slump):
    dx = BINGHAM_COLUMN[2]
    snap = bingham_slump.snapshot
    t0, x = snap["time"], snap["x"]
    times = t0 + np.array([0.0, 20.0, 40.0])
    reference = lubrication_layer(MUD, snap["thickness"], dx, times)

    def front_of(h):
        return x[h > WET].max() + 0.5 * dx

    fronts = bingham_slump.fronts
    ours = [fronts[np.argmin(np.abs(fronts[:, 0] - t)), 1] for t in times[1:]]
    limit = [front_of(h) for h in reference[1:]]
    for t, a, b in zip(times[1:], ours, limit, strict=True):
        print(f"t = {t:.1f} s: front {a:.3f} m, inertia-less limit {b:.3f} m "
              f"(both from {front_of(snap['thickness']):.3f} m at {t0:.2f} s)")  # fmt: skip
    assert np.all(np.array(ours) <= np.array(limit) + dx)
