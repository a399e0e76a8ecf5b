"""A sharp section, 30° down to x = 300 m, a 75° cliff to 360 m, then 10°, 2 m cells.

A frictionless release must cross the breaks without an instability and never run
faster than free fall from the top of its release plus its dam-break spreading speed;
a Voellmy flow must never run faster past the break than the energy of its speed at
the break and the drop allow, and must flow on down the 10° slope below the cliff (it
stopped at the cliff's foot when the concave break destroyed its energy).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.constants import GRAVITY
from runout.depthavg import DepthAveragedFlow
from runout.rheology import Frictionless, Voellmy

RELEASE = (10.0, 50.0)
THICKNESS = 0.5


def _bed(x):
    t30, t75, t10 = (math.tan(math.radians(a)) for a in (30.0, 75.0, 10.0))
    upper = -t30 * x
    cliff = -t30 * 300.0 - t75 * (x - 300.0)
    lower = -t30 * 300.0 - t75 * 60.0 - t10 * (x - 360.0)
    return 500.0 + np.where(x < 300.0, upper, np.where(x < 360.0, cliff, lower))


def _run(rheology, t_end):
    dx = 2.0
    grid = RasterModelGrid((3, 452), xy_spacing=dx, xy_of_lower_left=(-dx, 0.0))
    grid.add_field("topographic__elevation", _bed(grid.x_of_node), at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    x = grid.x_of_node
    h[(grid.status_at_node == 0) & (x > RELEASE[0]) & (x < RELEASE[1])] = THICKNESS
    flow = DepthAveragedFlow(grid, rheology)
    flow.run_until(t_end)  # raises InstabilityError if it blows up

    def row(name):
        return grid.at_node[name].reshape(3, -1)[1, 1:-1]

    return flow, grid.x_of_node.reshape(3, -1)[1, 1:-1], row


def test_frictionless_release_never_outruns_free_fall_from_its_top():
    _, x, row = _run(Frictionless(), 40.0)
    peak = row("flow__speed_max")
    beyond = x > RELEASE[1]  # where the material has fallen from its release
    free_fall = np.sqrt(2.0 * GRAVITY * np.maximum(_bed(np.array(RELEASE[0])) - _bed(x), 0.0))
    # Ritter's front runs 2 sqrt(g h0 cosθ) ahead of a frame that free-falls along the
    # bed (Mangeney et al. 2000): the exact bound for a release of depth h0
    spreading = 2.0 * math.sqrt(GRAVITY * THICKNESS * math.cos(math.radians(30.0)))
    ratio = peak[beyond] / (free_fall[beyond] + spreading)
    print(f"frictionless: peak {peak.max():.1f} m/s, max ratio to the bound {ratio.max():.3f}")
    assert ratio.max() <= 1.0
    cliff = (x > 300.0) & (x < 360.0)
    assert peak[cliff].max() > 0.9 * free_fall[cliff].max()  # it did fall


def test_voellmy_flow_keeps_within_its_energy_past_the_cliff_and_runs_on():
    _, x, row = _run(Voellmy(friction_coefficient=0.155, turbulence_coefficient=4000.0), 300.0)
    peak = row("flow__speed_max")
    at_break = peak[np.searchsorted(x, 298.0)]
    past = x > 300.0
    drop = _bed(np.array(298.0)) - _bed(x[past])
    bound = np.sqrt(at_break**2 + 2.0 * GRAVITY * np.maximum(drop, 0.0))
    ratio = peak[past] / bound
    reached = x[row("flow__thickness_max") >= 0.01]
    print(f"voellmy: {at_break:.1f} m/s at the break, max ratio past it {ratio.max():.3f}, "
          f"farthest {reached.max():.0f} m")  # fmt: skip
    assert ratio.max() <= 1.0
    assert reached.max() > 500.0  # on down the 10° slope (steeper than atan 0.155)
    assert peak[(x > 380.0) & (x < 480.0)].min() > 1.0


@pytest.mark.parametrize("order", [1, 2])
def test_no_instability_at_the_breaks(order):
    """The frictionless release across both breaks at both orders: finite, conserved."""
    dx = 2.0
    grid = RasterModelGrid((3, 452), xy_spacing=dx, xy_of_lower_left=(-dx, 0.0))
    grid.add_field("topographic__elevation", _bed(grid.x_of_node), at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    x = grid.x_of_node
    h[(grid.status_at_node == 0) & (x > RELEASE[0]) & (x < RELEASE[1])] = THICKNESS
    flow = DepthAveragedFlow(grid, Frictionless(), order=order)
    volume = flow.total_volume()
    flow.run_until(30.0, stop_at_rest=False)
    assert np.all(np.isfinite(grid.at_node["flow__speed"]))
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume
