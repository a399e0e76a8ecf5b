"""Zones: what is refused, and what a zone is on its grid."""

from __future__ import annotations

import numpy as np
import pytest

from runout.coupling import CoupledFlow, Zone
from runout.dem import Box, Fluid

from .scenes import DRY_BULK, box, channel, coulomb_flow


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "exactly one of polygon and nodes"),
        ({"polygon": box(0, 1), "nodes": [5]}, "exactly one of polygon and nodes"),
        ({"polygon": [(0, 0), (1, 1)]}, "at least three"),
        ({"polygon": box(60, 80), "solid_fraction": 0.0}, "solid_fraction"),
        ({"polygon": box(60, 80), "solid_fraction": 0.8}, "densest"),
        ({"polygon": box(60, 80), "solid_fraction": 0.7}, "one size pack at random"),
        ({"polygon": box(60, 80), "grain_diameter": -0.1}, "positive"),
        ({"polygon": box(60, 80), "grain_diameter": [(0.2, 0.5), (0.4, 0.4)]}, "sum to 1"),
        ({"polygon": box(60, 80), "margin_cells": 0}, "margin_cells"),
        ({"polygon": box(60, 80), "structures": ["dam"]}, "Box, Cylinder or Plane"),
    ],
)
def test_bad_zone_is_refused(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        Zone(**kwargs)


def test_zone_outside_the_terrain_is_refused():
    grid = channel()
    with pytest.raises(ValueError, match="holds no core node"):
        CoupledFlow(coulomb_flow(grid), [Zone(polygon=box(500, 600))])


def test_grains_larger_than_a_cell_are_refused():
    grid = channel()
    with pytest.raises(ValueError, match="larger than a cell"):
        CoupledFlow(coulomb_flow(grid), [Zone(polygon=box(60, 80), grain_diameter=3.0)])


def test_overlapping_zones_are_refused():
    grid = channel()
    zones = [Zone(polygon=box(60, 80)), Zone(polygon=box(70, 90), name="second")]
    with pytest.raises(ValueError, match="second overlaps another zone"):
        CoupledFlow(coulomb_flow(grid), zones)


def test_structure_outside_its_zone_is_refused():
    grid = channel()
    dam = Box(center=(100.0, 11.0, 10.0), half_extents=(0.5, 8.0, 2.0))
    with pytest.raises(ValueError, match=r"structure 0 .* lies outside the zone"):
        CoupledFlow(coulomb_flow(grid), [Zone(polygon=box(60, 80), structures=[dam])])


def test_bulk_density_must_match_the_rheology():
    grid = channel()
    flow = coulomb_flow(grid)
    # dry grains match (0.6 × 2650 = 1590); with water in the pores they do not
    CoupledFlow(flow, [Zone(polygon=box(60, 80))])
    with pytest.raises(ValueError, match=r"1990 kg/m³ differs .* 1590 kg/m³") as err:
        CoupledFlow(flow, [Zone(polygon=box(60, 80))], fluid=Fluid(density=1000.0))
    # the suggested solid fraction matches
    phi = float(str(err.value).rsplit("solid fraction of ", 1)[1].split()[0])
    assert phi * 2650 + (1 - phi) * 1000 == pytest.approx(DRY_BULK, rel=1e-3)


def test_zone_cells_margin_and_window():
    grid = channel()
    zone = Zone(polygon=box(60.5, 79.5), margin_cells=2)
    cells = zone.place(grid)
    x = grid.x_of_node
    assert set(np.unique(x[cells.nodes])) == {62.0, 64.0, 66.0, 68.0, 70.0, 72.0, 74.0, 76.0, 78.0}
    # the margin: core nodes within two cells, outside the zone
    assert set(np.unique(x[cells.margin])) == {58.0, 60.0, 80.0, 82.0}
    assert not np.any(cells.inside[cells.margin])
    assert cells.bounds[0] == 58.0 and cells.bounds[2] == 82.0
