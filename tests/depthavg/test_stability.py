"""Stability at the method's edges: the CFL limit, vanishing layers, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.constants import GRAVITY
from runout.depthavg import DepthAveragedFlow, InstabilityError
from runout.rheology import Coulomb, Frictionless, Voellmy
from tests.depthavg.scenes import channel, core_row, release


def _wave_tank():
    """A lake with a small bump of its surface: wave speeds stay close to sqrt(g h)."""
    grid = RasterModelGrid((42, 42), xy_spacing=0.25)
    grid.add_zeros("topographic__elevation", at="node")
    r2 = (grid.x_of_node - 5.0) ** 2 + (grid.y_of_node - 5.0) ** 2
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    h[core] = 1.0 + 0.05 * np.exp(-r2[core])  # no material on the closed walls
    return grid


def _cfl_step(grid):
    """The step at Courant number 1 (rate (|u|+a)/dx + (|v|+a)/dy) for the tank's waves."""
    speed = math.sqrt(GRAVITY * 1.05)
    return 1.0 / ((speed / grid.dx) + (speed / grid.dy))


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("fraction", [0.25, 0.5, 0.9, 1.0])
def test_fixed_step_up_to_the_cfl_limit_is_stable(order, fraction):
    grid = _wave_tank()
    flow = DepthAveragedFlow(grid, Frictionless(), order=order, fixed_dt=fraction * _cfl_step(grid))
    volume = flow.total_volume()
    flow.run_until(1000 * flow.fixed_dt, stop_at_rest=False)
    assert flow.max_courant <= fraction * 1.01
    h = grid.at_node["flow__thickness"]
    assert np.all(np.isfinite(h)) and h.max() < 1.1 and h[h > 0].min() > 0.9
    assert abs(flow.total_volume() - volume) <= 1e-12 * volume


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("fraction", [1.1, 1.5, 3.0])
def test_fixed_step_beyond_the_limit_is_detected(order, fraction):
    grid = _wave_tank()
    flow = DepthAveragedFlow(grid, Frictionless(), order=order, fixed_dt=fraction * _cfl_step(grid))
    with pytest.raises(InstabilityError, match=r"unstable at t = .* step \d+, node \d+") as err:
        flow.run_until(2000 * flow.fixed_dt, stop_at_rest=False)
    assert "fixed time step" in str(err.value)
    assert err.value.step > 1 and 0 <= err.value.node < grid.number_of_nodes
    # what was computed before the blow-up is kept, finite
    for name in ("flow__thickness", "flow__thickness_max", "flow__speed_max"):
        assert np.all(np.isfinite(grid.at_node[name]))
    assert grid.at_node["flow__thickness_max"].max() >= 1.0


@pytest.mark.parametrize("order", [1, 2])
def test_thin_films_at_a_front_get_no_spurious_speed(order):
    grid = channel(200, 20.0, -10.0)
    x = grid.x_of_node
    release(grid, x < 0.0, 1.0)
    release(grid, x >= 0.0, 1e-6)
    flow = DepthAveragedFlow(grid, Frictionless(), order=order, wet_threshold=1e-8)
    flow.run_until(0.5)
    h = core_row(grid, "flow__thickness")
    speed = core_row(grid, "flow__speed")
    assert np.all(h >= 0.0)
    # ahead of the bore (x > 2 c t... the wave covers at most 2 sqrt(g) t) the film is still
    ahead = (
        core_row(grid, "topographic__elevation") * 0 + x[203:403]
        > 2.0 * math.sqrt(GRAVITY) * 0.5 + 0.5
    )
    assert np.all(speed[ahead] < 1e-6)
    assert speed.max() < 2.0 * math.sqrt(GRAVITY) + 0.5


@pytest.mark.parametrize("slope", [30.0, 45.0, 60.0])
@pytest.mark.parametrize("threshold", [1e-4, 1e-8])
def test_films_on_steep_slopes_stay_physical(slope, threshold):
    """A 1e-6 m film with Voellmy friction on slopes to 60°: no speed above 10 m/s."""
    grid = channel(100, 50.0, 0.0, slope=slope, closed_ends=(True, False))
    grid.at_node["flow__thickness"][grid.status_at_node == grid.BC_NODE_IS_CORE] = 1e-6
    model = Voellmy(friction_coefficient=0.2, turbulence_coefficient=500.0)
    flow = DepthAveragedFlow(grid, model, wet_threshold=threshold)
    flow.run_until(5.0, stop_at_rest=False)
    speed = grid.at_node["flow__speed"]
    assert np.all(grid.at_node["flow__thickness"] >= 0.0)
    assert speed.max() < 10.0
    if threshold < 1e-6:  # the film is above the threshold: it slides at Voellmy's speed
        steady = float(model.mean_velocity(1e-6, slope))
        assert core_row(grid, "flow__speed")[50] == pytest.approx(steady, rel=0.05)
    else:
        assert speed.max() == 0.0


@pytest.mark.parametrize("slope", [40.0, 60.0])
def test_flow_down_a_60_degree_slope_matches_the_slope_frame(slope):
    """Steep terrain: frictionless slab acceleration g sinθ along the bed."""
    grid = channel(200, 100.0, 0.0, slope=slope)
    xi = grid.x_of_node / math.cos(math.radians(slope))
    release(grid, (xi > 20.0) & (xi < 60.0), 0.5)
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=10.0))
    flow.run_until(1.0, stop_at_rest=False)
    h = core_row(grid, "flow__thickness")
    mean = (h * core_row(grid, "flow__speed")).sum() / h.sum()
    th = math.radians(slope)
    assert mean == pytest.approx(
        GRAVITY * (math.sin(th) - math.cos(th) * math.tan(math.radians(10))), rel=0.01
    )


def _grid():
    grid = RasterModelGrid((5, 6), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_zeros("flow__thickness", at="node")
    return grid


@pytest.mark.parametrize(
    ("mutate", "kwargs", "error", "message"),
    [
        (
            lambda g: g.at_node.pop("topographic__elevation"),
            {},
            ValueError,
            "topographic__elevation",
        ),
        (lambda g: g.at_node.pop("flow__thickness"), {}, ValueError, "flow__thickness"),
        (
            lambda g: g.at_node["topographic__elevation"].__setitem__(14, np.nan),
            {},
            ValueError,
            r"not finite at 1 node.*node 14",
        ),
        (
            lambda g: g.at_node["flow__thickness"].__setitem__(8, -0.1),
            {},
            ValueError,
            r"flow__thickness must be >= 0 m; it is -0.1 at node 8",
        ),
        (lambda g: None, {"cfl": 0.0}, ValueError, "cfl must be in"),
        (lambda g: None, {"cfl": -1.0}, ValueError, "cfl must be in"),
        (lambda g: None, {"order": 3}, ValueError, "order must be 1 or 2"),
        (lambda g: None, {"wet_threshold": 0.0}, ValueError, "wet_threshold"),
        (lambda g: None, {"fixed_dt": -1.0}, ValueError, "fixed_dt"),
        (lambda g: None, {"entrainment_coefficient": 0.1}, ValueError, "erodible__thickness"),
    ],
)
def test_bad_input_fails_before_any_step(mutate, kwargs, error, message):
    grid = _grid()
    mutate(grid)
    with pytest.raises(error, match=message):
        DepthAveragedFlow(grid, Frictionless(), **kwargs)


def test_unknown_rheology_is_rejected():
    with pytest.raises(TypeError, match=r"rheology must be a runout\.rheology model"):
        DepthAveragedFlow(_grid(), "Voellmy")
