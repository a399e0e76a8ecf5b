"""Deposits sealed at rest leave the CFL rate (:mod:`runout.depthavg._sealing`).

A pond 20 m deep rests in a pit (a Coulomb material, δ = 25°, its surface level) while a
0.5 m slide runs down a 35° slope beside it onto a flat bed and stops there. The pond's
waves, ``sqrt(g W)`` = 14 m/s, are the fastest on the map, so without sealing they set
every step: ``dt = C / λ`` with ``λ = 2 sqrt(g W) / dx`` (C = 0.4). Sealed, the pond runs
at a Courant number of at most 1 once most of the material is at rest. Checked against
those exact step lengths: with sealing the steps of the tail, where the slide has
stopped, are between 0.9 and 1 times the pond's Courant-1 step (measured 0.998: 1400
steps in 40 s); without it they are C times it (0.399: 2808 steps). The pond stays
exactly as it was (thickness bit for bit, no velocity), the slide's deposit is the same
as without sealing to within 2 % of its release thickness (measured 7.3 mm of 0.5 m) and
reaches the same cell, and the mass ledger closes to 1e-12 of the release. Second order
does not seal: there the switch changes nothing, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow, bed_surface_area
from runout.rheology import Coulomb

POND_DEPTH = 20.0
SLIDE_THICKNESS = 0.5
SLIDE_VOLUME = SLIDE_THICKNESS * 7 * 11  # m³, 7 × 11 cells of 1 m² (about: 35° bed)
TAIL = (10.0, 40.0)  # s: the slide has stopped (it stops on the flat bed by about 8 s)


def _scene():
    grid = RasterModelGrid((24, 100), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = -math.tan(math.radians(35.0)) * np.clip(x - 40.0, 0.0, 30.0)
    pit = (x > 4) & (x < 32) & (y > 4) & (y < 20)
    z[pit] = -POND_DEPTH
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    # level surface: vertical depth POND_DEPTH, bed-normal thickness W / cosθ
    cos = grid.dx * grid.dy / bed_surface_area(grid)[pit]
    h[pit] = POND_DEPTH / cos
    h[(x > 42) & (x < 50) & (y > 6) & (y < 18)] = SLIDE_THICKNESS
    return grid, pit


def _run(seal: bool, order: int = 1, end: float = TAIL[1]):
    grid, pit = _scene()
    pond = grid.at_node["flow__thickness"][pit].copy()
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=25.0), order=order, seal_deposits=seal)
    released = flow.total_volume()
    flow.run_until(TAIL[0], stop_at_rest=False)
    steps, t = flow.steps, flow.time
    flow.run_until(end, stop_at_rest=False)
    mean_dt = (flow.time - t) / (flow.steps - steps)
    return grid, pit, pond, flow, released, mean_dt


@pytest.fixture(scope="module")
def runs():
    return {seal: _run(seal) for seal in (True, False)}


def _pond_step(grid) -> float:
    """The Courant-1 step of the pond: ``dx / (2 sqrt(g W))`` (flat floor, at rest)."""
    return grid.dx / (2.0 * math.sqrt(9.81 * POND_DEPTH))


@pytest.mark.parametrize(("seal", "low", "high"), [(True, 0.9, 1.0), (False, 0.4, 0.4)])
def test_tail_steps_against_the_ponds_courant_limit(runs, seal, low, high):
    grid, _, _, flow, _, mean_dt = runs[seal]
    ratio = mean_dt / _pond_step(grid)
    # (below: the steep cells at the pit's rim add a slope term to the rate, and the
    # last step of each run_until is cut short at its end time)
    assert low * 0.99 <= ratio <= high * (1.0 + 1e-9), ratio
    assert flow.max_courant <= flow.cfl * (1.0 + 1e-12)


def test_sealed_pond_does_not_change(runs):
    grid, pit, pond, _, _, _ = runs[True]
    np.testing.assert_array_equal(grid.at_node["flow__thickness"][pit], pond)
    assert np.all(grid.at_node["flow__speed_max"][pit] == 0.0)


def test_slide_deposit_as_without_sealing(runs):
    sealed, open_ = runs[True], runs[False]
    fronts = []
    for grid, pit, _, flow, released, _ in (sealed, open_):
        reached = (grid.at_node["flow__thickness_max"] > 0.01) & ~pit
        fronts.append(grid.x_of_node[reached].max())
        assert abs(flow.mass_balance()["imbalance"]) <= 1e-12 * released
        # the slide has stopped (0 m³ moving sealed, 3.7e-4 m³ of films not sealed)
        assert flow.moving_volume() <= 1e-4 * SLIDE_VOLUME
    assert fronts[0] == fronts[1]
    h_sealed = sealed[0].at_node["flow__thickness"]
    h_open = open_[0].at_node["flow__thickness"]
    assert np.max(np.abs(h_sealed - h_open)) <= 0.02 * SLIDE_THICKNESS


def test_second_order_does_not_seal():
    a = _run(True, order=2, end=12.0)
    b = _run(False, order=2, end=12.0)
    assert a[3].steps == b[3].steps
    np.testing.assert_array_equal(a[0].at_node["flow__thickness"], b[0].at_node["flow__thickness"])
