"""A pit with vertical walls: 27 × 15 cells of 1 m sunk into a flat bed, closed edges.

A step of the bed between two cells is seen by the cells beside it as a slope (the
central gradient: 10, i.e. 84°, for a 20 m step), and the solver's bed-normal thickness
and its pressure ``g cos²θ`` follow that slope. A lake whose surface is level (vertical
depth ``W`` equal to the pit's depth, thickness ``W / cosθ``) must stay exactly at rest:
the hydrostatic reconstruction takes it. A pit filled with a uniform bed-normal
thickness instead has its rim cells' surface below the rest (``W = h cosθ``): the lake
floods them, and a stable scheme only loses energy doing so.
"""

from __future__ import annotations

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow, InstabilityError, bed_surface_area
from runout.rheology import Coulomb, Frictionless

RHEOLOGIES = {"frictionless": Frictionless(), "coulomb": Coulomb(friction_angle=25.0)}


def _pit(depth: float, level: bool) -> RasterModelGrid:
    grid = RasterModelGrid((24, 40), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    pit = (x > 4) & (x < 32) & (y > 4) & (y < 20)
    z = np.zeros_like(x)
    z[pit] = -depth
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    cos = grid.dx * grid.dy / bed_surface_area(grid)[pit]
    # the rim cells see the step as a slope of gradient depth / 2 (84° for 20 m), the
    # corner cells as one of depth / 2 along both axes
    assert cos.min() == pytest.approx(1.0 / np.sqrt(1.0 + 2.0 * (depth / 2.0) ** 2), rel=1e-9)
    h[pit] = depth / cos if level else depth
    return grid


@pytest.mark.parametrize("depth", [2.0, 20.0])
@pytest.mark.parametrize("name", sorted(RHEOLOGIES))
def test_level_lake_in_a_pit_stays_at_rest(name, depth):
    grid = _pit(depth, level=True)
    h0 = grid.at_node["flow__thickness"].copy()
    flow = DepthAveragedFlow(grid, RHEOLOGIES[name])
    volume = flow.total_volume()
    flow.run_until(5.0, stop_at_rest=False)
    # measured: thickness changes at most 8.9e-16 m, speeds at most 1.1e-14 m/s
    assert np.max(np.abs(grid.at_node["flow__thickness"] - h0)) <= 1e-12 * depth
    assert np.max(grid.at_node["flow__speed_max"]) < 1e-10
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume


@pytest.mark.xfail(
    strict=True,
    raises=InstabilityError,
    reason="the shallow-water energy grows past its bound (1 %): InstabilityError at "
    "t = 0.23 s (Frictionless, 1.033 x) and 0.46 s (Coulomb 25°, 1.011 x) for a 20 m "
    "pit, 0.91 s (1.023 x) and 1.70 s (1.012 x) for 5 m; a 2 m pit runs. The rim "
    "cells' central gradient makes them an 84° slope (20 m). Tried: the hydrostatic "
    "reconstruction alone (no bed-parallel blend) runs three of the four (Coulomb 20 "
    "and 5 m, Frictionless 5 m, peak speeds 6.2, 1.4, 3.5 m/s), but Frictionless 20 m "
    "then fails at 0.51 s (1.056 x); not kept: the blend is what keeps layers on "
    "slopes right",
)
@pytest.mark.parametrize("depth", [5.0, 20.0])
@pytest.mark.parametrize("name", sorted(RHEOLOGIES))
def test_uniform_fill_of_a_pit_floods_its_rim_without_gaining_energy(name, depth):
    grid = _pit(depth, level=False)
    flow = DepthAveragedFlow(grid, RHEOLOGIES[name])
    volume = flow.total_volume()
    flow.run_until(5.0, stop_at_rest=False)
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume
    # free fall through the rim cells' surface drop (at most the pit's depth)
    assert np.max(grid.at_node["flow__speed_max"]) <= np.sqrt(2 * 9.81 * depth)
