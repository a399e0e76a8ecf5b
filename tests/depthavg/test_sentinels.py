"""The driver's sentinel cells (how dormant DEM zones are watched): a call of
``_run_steps`` with sentinels ends after exactly the step that first leaves material in
one of them, with the state of a run looked at after every step, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.depthavg import _driver as drv
from runout.depthavg._layout import PAD
from runout.rheology import Coulomb


def _slope(order: int) -> DepthAveragedFlow:
    grid = RasterModelGrid((10, 40), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", (80.0 - x) * math.tan(math.radians(25.0)), at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > 6.0) & (x < 16.0) & (np.abs(y - 9.0) < 4.0)] = 1.0
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=20.0, density=1590.0), order=order)
    flow._sync_in()
    return flow


@pytest.mark.parametrize("order", [1, 2])
def test_a_call_ends_after_the_step_that_wets_a_sentinel(order):
    # a column of cells 30 m downslope of the release's front
    rows = np.arange(3, 7) + PAD
    cells = np.column_stack([rows, np.full(rows.size, 23 + PAD)]).astype(np.int64)
    one = _slope(order)  # looked at after every step
    n_ref = None
    for n in range(1, 5000):
        one._run_steps(1, 60.0)
        if np.any(one._state[0][cells[:, 0], cells[:, 1]] > 0.0):
            n_ref = n
            break
    assert n_ref is not None and n_ref > 10  # many steps before material gets there
    watched = _slope(order)
    status = watched._run_steps(5000, 60.0, sentinels=cells)
    assert status == drv.SENTINEL
    assert watched._steps == n_ref
    assert watched.time == one.time
    assert np.array_equal(watched._state, one._state)
    # without sentinels the same call runs to its target
    free = _slope(order)
    assert free._run_steps(5000, 1.0) == drv.REACHED
    assert free.time == pytest.approx(1.0, abs=1e-12)
