"""Small scenes for the coupling tests: a channel on a slope, a bowl, an open slope."""

from __future__ import annotations

import math

import numpy as np
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb

DRY_BULK = 0.6 * 2650.0
"""The bulk density of dry grains at the zones' default solid fraction (kg/m³)."""


def channel(nx: int = 60, slope: float = 25.0, release=(10.0, 30.0), open_end: bool = True):
    """A 2 m grid sloping towards +x with side walls; 1 m released between x0 and x1."""
    grid = RasterModelGrid((12, nx), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = (2.0 * nx - x) * math.tan(math.radians(slope))
    z = z + np.where(np.abs(y - 11.0) > 8.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > release[0]) & (x < release[1]) & (np.abs(y - 11.0) < 6.0)] = 1.0
    grid.set_closed_boundaries_at_grid_edges(not open_end, True, True, True)
    return grid


def bowl(nx: int = 50):
    """A parabolic valley along x (closed edges); 1 m released on its west flank."""
    grid = RasterModelGrid((8, nx), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    xc = x.max() / 2.0
    z = 0.012 * (x - xc) ** 2 + np.where(np.abs(y - 7.0) > 5.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > 6.0) & (x < 16.0) & (np.abs(y - 7.0) < 4.0)] = 0.6
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def box(x0: float, x1: float, y0: float = -1.0, y1: float = 100.0):
    """A rectangle as a polygon."""
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def coulomb_flow(grid, friction_angle: float = 20.0, **kwargs) -> DepthAveragedFlow:
    """The continuum with the dry grains' bulk density."""
    return DepthAveragedFlow(
        grid, Coulomb(friction_angle=friction_angle, density=DRY_BULK), **kwargs
    )


def open_slope(
    nx: int = 111,
    ny: int = 32,
    slope: float = 30.0,
    toe: float = 100.0,
    release=(10.0, 30.0),
    depth: float = 2.0,
):
    """A 2 m grid: a plane at ``slope`` down to x = ``toe``, then flat, wide enough that
    the flow reaches no edge (all closed); ``depth`` released 12 m wide in the middle."""
    grid = RasterModelGrid((ny, nx), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = np.maximum(toe - x, 0.0) * math.tan(math.radians(slope))
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > release[0]) & (x < release[1]) & (np.abs(y - (ny - 1.0)) < 6.0)] = depth
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid
