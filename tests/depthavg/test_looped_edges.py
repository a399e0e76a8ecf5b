"""Looped edges: what crosses one enters on the far side, also where a looped edge
meets a wall (issue 13: the corner ghosts had a wall's geometry and let material out of
both looped edges; cells on the far side that held nothing were not updated)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Voellmy


def _y_looped_channel(ny: int, nx: int = 20, slope: float = 10.0) -> RasterModelGrid:
    """Looped in y, walls at both x ends, the bed sloping down towards +x."""
    grid = RasterModelGrid((ny, nx), xy_spacing=1.0)
    grid.add_field("topographic__elevation", -math.tan(math.radians(slope)) * grid.x_of_node,
                   at="node")  # fmt: skip
    grid.add_zeros("flow__thickness", at="node")
    grid.set_looped_boundaries(True, False)
    status = np.array(grid.status_at_node).reshape(grid.shape)
    for col in (0, -1):
        status[:, col][status[:, col] == grid.BC_NODE_IS_FIXED_VALUE] = grid.BC_NODE_IS_CLOSED
    grid.status_at_node = status.ravel()
    return grid


@pytest.mark.parametrize("order", [1, 2])
def test_looped_edge_meeting_a_wall_is_periodic(order):
    """A layer uniform along a looped y axis stays uniform and keeps its volume where
    the looped edges meet the walls (the corner ghosts once had a wall's geometry and
    let material out of both looped edges)."""
    grid = _y_looped_channel(12)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core & (grid.x_of_node < 15)] = 0.5
    flow = DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.05, turbulence_coefficient=500),
                             order=order)  # fmt: skip
    flow.run_one_step(1.0)
    assert abs(flow.mass_balance()["imbalance"]) < 1e-12 * flow.total_volume()
    h = grid.at_node["flow__thickness"].reshape(grid.shape)[1:-1, 1:-1]
    assert np.ptp(h, axis=0).max() < 1e-12  # uniform along y
    assert np.abs(grid.at_node["flow__velocity_y"][core]).max() < 1e-12


def test_looped_edge_far_side_receives_what_crosses():
    """Material crossing a looped edge enters the cells on the far side even where
    nothing was there before (they join the active set)."""
    grid = _y_looped_channel(60, slope=0.0)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    near_south = core & (grid.y_of_node < 5.5) & (grid.x_of_node > 4) & (grid.x_of_node < 15)
    grid.at_node["flow__thickness"][near_south] = 0.5
    vy = grid.add_zeros("flow__velocity_y", at="node")
    vy[near_south] = -3.0  # towards the looped south edge
    flow = DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.05, turbulence_coefficient=500))
    released = flow.total_volume()
    flow.run_one_step(2.0)
    assert flow.total_volume() == pytest.approx(released, rel=1e-12)
    h = grid.at_node["flow__thickness"]
    assert h[core & (grid.y_of_node > 40)].sum() * grid.dx * grid.dy > 0.2 * released
