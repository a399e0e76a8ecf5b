"""Exchange hooks of the depth-averaged solver: material in and out between steps,
velocity edits, and run-time changes of the bed and of the boundaries."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb, Voellmy

SLOPE = 20.0


def _plane(shape=(20, 50), spacing=1.0, slope=SLOPE) -> RasterModelGrid:
    grid = RasterModelGrid(shape, xy_spacing=spacing)
    grid.add_field(
        "topographic__elevation", -math.tan(math.radians(slope)) * grid.x_of_node, at="node"
    )
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def _box(grid, x0, x1, y0, y1):
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    x, y = grid.x_of_node, grid.y_of_node
    return np.flatnonzero(core & (x > x0) & (x < x1) & (y > y0) & (y < y1))


def _voellmy():
    return Voellmy(friction_coefficient=0.2, turbulence_coefficient=500.0)


def _state(grid):
    return {k: grid.at_node[k].copy() for k in ("flow__thickness", "flow__velocity_x",
                                                "flow__velocity_y")}  # fmt: skip


def _moving_layer():
    """A layer 1 s after its release on the plane, nodes in its middle and their state."""
    grid = _plane()
    grid.at_node["flow__thickness"][_box(grid, 4, 14, 5, 15)] = 1.0
    flow = DepthAveragedFlow(grid, _voellmy())
    flow.run_one_step(1.0)
    return grid, flow, _box(grid, 6, 12, 7, 13), _state(grid)


def test_remove_then_add_back_is_a_round_trip():
    grid, flow, nodes, before = _moving_layer()
    total = flow.total_volume()
    volume, momentum = flow.remove_material(nodes)
    assert volume.shape == (nodes.size,) and momentum.shape == (nodes.size, 2)
    assert np.all(grid.at_node["flow__thickness"][nodes] == 0.0)
    assert flow.total_volume() == pytest.approx(total - volume.sum(), rel=1e-14)
    assert flow.mass_balance()["exchanged"] == pytest.approx(-volume.sum(), rel=1e-14)
    # the momentum removed is the volume times the velocity that was there
    np.testing.assert_allclose(momentum[:, 0], volume * before["flow__velocity_x"][nodes],
                               rtol=1e-12)  # fmt: skip
    flow.add_material(nodes, volume, momentum)
    for name, values in before.items():
        np.testing.assert_allclose(grid.at_node[name], values, rtol=1e-13, atol=1e-15)
    assert abs(flow.mass_balance()["exchanged"]) < 1e-12 * total
    assert abs(flow.mass_balance()["imbalance"]) < 1e-12 * total


def test_fractional_removal_keeps_the_velocity():
    grid, flow, nodes, before = _moving_layer()
    volume, _ = flow.remove_material(nodes, fraction=0.25)
    h = grid.at_node["flow__thickness"][nodes]
    np.testing.assert_allclose(h, 0.75 * before["flow__thickness"][nodes], rtol=1e-13)
    np.testing.assert_allclose(grid.at_node["flow__velocity_x"][nodes],
                               before["flow__velocity_x"][nodes], rtol=1e-13)  # fmt: skip
    cth = math.cos(math.radians(SLOPE))
    np.testing.assert_allclose(volume, 0.25 * before["flow__thickness"][nodes] / cth,
                               rtol=1e-12)  # fmt: skip


def test_material_added_on_dry_ground_runs_as_if_released_there():
    """Added far from any flow (the active set widened in O(k)), the material moves as
    the same material released there at the start, to round-off (the volume per unit
    area is formed as volume / cell area instead of thickness / cosθ)."""
    nodes_box = (30, 36, 8, 12)
    speed = 2.0
    reference = _plane()
    nodes = _box(reference, *nodes_box)
    reference.at_node["flow__thickness"][nodes] = 0.6
    reference.add_zeros("flow__velocity_x", at="node")[nodes] = speed
    ref = DepthAveragedFlow(reference, _voellmy())
    ref.run_one_step(2.0)

    grid = _plane()
    flow = DepthAveragedFlow(grid, _voellmy())
    cth = math.cos(math.radians(SLOPE))
    volume = np.full(nodes.size, 0.6 / cth * grid.dx * grid.dy)
    momentum = np.column_stack((volume * speed, np.zeros(nodes.size)))
    flow.add_material(nodes, volume, momentum)
    flow.run_one_step(2.0)
    assert flow.steps == ref.steps
    for name in ("flow__thickness", "flow__velocity_x", "flow__velocity_y",
                 "flow__speed_max", "flow__arrival_time"):  # fmt: skip
        np.testing.assert_allclose(grid.at_node[name], reference.at_node[name], rtol=1e-12,
                                   atol=1e-15)  # fmt: skip
    assert abs(flow.mass_balance()["imbalance"]) < 1e-12 * flow.total_volume()
    assert flow.mass_balance()["exchanged"] == pytest.approx(volume.sum(), rel=1e-14)


def test_exchanges_during_a_run_keep_the_balance():
    grid = _plane((30, 80))
    grid.at_node["flow__thickness"][_box(grid, 4, 14, 8, 22)] = 1.0
    flow = DepthAveragedFlow(grid, _voellmy())
    rng = np.random.default_rng(0)
    core = np.flatnonzero(grid.status_at_node == grid.BC_NODE_IS_CORE)
    for _ in range(10):
        flow.run_one_step(0.4)
        wet = core[grid.at_node["flow__thickness"][core] > 0.05]
        out = rng.choice(wet, size=min(5, wet.size), replace=False)
        flow.remove_material(out, fraction=rng.uniform(0.1, 0.9, out.size))
        into = rng.choice(core, size=5, replace=False)
        flow.add_material(into, rng.uniform(0.0, 2.0, 5), rng.normal(0.0, 2.0, (5, 2)))
    flow.run_one_step(1.0)
    b = flow.mass_balance()
    assert abs(b["imbalance"]) < 1e-12 * b["in_domain"]
    assert np.all(grid.at_node["flow__thickness"] >= 0.0)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda f, g: f.add_material([0], 1.0), "core nodes"),
        (lambda f, g: f.add_material([60, 60], 1.0), "distinct"),
        (lambda f, g: f.add_material([60], -1.0), ">= 0"),
        (lambda f, g: f.add_material([60], np.nan), "finite"),
        (lambda f, g: f.add_material([60, 61], 1.0, np.zeros((3, 2))), "shape"),
        (lambda f, g: f.add_material([10**6], 1.0), "node ids"),
        (lambda f, g: f.remove_material([60], fraction=1.5), r"\[0, 1\]"),
        (lambda f, g: f.remove_material([0.5]), "node ids"),
    ],
)
def test_bad_exchanges_are_refused(call, match):
    grid = _plane()
    flow = DepthAveragedFlow(grid, _voellmy())
    with pytest.raises(ValueError, match=match):
        call(flow, grid)


def test_edited_velocity_is_honoured():
    """Changing flow__velocity_x between steps changes the run exactly as if the
    material had started with that velocity."""
    reference = _plane()
    nodes = _box(reference, 10, 16, 6, 14)
    reference.at_node["flow__thickness"][nodes] = 0.5
    reference.add_zeros("flow__velocity_x", at="node")[nodes] = -3.0
    ref = DepthAveragedFlow(reference, Coulomb(friction_angle=25.0))
    ref.run_one_step(1.0)

    grid = _plane()
    grid.at_node["flow__thickness"][nodes] = 0.5
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=25.0))
    grid.at_node["flow__velocity_x"][nodes] = -3.0  # uphill, after construction
    flow.run_one_step(1.0)
    np.testing.assert_array_equal(grid.at_node["flow__thickness"],
                                  reference.at_node["flow__thickness"])  # fmt: skip
    assert grid.at_node["flow__thickness"][_box(grid, 0, 10, 0, 20)].sum() > 0.0  # went uphill


def test_update_topography_reads_the_new_bed():
    """A lake at rest in a closed flat box; the bed is tilted: without update_topography
    the solver keeps the old bed (the lake stays still), with it the lake starts to flow
    downhill and keeps its volume."""
    grid = RasterModelGrid((12, 30), xy_spacing=1.0)
    z = grid.add_zeros("topographic__elevation", at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core] = 0.5
    flow = DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.01, turbulence_coefficient=1e4))
    volume = flow.total_volume()
    z[:] = -0.2 * grid.x_of_node
    flow.run_one_step(1.0)
    assert np.abs(grid.at_node["flow__velocity_x"]).max() == 0.0  # the edit is not seen
    flow.update_topography()
    assert flow.total_volume() == pytest.approx(volume, rel=1e-14)
    flow.run_one_step(1.0)
    assert grid.at_node["flow__velocity_x"][core].mean() > 0.1  # downhill, towards +x
    assert abs(flow.mass_balance()["imbalance"]) < 1e-12 * volume
    z[np.flatnonzero(core)[40]] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        flow.update_topography()


def test_update_boundaries_closes_a_wall_across_the_path():
    """A wall closed across the slope ahead of the flow stops it; a node holding
    material cannot be closed."""
    grid = _plane((14, 60))
    grid.at_node["flow__thickness"][_box(grid, 3, 10, 2, 12)] = 1.0
    flow = DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.05, turbulence_coefficient=1e3))
    flow.run_one_step(0.5)
    wall = np.flatnonzero(np.abs(grid.x_of_node - 30.0) < 0.5)
    grid.status_at_node[wall] = grid.BC_NODE_IS_CLOSED
    flow.update_boundaries()
    flow.run_one_step(8.0)
    beyond = grid.x_of_node > 30.0
    assert grid.at_node["flow__thickness"][beyond].max() == 0.0
    assert grid.at_node["flow__thickness"][(grid.x_of_node > 26) & ~beyond].max() > 0.1
    assert abs(flow.mass_balance()["imbalance"]) < 1e-12 * flow.total_volume()
    wet = np.flatnonzero(grid.at_node["flow__thickness"] > 0.0)[:3]
    grid.status_at_node[wet] = grid.BC_NODE_IS_CLOSED
    with pytest.raises(ValueError, match="remove_material"):
        flow.update_boundaries()


def test_flow_model_protocol():
    from runout.flowmodel import FlowModel

    flow = DepthAveragedFlow(_plane(), _voellmy())
    assert isinstance(flow, FlowModel)
    assert "exchanged" in flow.mass_balance()


def _ring_links(grid, nodes_inside):
    """Links between the nodes inside and outside, with the sign that makes a flux
    out of the inside positive."""
    inside = np.zeros(grid.number_of_nodes, dtype=bool)
    inside[nodes_inside] = True
    tail, head = grid.node_at_link_tail, grid.node_at_link_head
    crossing = inside[tail] != inside[head]
    links = np.flatnonzero(crossing)
    sign = np.where(inside[tail[links]], 1.0, -1.0)  # tail inside: tail-to-head is outward
    return links, sign


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("threads", [1, 2])
def test_flux_through_a_closed_ring_is_the_change_inside(order, threads):
    grid = _plane((40, 90))
    x, y = grid.x_of_node, grid.y_of_node
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core & (np.hypot(x - 15, y - 20) < 8)] = 1.5
    flow = DepthAveragedFlow(grid, _voellmy(), order=order, threads=threads, track_fluxes=True)
    inside = np.flatnonzero(core & (x > 20) & (x < 45) & (y > 8) & (y < 33))
    links, sign = _ring_links(grid, inside)
    cth = math.cos(math.radians(SLOPE))
    cell = grid.dx * grid.dy

    def volume_inside():
        return grid.at_node["flow__thickness"][inside].sum() / cth * cell

    for _ in range(4):
        before = volume_inside()
        flow.run_one_step(1.5)
        volume, momentum = flow.flux_through(links)
        change = volume_inside() - before
        assert (sign * volume).sum() == pytest.approx(-change, abs=1e-11 * flow.total_volume())
    assert (sign * volume).sum() > 1.0  # material left the ring in the last interval
    # what crosses moves downhill (+x): the x momentum carried is positive
    assert momentum[:, 0].sum() > 0.0


def test_flux_through_counts_from_the_first_call_and_resets():
    grid = _plane()
    grid.at_node["flow__thickness"][_box(grid, 4, 14, 5, 15)] = 1.0
    flow = DepthAveragedFlow(grid, _voellmy())
    tail_x = grid.x_of_node[grid.node_at_link_tail]
    head_x = grid.x_of_node[grid.node_at_link_head]
    links = np.flatnonzero((tail_x == 20.0) & (head_x == 21.0))  # horizontal, at x = 20.5
    volume, momentum = flow.flux_through(links)
    assert np.all(volume == 0.0) and np.all(momentum == 0.0)  # counting starts here
    flow.run_one_step(3.0)
    volume, _ = flow.flux_through(links)
    assert volume.sum() > 0.0  # downhill, tail (west) to head (east)
    volume_again, _ = flow.flux_through(links)
    assert np.all(volume_again == 0.0)  # reset by the previous call
    with pytest.raises(ValueError, match="link ids"):
        flow.flux_through([grid.number_of_links])


def test_bed_offset_holds_the_flow_back_and_zero_restores_the_terrain():
    """A raised bed (a DEM zone's pile) is a step the flow must climb; offset 0 gives the
    solver's geometry back bit for bit; cells without an offset keep their thickness."""
    grid = _plane()
    grid.at_node["flow__thickness"][_box(grid, 4, 14, 5, 15)] = 1.0
    flow = DepthAveragedFlow(grid, _voellmy())
    geo = flow._geometry
    before = {k: getattr(geo, k).copy() for k in ("z", "c2", "cth", "gx", "gy", "zfx", "zfy")}
    wall = _box(grid, 24, 28, 0, 20)
    flow.set_bed_offset(wall, 20.0)
    h_before = grid.at_node["flow__thickness"].copy()
    flow._write_fields()
    assert np.array_equal(grid.at_node["flow__thickness"], h_before)  # thickness unchanged
    flow.run_one_step(6.0)
    x = grid.x_of_node
    assert flow.total_volume() == pytest.approx(flow.mass_balance()["released"], rel=1e-12)
    assert grid.at_node["flow__thickness"][x > 28].max() == 0.0  # nothing got past the step
    # a plain run gets past
    free = _plane()
    free.at_node["flow__thickness"][_box(free, 4, 14, 5, 15)] = 1.0
    DepthAveragedFlow(free, _voellmy()).run_one_step(6.0)
    assert free.at_node["flow__thickness"][free.x_of_node > 28].max() > 0.01
    with pytest.raises(ValueError, match="hold material"):
        flow.set_bed_offset(_box(grid, 4, 14, 5, 15), 1.0)
    with pytest.raises(ValueError, match=">= 0 m"):
        flow.set_bed_offset(wall, -1.0)
    flow.remove_material(wall)  # what climbed onto the step (a zone would capture it)
    flow.set_bed_offset(wall, 0.0)
    for k, a in before.items():
        assert np.array_equal(getattr(flow._geometry, k), a), k
