"""The coupling benchmarks' channel scene (no side effects on import: the runout package
is whichever ``PYTHONPATH`` gives, so that before/after comparisons can import it).

A 2 m grid falling at 25° towards +x, 5 m high banks beyond 8 m of the axis, closed on
three sides, 1 m of dry grains' bulk (φ 0.6 × 2650 kg/m³) released over x 10–30 m.
"""

from __future__ import annotations

import math

import numpy as np
from landlab import RasterModelGrid

BULK = 0.6 * 2650.0
"""Bulk density of the grains' layer (kg/m³): solid fraction 0.6 of 2650 kg/m³ grains."""


def channel() -> RasterModelGrid:
    """The channel, with ``topographic__elevation`` and the release's ``flow__thickness``."""
    grid = RasterModelGrid((12, 60), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = (120.0 - x) * math.tan(math.radians(25.0)) + np.where(np.abs(y - 11.0) > 8.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > 10.0) & (x < 30.0) & (np.abs(y - 11.0) < 6.0)] = 1.0
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    return grid
