"""Periodic and open boundaries, inflow hydrographs, entrainment, peak fields, active set."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Bagnold, Coulomb, Frictionless, Voellmy
from tests.depthavg.scenes import release


def test_looped_channel_is_translation_invariant_and_conservative():
    """A wave in a periodic channel: exact mass, and shifting the start shifts the result."""

    def run(shift):
        grid = RasterModelGrid((3, 82), xy_spacing=0.5)
        grid.add_zeros("topographic__elevation", at="node")
        x = grid.x_of_node
        h = grid.add_zeros("flow__thickness", at="node")
        core = grid.status_at_node == grid.BC_NODE_IS_CORE
        period = 40.0
        h[core] = 1.0 + 0.3 * np.exp(
            -((((x[core] - 10.0 - shift) + period / 2) % period - period / 2) ** 2)
        )
        grid.status_at_node[grid.nodes_at_top_edge] = grid.BC_NODE_IS_CLOSED
        grid.status_at_node[grid.nodes_at_bottom_edge] = grid.BC_NODE_IS_CLOSED
        grid.set_looped_boundaries(False, True)
        grid.status_at_node[grid.nodes_at_top_edge] = grid.BC_NODE_IS_CLOSED
        grid.status_at_node[grid.nodes_at_bottom_edge] = grid.BC_NODE_IS_CLOSED
        flow = DepthAveragedFlow(grid, Frictionless(), order=2)
        volume = flow.total_volume()
        flow.run_until(6.0, stop_at_rest=False)
        assert abs(flow.total_volume() - volume) <= 1e-13 * volume
        return grid.at_node["flow__thickness"].reshape(3, 82)[1, 1:-1]

    a = run(0.0)
    b = run(10.0)  # 20 cells later
    np.testing.assert_allclose(np.roll(a, 20), b, atol=1e-11)


def test_a_release_crosses_a_looped_boundary_it_started_far_from():
    """Dam-break fronts from a release far from the looped edges run through them.

    The ghost rows are out of the active set's reach at the start (so the solver does
    not refresh them) and are crossed later: exact mass, and shifting the start by 32
    rows, so that the release straddles the looped edge, shifts the result.
    """

    def run(shift):
        grid = RasterModelGrid((66, 5), xy_spacing=0.5)
        grid.add_zeros("topographic__elevation", at="node")
        h = grid.add_zeros("flow__thickness", at="node")
        grid.set_looped_boundaries(True, False)
        grid.status_at_node[grid.nodes_at_left_edge] = grid.BC_NODE_IS_CLOSED
        grid.status_at_node[grid.nodes_at_right_edge] = grid.BC_NODE_IS_CLOSED
        rows = np.arange(66)[:, None] * np.ones((1, 5), dtype=int)
        core = (grid.status_at_node == grid.BC_NODE_IS_CORE).reshape(66, 5)
        released = core & ((rows - 1 - shift) % 64 >= 28) & ((rows - 1 - shift) % 64 < 36)
        h[released.ravel()] = 1.0
        flow = DepthAveragedFlow(grid, Frictionless(), order=2)
        volume = flow.total_volume()
        flow.run_until(3.0, stop_at_rest=False)
        assert abs(flow.total_volume() - volume) <= 1e-13 * volume
        return grid.at_node["flow__thickness"].reshape(66, 5)[1:-1, 1:-1]

    a = run(0)
    assert np.all(a[[0, -1]] > 0.0)  # the fronts reached the looped edges
    b = run(32)  # the release now straddles the looped edge
    np.testing.assert_allclose(np.roll(a, 32, axis=0), b, atol=1e-11)


def test_open_boundary_lets_material_out_and_counts_it():
    grid = RasterModelGrid((3, 62), xy_spacing=1.0)
    grid.add_field("topographic__elevation", -0.3 * grid.x_of_node, at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    release(grid, (grid.x_of_node > 20) & (grid.x_of_node < 40), 1.0)
    flow = DepthAveragedFlow(
        grid,
        Voellmy(friction_coefficient=0.1, turbulence_coefficient=500.0),
        stop_energy_fraction=0.0,  # the energy leaves with the material: not a stop
    )
    flow.run_until(60.0)
    balance = flow.mass_balance()
    # all but the slow, thinning tail (Voellmy speed ~ sqrt(h)) has left
    assert balance["outflow"] > 0.99 * balance["released"]
    assert abs(balance["imbalance"]) < 1e-12 * balance["released"]


@pytest.mark.parametrize("order", [1, 2])
def test_inflow_hydrograph_volume_is_exact(order):
    grid = RasterModelGrid((20, 20), xy_spacing=2.0)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=25.0), order=order)
    nodes = [grid.grid_coords_to_node_id(10, 10), grid.grid_coords_to_node_id(10, 11)]
    flow.add_inflow(nodes, [2.0, 7.0, 12.0], [0.0, 4.0, 0.0])  # triangle: 20 m³
    flow.run_until(5.0, stop_at_rest=False)
    assert flow.total_volume() == pytest.approx(0.5 * 3.0 * 2.4, rel=1e-12)  # 3.6 m³ so far
    end = flow.run_until(200.0)
    assert end < 200.0  # comes to rest after the hydrograph
    assert flow.total_volume() == pytest.approx(20.0, rel=1e-12)
    assert flow.mass_balance()["inflow"] == pytest.approx(20.0, rel=1e-12)
    assert abs(flow.mass_balance()["imbalance"]) < 1e-12 * 20.0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (([], [0, 1], [1, 1]), "at least one node"),
        (([12], [0], [1]), "same length >= 2"),
        (([12], [1, 0], [1, 1]), "increase"),
        (([12], [0, 1], [-1, 1]), ">= 0"),
        (([0], [0, 1], [1, 1]), "core nodes"),
        (([10**6], [0, 1], [1, 1]), "node ids"),
    ],
)
def test_bad_hydrographs(args, message):
    grid = RasterModelGrid((5, 5))
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_zeros("flow__thickness", at="node")
    flow = DepthAveragedFlow(grid, Frictionless())
    with pytest.raises(ValueError, match=message):
        flow.add_inflow(*args)


def test_entrainment_conserves_volume_between_bed_and_flow():
    slope = 20.0
    grid = RasterModelGrid((3, 202), xy_spacing=1.0)
    z0 = -math.tan(math.radians(slope)) * grid.x_of_node
    grid.add_field("topographic__elevation", z0.copy(), at="node")
    grid.add_zeros("flow__thickness", at="node")
    erodible = grid.add_ones("erodible__thickness", at="node") * 0.0
    erodible[(grid.x_of_node > 60) & (grid.x_of_node < 150)] = 0.5
    grid.at_node["erodible__thickness"][:] = erodible
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release(grid, (grid.x_of_node > 10) & (grid.x_of_node < 30), 1.0)
    model = Voellmy(friction_coefficient=0.2, turbulence_coefficient=500.0)
    flow = DepthAveragedFlow(grid, model, entrainment_coefficient=0.01)
    flow.run_until(20.0, stop_at_rest=False)
    balance = flow.mass_balance()
    assert balance["entrained"] > 0.05 * balance["released"]
    assert abs(balance["imbalance"]) < 1e-12 * balance["in_domain"]
    # the bed lost (vertically) exactly the volume the flow gained
    dz = z0 - grid.at_node["topographic__elevation"]
    assert dz[erodible > 0].sum() * grid.dx**2 == pytest.approx(balance["entrained"], rel=1e-12)
    # and the erodible layer lost that much bed-normal thickness over its bed area
    # (cosθ of the initial slope: the lowered bed tilts slightly at the layer's ends)
    cos = math.cos(math.radians(slope))
    lost = (0.5 - grid.at_node["erodible__thickness"])[erodible > 0].sum() * grid.dx**2 / cos
    assert lost == pytest.approx(balance["entrained"], rel=0.01)


def test_entrainment_growth_rate_of_a_uniform_layer():
    """dh/dt = E_s h |w| with |w| constant (a Voellmy layer at its steady speed)."""
    slope, depth, es = 15.0, 1.0, 0.002
    model = Voellmy(friction_coefficient=0.15, turbulence_coefficient=400.0)
    grid = RasterModelGrid((3, 62), xy_spacing=2.0)
    grid.add_field(
        "topographic__elevation", -math.tan(math.radians(slope)) * grid.x_of_node, at="node"
    )
    grid.add_zeros("flow__thickness", at="node")
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.add_zeros("erodible__thickness", at="node")[:] = 10.0
    grid.set_closed_boundaries_at_grid_edges(False, True, False, True)
    grid.at_node["flow__thickness"][core] = depth
    speed = float(model.mean_velocity(depth, slope))
    c = math.cos(math.radians(slope))
    grid.add_zeros("flow__velocity_x", at="node")[core] = speed * c
    flow = DepthAveragedFlow(grid, model, entrainment_coefficient=es)
    flow.run_until(0.5, stop_at_rest=False)
    h = grid.at_node["flow__thickness"].reshape(3, 62)[1, 30]
    # entrained mass joins at rest, slowing the layer slightly; over 0.5 s the growth
    # is h0 (1 + E_s u t) to first order
    assert (h - depth) / depth == pytest.approx(es * speed * 0.5, rel=0.05)


def test_peak_fields_and_arrival_time():
    grid = RasterModelGrid((3, 102), xy_spacing=0.5)
    grid.add_field("topographic__elevation", -0.4 * grid.x_of_node, at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release(grid, grid.x_of_node < 5.0, 1.0)
    model = Bagnold(coefficient=50.0, density=1800.0)
    flow = DepthAveragedFlow(grid, model, arrival_threshold=0.01)
    flow.run_until(4.0, stop_at_rest=False)
    at = grid.at_node
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    assert np.all(at["flow__thickness_max"][core] >= at["flow__thickness"][core])
    np.testing.assert_allclose(at["flow__pressure_max"], 1800.0 * at["flow__speed_max"] ** 2)
    arrival = at["flow__arrival_time"]
    reached = at["flow__thickness_max"] > 0.01
    assert np.all(np.isnan(arrival[~reached]))
    assert np.all(arrival[reached & (grid.x_of_node < 5.0)] == 0.0)
    later = reached & (grid.x_of_node > 5.0)
    order = np.argsort(grid.x_of_node[later])
    assert np.all(np.diff(arrival[later][order]) >= 0.0)  # the front arrives in order
    assert np.array_equal(at["deposit__thickness"], at["flow__thickness"])


def test_the_active_set_makes_results_independent_of_the_map_size():
    """A small release far from the edges: a 4x larger map gives bitwise the same flow."""

    def run(n, offset):
        grid = RasterModelGrid((n, n), xy_spacing=1.0, xy_of_lower_left=(-offset, -offset))
        x, y = grid.x_of_node, grid.y_of_node
        grid.add_field(
            "topographic__elevation", 0.1 * np.sin(0.2 * x) * np.cos(0.15 * y) - 0.2 * x, at="node"
        )
        grid.add_zeros("flow__thickness", at="node")
        release(grid, x**2 + y**2 < 16.0, 2.0)
        flow = DepthAveragedFlow(
            grid, Voellmy(friction_coefficient=0.3, turbulence_coefficient=800.0), order=2
        )
        flow.run_until(10.0)
        active = int(flow._active[4][6])
        keep = (np.abs(x) < 40) & (np.abs(y) < 40)
        return grid.at_node["flow__thickness"][keep], flow.time, active, n * n

    small, t_small, a_small, n_small = run(100, 50)
    large, t_large, a_large, _ = run(200, 100)
    assert t_small == t_large
    np.testing.assert_array_equal(small, large)
    assert a_large == a_small < 0.2 * n_small


def test_fields_on_the_grid_follow_a_flow_that_leaves_its_release():
    """Fields are written only where the flow went since the last write: at every
    snapshot the thickness on the grid must still hold exactly the solver's volume."""
    slope = 30.0
    c = math.cos(math.radians(slope))
    grid = RasterModelGrid((40, 120), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", -math.tan(math.radians(slope)) * x, at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release(grid, (x - 15.0) ** 2 + (y - 20.0) ** 2 < 25.0, 1.0)
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=15.0), stop_energy_fraction=0.0)
    cell = grid.dx * grid.dy
    checked = []

    def check(f):
        on_grid = grid.at_node["flow__thickness"].sum() / c * cell
        assert on_grid == pytest.approx(f.total_volume(), rel=1e-9)
        checked.append(f.time)

    flow.run_until(6.0, output_interval=0.5, callback=check, stop_at_rest=False)
    assert len(checked) >= 12
    h = grid.at_node["flow__thickness"]
    assert np.all(h[(x - 15.0) ** 2 + (y - 20.0) ** 2 < 9.0] < 1e-3)  # the release drained
    assert h.sum() > 0.0
