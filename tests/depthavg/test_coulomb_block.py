"""A Coulomb block on a slope: slides at g(sinθ − cosθ tanδ), or stops and stays stopped."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.constants import GRAVITY
from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import coulomb_block_acceleration
from runout.rheology import Coulomb
from tests.depthavg.scenes import channel, core_row, release


def _block(slope, friction, speed0=0.0, order=1):
    grid = channel(400, 200.0, -20.0, slope=slope)
    c = math.cos(math.radians(slope))
    xi = grid.x_of_node / c
    release(grid, (xi > 0.0) & (xi < 20.0), 1.0)
    grid.at_node["flow__velocity_x"] = np.where(
        grid.at_node["flow__thickness"] > 0, speed0 * c, 0.0
    )
    flow = DepthAveragedFlow(
        grid,
        Coulomb(friction_angle=friction),
        order=order,
        wet_threshold=1e-6,
        rest_speed=0.0,
        stop_energy_fraction=0.0,  # only the exact stop (every cell held) ends a run
    )
    return grid, flow, c


def _mean_speed(grid):
    h = core_row(grid, "flow__thickness")
    return float((h * core_row(grid, "flow__speed")).sum() / h.sum())


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize(("slope", "friction"), [(35.0, 25.0), (45.0, 20.0)])
def test_sliding_block_accelerates_at_coulomb_rate(slope, friction, order):
    """Released sliding at 8 m/s (> 2 sqrt(g h cosθ)), so that even the spreading rear
    edge moves downslope and friction is kinetic everywhere.

    (Released at rest, the rear edge is pushed uphill by the pressure of its cliff and
    held by static friction for a moment, which is physical and speeds the centre of
    mass up transiently.)
    """
    grid, flow, _ = _block(slope, friction, speed0=8.0, order=order)
    times = np.array([0.25, 0.5, 1.0, 1.5, 2.0])
    speeds = []
    for t in times:
        flow.run_until(t, stop_at_rest=False)
        speeds.append(_mean_speed(grid))
    rate = np.polyfit(times, speeds, 1)[0]
    expected = coulomb_block_acceleration(slope, friction)
    print(f"block {slope}/{friction} order {order}: {rate:.4f} vs {expected:.4f}")
    assert rate == pytest.approx(expected, rel=0.01)


def test_block_released_on_a_gentle_slope_stops_and_stays_stopped():
    grid, flow, _ = _block(20.0, 30.0)
    flow.run_until(60.0)  # stops early once everything is held
    assert flow.time < 60.0
    h = grid.at_node["flow__thickness"].copy()
    assert np.all(grid.at_node["flow__speed"] == 0.0)
    volume = flow.total_volume()
    while flow.steps < 2000:
        flow.run_one_step(1.0)
    np.testing.assert_array_equal(grid.at_node["flow__thickness"], h)
    assert np.all(grid.at_node["flow__speed"] == 0.0)
    assert flow.total_volume() == volume


def test_moving_block_decelerates_and_stops():
    slope, friction, v0 = 15.0, 30.0, 6.0
    grid, flow, _ = _block(slope, friction, speed0=v0)
    decel = coulomb_block_acceleration(slope, friction)  # negative
    t_stop = -v0 / decel
    flow.run_until(0.5 * t_stop, stop_at_rest=False)
    assert _mean_speed(grid) == pytest.approx(v0 + decel * flow.time, rel=0.01)
    end = flow.run_until(3.0 * t_stop)
    assert end < 3.0 * t_stop
    assert np.all(grid.at_node["flow__speed"] == 0.0)
    h = grid.at_node["flow__thickness"].copy()
    flow.run_until(end + 20.0, stop_at_rest=False)
    np.testing.assert_array_equal(grid.at_node["flow__thickness"], h)


def test_static_friction_threshold_is_sharp():
    """Just below the friction angle nothing moves; just above, it slides."""
    for slope, moves in ((24.5, False), (25.5, True)):
        grid = channel(60, 60.0, 0.0, slope=slope, closed_ends=(False, False))
        grid.at_node["flow__thickness"][grid.status_at_node == 0] = 0.5  # uniform: no edges
        flow = DepthAveragedFlow(grid, Coulomb(friction_angle=25.0))
        for _ in range(20):
            flow.run_one_step(0.05)
        assert bool(np.any(grid.at_node["flow__speed"] > 0)) == moves
        if moves:
            expected = coulomb_block_acceleration(slope, 25.0) * flow.time
            assert core_row(grid, "flow__speed")[30] == pytest.approx(expected, rel=1e-6)
    assert GRAVITY > 0
