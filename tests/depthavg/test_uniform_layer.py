"""A long uniform layer on an inclined plane follows du/dt = g sinθ − τ_b/(ρh) to Ū."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout import rheology as rh
from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import uniform_layer_speed
from tests.depthavg.scenes import channel, core_row, release

SLOPE, DEPTH = 10.0, 1.0
# Froude numbers below the roll-wave thresholds of the closures, so that the uniform
# layer is a stable solution of the depth-averaged equations
MODELS = {
    "Newtonian": rh.Newtonian(viscosity=900.0),
    "Bagnold": rh.Bagnold(coefficient=1500.0),
    "Bingham": rh.Bingham(yield_stress=600.0, viscosity=500.0),
    "Voellmy": rh.Voellmy(friction_coefficient=0.12, turbulence_coefficient=100.0),
    "Johnson": rh.Johnson(yield_stress=600.0, coefficient=800.0),
    "Chen": rh.Chen(
        cohesion=500.0,
        friction_angle=3.0,
        consistency=400.0,
        normal_consistency=100.0,
        exponent=1.5,
    ),
    "Quadratic": rh.Quadratic(yield_stress=500.0, viscosity=300.0, dispersive_coefficient=300.0),
}
TIMES = np.array([0.25, 0.5, 1.0, 2.0, 4.0, 30.0])


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("name", list(MODELS))
def test_interior_speed_follows_the_ode_to_steady_state(name, order):
    model = MODELS[name]
    # 1 m cells: the CFL step (~0.1 s) resolves the fastest relaxation (~0.35 s). A
    # 600 m layer: at 30 s its ends have disturbed it (by 1e-12 of its depth) up to
    # 420 m and from 723 m on, its centroid at 518-564 m (a 1600 m layer in a 3000 m
    # channel gave the same centre speeds to 6e-14 m/s at 2.6 times the cost)
    grid = channel(1000, 1000.0, 0.0, slope=SLOPE)
    c = math.cos(math.radians(SLOPE))
    xi = grid.x_of_node / c
    release(grid, (xi > 200.0) & (xi < 800.0), DEPTH)
    flow = DepthAveragedFlow(grid, model, order=order)
    exact = uniform_layer_speed(model, DEPTH, SLOPE, TIMES)
    got = []
    for t in TIMES:
        flow.run_until(t, stop_at_rest=False)
        h = core_row(grid, "flow__thickness")
        centre = int(np.round((xi[grid.shape[1] + 1 :][: h.size] * h).sum() / h.sum()))
        got.append(core_row(grid, "flow__speed")[centre])
        assert core_row(grid, "flow__thickness")[centre] == pytest.approx(DEPTH, rel=1e-9)
    got = np.array(got)
    print(f"{name} order {order}: max rel err {np.max(np.abs(got / exact - 1)):.2e}")
    np.testing.assert_allclose(got, exact, rtol=0.01)
    assert got[-1] == pytest.approx(float(model.mean_velocity(DEPTH, SLOPE)), rel=1e-3)


def test_bingham_layer_thinner_than_its_stopping_depth_never_moves():
    model = rh.Bingham(yield_stress=1500.0, viscosity=200.0)
    slope = 25.0
    depth = 0.9 * float(model.stopping_depth(slope))
    grid = channel(80, 80.0, 0.0, slope=slope, closed_ends=(False, False))
    grid.at_node["flow__thickness"][grid.status_at_node == grid.BC_NODE_IS_CORE] = depth
    flow = DepthAveragedFlow(grid, model)
    while flow.steps < 1000:
        flow.run_one_step(1.0)
    assert np.all(grid.at_node["flow__speed"] == 0.0)
    assert np.all(core_row(grid, "flow__thickness") == pytest.approx(depth, rel=1e-15))
    # and just above the stopping depth it flows
    grid.at_node["flow__thickness"][grid.status_at_node == grid.BC_NODE_IS_CORE] = depth / 0.8
    DepthAveragedFlow(grid, model).run_one_step(1.0)
    assert core_row(grid, "flow__speed")[40] > 0.0
