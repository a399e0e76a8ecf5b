"""The energy check and a release just above the lowest point of the domain.

A frictionless 0.5 m layer, 20 m long, on a 37° plane of 5 m (map) cells with a closed
lower end. High above the domain's lowest cell it runs (measured: 8 s, peak speed
47.5 m/s); at the foot of the plane, touching the closed end or six cells above it, the
shallow-water energy check stops it. The check compares the energy, potential energy
counted above the lowest core bed and at each cell's centre, with 1.01 times the
released material's: at the foot that budget is small (the material can drop only a few
metres), while the first steps put the mass that the rear rarefaction carries upslope
into the dry cell above, whose centre is 3.77 m higher (the exact rear edge climbs
about 0.8 m; measured with 2 cells against the closed end and 0.02 s steps: the energy
of that dry cell rises by 0.20 and 0.37 m³/s² per unit area in the first two steps,
while the cell it fills from loses 0.10 and 0.19): an error of the energy's cell-centred
accounting rather than of the flow, which the check cannot tell apart from a blow-up.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow, InstabilityError
from runout.rheology import Frictionless

SLOPE, DX, THICKNESS, CELLS = 37.0, 5.0, 0.5, 4


def _plane(length: float, above_foot: float) -> RasterModelGrid:
    n = int(length / DX)
    grid = RasterModelGrid((3, n + 2), xy_spacing=DX, xy_of_lower_left=(-0.5 * DX, 0.0))
    x = grid.x_of_node
    grid.add_field("topographic__elevation", (length - x) * math.tan(math.radians(SLOPE)),
                   at="node")  # fmt: skip
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    lower = length - above_foot
    h[core & (x > lower - CELLS * DX) & (x < lower)] = THICKNESS
    return grid


def _run(grid: RasterModelGrid, end: float):
    flow = DepthAveragedFlow(grid, Frictionless())
    volume = flow.total_volume()
    flow.run_until(end)
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume
    return flow


def test_release_high_above_the_lowest_cell_runs():
    grid = _plane(300.0, 230.0)
    z = grid.at_node["topographic__elevation"]
    theta = math.radians(SLOPE)
    # the release's highest bed point (its top cell's upper face), plus the dam break's
    # (2 c0)^2 / 2g = 2 h0 cos(theta): the bound of a frictionless release on a plane
    head = z[grid.at_node["flow__thickness"] > 0].max() + 0.5 * DX * math.tan(theta)
    head += 2.0 * THICKNESS * math.cos(theta)
    _run(grid, 8.0)
    peak = float(np.max(grid.at_node["flow__speed_max"]))
    print(f"peak speed {peak:.2f} m/s, bound {math.sqrt(2.0 * 9.81 * head):.2f} m/s")
    assert 0.0 < peak <= math.sqrt(2.0 * 9.81 * head)


@pytest.mark.xfail(
    strict=True,
    raises=InstabilityError,
    reason="measured: InstabilityError at step 1, t = 0 s (1.050 x the energy budget) "
    "touching the closed end, and at step 5, t = 1.19 s (1.025 x) six cells above it; "
    "Coulomb 24.2 deg runs from six cells up but not touching (1.017 x at step 1); with "
    "2 cells instead of 4, 1.146 x. An allowance for material lying lower in its cells "
    "than their centres (g V (dx|dz/dx| + dy|dz/dy|)/2) lets these run, but also let the "
    "5 m pit fill (test_vertical_walls, Coulomb) run to 13.1 m/s where free fall allows 9.9 m/s: "
    "not kept",
)
@pytest.mark.parametrize("above_foot", [0.0, 30.0])
def test_release_at_the_foot_runs(above_foot):
    grid = _plane(100.0, above_foot)
    _run(grid, 20.0)
