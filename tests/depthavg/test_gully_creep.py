"""A Coulomb deposit in a V-shaped gully must come to rest (today it creeps).

The gully: 600 × 120 m, 5 m cells, flanks at 30°, its axis falling at 34° down to
x = 300 m and level beyond, closed edges. Released: 12,548 m³ (Coulomb δ = 24.2°) filling
the gully between x = 150 and 300 m up to a surface at 26° along the axis, 15 m above
the axis at x = 300 m (14.1 m deep at most). The surface is steeper than δ, so the body
slumps; a Coulomb material can then only come to rest, in a finite time, with its
surface nowhere steeper than δ.

This is the real-terrain creep (avaWog's Coulomb body moving at 0.6–1 m/s for hundreds
of seconds, README "Speed spikes") in a scene that runs in a second.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb

DX, DELTA = 5.0, 24.2


def _gully():
    grid = RasterModelGrid((int(120 / DX), int(600 / DX)), xy_spacing=DX)
    x, y = grid.x_of_node, grid.y_of_node - 60.0
    z = np.where(x < 300.0, (300.0 - x) * math.tan(math.radians(34.0)), 0.0)
    z = z + np.abs(y) * math.tan(math.radians(30.0))
    grid.add_field("topographic__elevation", z, at="node")
    surface = (300.0 - x) * math.tan(math.radians(26.0)) + 15.0
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    h = np.clip(surface - z, 0.0, None) * (core & (x > 150.0) & (x < 300.0))
    grid.add_field("flow__thickness", h, at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


END = 120.0


@pytest.fixture(scope="module")
def gully_run():
    """The gully run to rest or to :data:`END`, with its released volume."""
    flow = DepthAveragedFlow(_gully(), Coulomb(friction_angle=DELTA))
    volume = flow.total_volume()
    flow.run_until(END)
    return flow, volume


def test_gully_release_and_its_ledger(gully_run):
    flow, volume = gully_run
    assert volume == pytest.approx(12548.45, rel=1e-5)
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="it creeps (first order, measured): the cells thicker than 0.5 m move at "
    "0.08 m/s (volume-weighted) from 15 s to 300 s and the front (0.1 m) advances from "
    "345 to 395 m; 0.10-0.15 m/s before motion against a deposit at rest kept its "
    "surface's weight (a3ce62d). Second order: 0.043 m/s to 300 s; 2.5 m cells: "
    "0.03-0.04 m/s, the front 347 -> 372 m from 45 to 270 s. At 300 s no mass crosses a "
    "face between two held cells (the held-face lock works); the moving thick cells lie "
    "on the flanks and in the axis above the break, their surface along the velocity at "
    "17-23 deg by central differences of the surface. Their momentum budget over one "
    "0.01 s step at 300 s (the same state stepped frictionless, against the static "
    "friction mu g V cos(theta) / L): the explicit drive equals the static friction to "
    "0.1-0.6 % in every moving cell (axis 3.013 against 3.030, flanks 2.754 against "
    "2.756, the thin front 3.306 against 3.308 m/s2): the body sits at the yield limit "
    "and slides with no net force. The depth diffusion of the HLL mass flux drives it: "
    "with that term halved (a diagnostic, not kept) the creep halves (0.08 -> "
    "0.04 m/s at 60-300 s, the front 390 -> 370 m); at a tenth the run blows up at "
    "0.33 s; keeping only the part of the surface step the friction cannot hold (also "
    "tried) slows the body to 0.01-0.02 m/s but lets a sheet run to the end of the "
    "gully (590 m)",
)
def test_coulomb_deposit_in_a_gully_comes_to_rest(gully_run):
    flow, _ = gully_run
    assert flow.time < END
