"""Nodes without data (NaN elevation) are accepted by the solver when they are closed
(this replaces a test of the same name that ran one step and checked nothing)."""

from __future__ import annotations

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Frictionless

NODATA = 14  # row 2, column 2: an interior node of the 5 x 6 grid
RELEASE = [15, 16, 21, 22]  # 1 m on four core nodes east and north-east of it
STATE = ("flow__thickness", "flow__velocity_x", "flow__velocity_y", "flow__speed")
PEAKS = ("flow__thickness_max", "flow__speed_max", "flow__pressure_max")


def _grid(closed: bool) -> RasterModelGrid:
    grid = RasterModelGrid((5, 6), xy_spacing=1.0)
    z = grid.add_zeros("topographic__elevation", at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    z[NODATA] = np.nan
    if closed:
        grid.status_at_node[NODATA] = grid.BC_NODE_IS_CLOSED
    h[RELEASE] = 1.0
    return grid


def test_nodata_nodes_may_be_nan_when_closed():
    # the same NaN on a node that is not closed is refused, naming the node
    with pytest.raises(ValueError, match=f"not finite at 1 node.*node {NODATA} "):
        DepthAveragedFlow(_grid(closed=False), Frictionless())

    grid = _grid(closed=True)
    flow = DepthAveragedFlow(grid, Frictionless())
    assert flow.total_volume() == pytest.approx(4.0, rel=1e-12)
    for _ in range(10):
        flow.run_one_step(0.05)
    assert flow.time == pytest.approx(0.5, rel=1e-12)

    at = grid.at_node
    others = np.arange(grid.number_of_nodes) != NODATA
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    # a closed domain: the 4 m³ released are all still there, to round-off
    assert flow.total_volume() == pytest.approx(4.0, rel=1e-12)
    assert at["flow__thickness"][core].sum() * grid.dx * grid.dy == pytest.approx(4.0, rel=1e-12)
    # every other node holds finite numbers: the NaN did not leak into the flow
    for name in STATE + PEAKS:
        assert np.all(np.isfinite(at[name][others])), name
    reached = np.isfinite(at["flow__arrival_time"])
    assert np.all(at["flow__thickness_max"][core & ~reached] < flow.arrival_threshold)
    # the nodata node itself: a wall that holds no material and is never reached
    for name in STATE + PEAKS:
        assert at[name][NODATA] == 0.0, name
    assert np.isnan(at["flow__arrival_time"][NODATA])
    # the input elevation is left as it was (NaN stays NaN, the rest 0)
    assert np.isnan(at["topographic__elevation"][NODATA])
    assert np.all(at["topographic__elevation"][others] == 0.0)
    # the flow moved: it went round the wall to the node west of it within 0.5 s
    west = NODATA - 1
    assert at["flow__thickness"][west] > 1e-3
    assert 0.0 < at["flow__arrival_time"][west] < 0.5
    assert at["flow__speed_max"].max() > 1.0
