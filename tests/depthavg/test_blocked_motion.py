"""Material held up against a deposit at rest comes to rest itself.

A V-shaped trough (a strip across it: 5 m cells, flanks at 37°, closed ends) with a
0.5 m bed-normal Coulomb layer (δ = 24.2°) on both flanks: the flanks are steeper than
δ, so the layer slides into the axis, where it gathers as a deposit; the cells beside
the axis keep the part of it that leans on that deposit. A Coulomb deposit whose
surface is flatter than δ everywhere is at rest.

Before the flank cells kept the weight of their surface's shape when they moved
against the deposit (and counted the films above them as a surface), they never
stopped: the bed-parallel reconstruction presented them to the deposit as a layer
parallel to the flank, which the deposit's deeper face pushed back, so that no mass
crossed while they kept sliding (measured: 2.0 m/s at first order, 1.16 m/s at second
order, at 100 s, the run going to its end time). Now (measured): at rest at 8.2 s (first
order) and 51.1 s (second order), the surface between the flank cells and the axis at
5.1° and 4.3°.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb

DX, FLANK, DELTA, THICKNESS = 5.0, 37.0, 24.2, 0.5
END = 60.0


def _trough():
    n = int(60 / DX)
    grid = RasterModelGrid((3, n + 3), xy_spacing=DX, xy_of_lower_left=(-DX, 0.0))
    x = grid.x_of_node
    grid.add_field("topographic__elevation", np.abs(x - 30.0) * math.tan(math.radians(FLANK)),
                   at="node")  # fmt: skip
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    h[(grid.status_at_node == grid.BC_NODE_IS_CORE) & (np.abs(x - 30.0) < 20.0)] = THICKNESS
    return grid


@pytest.mark.parametrize("order", [1, 2])
def test_coulomb_layer_in_a_trough_comes_to_rest(order):
    grid = _trough()
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=DELTA), order=order)
    volume = flow.total_volume()
    flow.run_until(END)
    core = grid.core_nodes
    h = grid.at_node["flow__thickness"][core]
    z = grid.at_node["topographic__elevation"][core]
    x = grid.x_of_node[core]
    print(f"order {order}: at rest at {flow.time:.2f} s, {flow.steps} steps")
    assert flow.time < END
    assert np.all(grid.at_node["flow__speed"][core] == 0.0)
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume
    # the deposit: the axis holds most of it, and the surface between wet neighbours
    # is flatter than the friction angle (statically admissible)
    axis = np.argmin(np.abs(x - 30.0))
    assert h[axis] > 5.0 * THICKNESS
    slope = np.where(np.abs(x - 30.0) < 1e-9, 0.0, FLANK)
    eta = z + h * np.cos(np.radians(slope))
    wet = h >= flow.arrival_threshold
    both = wet[1:] & wet[:-1]
    angles = np.degrees(np.arctan(np.abs(np.diff(eta)) / DX))[both]
    print(f"surface angles between wet neighbours: {np.round(angles, 2)}")
    assert both.sum() >= 2
    assert np.all(angles <= DELTA)
    # and it is an equilibrium of the scheme: further steps move nothing but the films
    # (thinner than the wet threshold) above the flank cells, which drain into them
    # (measured: 1.1e-6 and 1.7e-6 m over 5 s)
    before = grid.at_node["flow__thickness"].copy()
    films = before < flow.wet_threshold
    for _ in range(100):
        flow.run_one_step(0.05)
    after = grid.at_node["flow__thickness"]
    assert np.all(grid.at_node["flow__speed"] == 0.0)
    assert after[core][axis] == before[core][axis]
    assert np.max(np.abs(after - before)) <= np.sum(before[films])
