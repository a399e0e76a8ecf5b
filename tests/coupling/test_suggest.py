"""suggest_zones: candidate zones at structures, drops and constrictions, with reasons."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.coupling import suggest_zones
from runout.dem import Box


def _cliff_slope():
    """30° down to x = 100 m, a 70° cliff to x = 120 m, then 10°."""
    grid = RasterModelGrid((20, 100), xy_spacing=2.0)
    x = grid.x_of_node
    t30, t70, t10 = (math.tan(math.radians(a)) for a in (30, 70, 10))
    z = np.where(x < 100, -t30 * x, -t30 * 100 - t70 * np.minimum(x - 100, 20))
    z = np.where(x > 120, z - t10 * (x - 120), z)
    grid.add_field("topographic__elevation", z + 500.0, at="node")
    return grid


def test_a_cliff_and_a_structure_are_suggested_with_their_reasons():
    grid = _cliff_slope()
    dam = Box(center=(160.0, 20.0, 0.0), half_extents=(1.0, 10.0, 2.0))
    out = suggest_zones(grid, [dam], steep_angle=50.0)
    reasons = [s.reason for s in out]
    assert len(out) == 2, reasons
    assert "structure 0 (Box at x = 160" in reasons[0]
    assert "drop steeper than 50°" in reasons[1] and "up to 70°" in reasons[1]
    cliff = out[1].zone.place(grid)
    x = grid.x_of_node[cliff.nodes]
    # the cliff (100 < x < 120) and three cells of padding, not the slopes beyond
    assert x.min() >= 100 - 2 * 4 and x.max() <= 120 + 2 * 4
    assert out[0].zone.structures == (dam,)


def test_a_gentle_slope_gets_no_suggestion():
    grid = RasterModelGrid((10, 30), xy_spacing=5.0)
    grid.add_field("topographic__elevation", -0.5 * grid.x_of_node, at="node")
    assert suggest_zones(grid) == []


def test_a_constriction_of_a_flow_footprint_is_found():
    grid = RasterModelGrid((21, 60), xy_spacing=1.0)
    grid.add_field("topographic__elevation", -0.3 * grid.x_of_node, at="node")
    x, y = grid.x_of_node, grid.y_of_node
    half = np.where(np.abs(x - 30) < 4, 1.0, 6.0)  # 3 m wide for 8 m, 13 m elsewhere
    h = np.where(np.abs(y - 10) <= half, 1.0, 0.0)
    out = suggest_zones(grid, flow_thickness=h, constriction_width=5.0, grain_diameter=0.5)
    assert len(out) == 1 and "constriction 3.0 m wide" in out[0].reason
    cells = out[0].zone.place(grid)
    assert 22 <= grid.x_of_node[cells.nodes].min() and grid.x_of_node[cells.nodes].max() <= 38


def test_bad_suggestion_input_is_refused():
    grid = _cliff_slope()
    with pytest.raises(ValueError, match="steep_angle"):
        suggest_zones(grid, steep_angle=95.0)
    with pytest.raises(ValueError, match="off the grid"):
        suggest_zones(grid, [Box(center=(900.0, 0.0, 0.0), half_extents=(1.0, 1.0, 1.0))])
