"""The active set: wet cells plus a halo, not the films a flow leaves behind.

A Coulomb release (δ = 20°) runs down a 35° slope onto a flat bed and stops there; the
slope behind it keeps films thinner than the wet threshold. Checked: there are such films, and
none of the cells more than the halo away from a wet cell is active; what lies outside
the active set does not change while the run goes on (bitwise); the mass ledger closes
to 1e-12 of the release while rows leave the active set.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb


@pytest.fixture(scope="module")
def stopped_flow():
    # downhill along y: the rows behind the flow leave the active set (their lower y
    # faces are then those below the first active row)
    grid = RasterModelGrid((160, 24), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = -math.tan(math.radians(35.0)) * np.minimum(y, 80.0) + 0.02 * np.sin(0.7 * x)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    h[(y > 5.0) & (y < 20.0) & (np.abs(x - 11.5) < 6.0)] = 1.5
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=20.0))
    released = flow.total_volume()
    flow.run_until(2.0, stop_at_rest=False)
    first = int(flow._active[4][0])
    flow.run_until(30.0, stop_at_rest=False)
    assert int(flow._active[4][0]) > first + 50  # rows have left the active set
    return grid, flow, released


def _wet_and_window(flow):
    V = flow._state[0]
    core = flow._layout.status == 0
    wet = core & (V * flow._geometry.cth >= flow.wet_threshold)
    lo, hi = flow._active[0], flow._active[1]
    cols = np.arange(V.shape[1])
    window = (cols[None, :] >= lo[:, None]) & (cols[None, :] < hi[:, None])
    return V, core, wet, window


def test_films_left_behind_do_not_keep_their_rows_active(stopped_flow):
    _, flow, _ = stopped_flow
    V, core, wet, window = _wet_and_window(flow)
    films = core & (V > 0.0) & ~wet
    assert films.sum() > 100  # the slope keeps films
    assert np.any(films & ~window)  # and the active set leaves them out
    # every active cell lies within the halo (one cell at first order) of a wet cell's
    # row extent: none far from any wet cell
    halo = flow.order
    near = np.zeros_like(wet)
    for j in range(V.shape[0]):
        rows = wet[max(0, j - halo) : j + halo + 1]
        columns = np.nonzero(rows.any(axis=0))[0]
        if columns.size:
            near[j, max(0, columns.min() - halo) : columns.max() + halo + 1] = True
    assert not np.any(window & ~near)
    assert np.all(window[wet])  # and every wet cell is active


def test_what_lies_outside_the_active_set_stays_as_it_is(stopped_flow):
    _, flow, released = stopped_flow
    V0 = flow._state[0].copy()
    _, _, _, window = _wet_and_window(flow)
    flow.run_until(flow.time + 5.0, stop_at_rest=False)
    _, _, _, later = _wet_and_window(flow)
    outside = ~(window | later)
    np.testing.assert_array_equal(flow._state[0][outside], V0[outside])
    assert abs(flow.mass_balance()["imbalance"]) <= 1e-12 * released
    assert abs(flow.total_volume() - released) <= 1e-12 * released  # closed: all of it
