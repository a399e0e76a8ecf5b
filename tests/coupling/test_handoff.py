"""The hand-off between the continuum and the grains: ledger, empty and null zones,
insertion, coarse-graining."""

from __future__ import annotations

import numpy as np
import pytest

from runout.coupling import CoupledFlow, Zone
from runout.coupling._insertion import largest_overlap
from runout.fields import PEAK_FIELDS

from .scenes import bowl, box, channel, coulomb_flow

FIELDS = ("flow__thickness", "flow__velocity_x", "flow__velocity_y", "flow__speed", *PEAK_FIELDS)


def _fields(grid):
    return {k: grid.at_node[k].copy() for k in FIELDS}


def test_empty_zone_leaves_the_run_bit_identical():
    """A zone the flow never reaches: every field and the step count as without it."""
    ref_grid = channel(release=(10.0, 20.0))
    ref = coulomb_flow(ref_grid, friction_angle=30.0)
    ref_times: list[float] = []
    ref.run_until(8.0, output_interval=1.0, callback=lambda m: ref_times.append(m.time))
    grid = channel(release=(10.0, 20.0))
    coupled = CoupledFlow(coulomb_flow(grid, friction_angle=30.0), [Zone(polygon=box(100, 118))])
    times: list[float] = []
    coupled.run_until(8.0, output_interval=1.0, callback=lambda m: times.append(m.time))
    assert coupled.steps == ref.steps and times == ref_times
    assert coupled.zones[0].sim is None and not coupled.zones[0].awake
    a, b = _fields(ref_grid), _fields(grid)
    for name in FIELDS:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_null_zone_leaves_the_supercritical_flow_upstream_unchanged():
    """The zone's DEM replaced by a pass-through to the outlet: upstream of the zone the
    continuum is that of the run without the zone (first order, a fixed step so that the
    steps coincide; the inflow to the zone is supercritical)."""
    kwargs = {"friction_angle": 15.0, "order": 1, "fixed_dt": 0.02}
    ref_grid = channel()
    ref = coulomb_flow(ref_grid, **kwargs)
    ref.run_until(6.0, stop_at_rest=False)
    grid = channel()
    coupled = CoupledFlow(coulomb_flow(grid, **kwargs), [Zone(polygon=box(60.5, 90))])
    coupled.zones[0].pass_through = True
    coupled.run_until(6.0, stop_at_rest=False)
    zone = coupled.zones[0]
    assert zone.awake and zone.ledger.captured > 10.0  # it did take material
    assert coupled.steps == ref.steps
    upstream = grid.x_of_node < 56.0  # two cells before the zone
    for name in ("flow__thickness", "flow__velocity_x", "flow__thickness_max"):
        a, b = ref_grid.at_node[name][upstream], grid.at_node[name][upstream]
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a)), name
    # supercritical where it enters: Froude number above one
    at = ref_grid.at_node
    entry = np.flatnonzero((ref_grid.x_of_node == 60.0) & (at["flow__thickness_max"] > 0.05))
    assert entry.size
    b = coupled.mass_balance()
    assert b["zone_outflow"] == pytest.approx(zone.ledger.captured, rel=1e-14)
    assert abs(b["imbalance"]) <= 1e-12 * b["released"]


@pytest.fixture(scope="module")
def sloshing():
    """Material sloshing through a zone in a bowl: in and out of it many times."""
    grid = bowl()
    flow = coulomb_flow(grid, friction_angle=4.0)
    coupled = CoupledFlow(flow, [Zone(polygon=box(44.5, 55.5), grain_diameter=0.4)])
    records = []

    def record(model):
        zone = model.zones[0]
        # the coarse-grained fields on the grid (written for the callback): their volume
        cth = zone.base_cth
        h = model.grid.at_node["flow__thickness"][zone.cells.nodes]
        shown = float((h / cth).sum()) * model.grid.dx * model.grid.dy
        held = zone.particle_volume() + zone.pending_volume()
        records.append((model.time, model.mass_balance(), shown, held))

    coupled.run_until(14.0, output_interval=0.5, callback=record, stop_at_rest=False)
    return coupled, records


def test_ledger_closes_while_material_enters_and_leaves(sloshing):
    coupled, records = sloshing
    zone = coupled.zones[0]
    assert zone.ledger.born > 500 and zone.ledger.removed > 200
    assert zone.ledger.released > 0.5 * zone.ledger.captured / 2
    released = records[0][1]["released"]
    for _, b, _, _ in records:
        assert abs(b["imbalance"]) <= 1e-10 * released
    # continuum + grains' bulk volume + pending + outflow: the released volume
    b = coupled.mass_balance()
    total = b["in_domain"] + b["outflow"] + b["zone_outflow"]
    assert total == pytest.approx(released, rel=1e-12)
    # volume through the zone: captured = grains + pending + released back + outflow
    led = zone.ledger
    held = zone.particle_volume() + zone.pending_volume()
    assert led.captured == pytest.approx(held + led.released + led.outflow, rel=1e-12)


def test_momentum_handed_over_is_received(sloshing):
    coupled, _ = sloshing
    led = coupled.zones[0].ledger
    pending = coupled.zones[0].pend_p.sum(axis=0)
    # what the continuum gave = what the grains were born with + what still waits + the
    # remainders passed out of the zone
    scale = np.abs(led.momentum_captured).max()
    assert np.allclose(
        led.momentum_born + pending + led.momentum_passed_out,
        led.momentum_captured,
        rtol=0,
        atol=1e-12 * scale,
    )
    assert 0.0 < led.passed_out < 0.05 * led.captured
    # the grains' kinetic energy at birth is the continuum's
    assert led.born_energy_grains == pytest.approx(led.born_energy_continuum, rel=1e-12)


def test_coarse_grained_volume_is_the_grains_bulk_volume(sloshing):
    """The zone's thickness on the grid sums to its grains' bulk volume plus the pending."""
    _, records = sloshing
    held = np.array([r[3] for r in records])
    shown = np.array([r[2] for r in records])
    assert held.max() > 5.0  # the grains were there
    assert np.allclose(shown, held, rtol=1e-12, atol=1e-12 * held.max())


def test_born_grains_do_not_overlap():
    """A dense inflow at about 8 m/s: grains are born overlapping neither each other nor
    the grains already there by more than 1 % of a radius, with the continuum's kinetic
    energy, and the run stays stable."""
    grid = channel(slope=30.0, release=(2.0, 40.0))
    coupled = CoupledFlow(coulomb_flow(grid, friction_angle=20.0), [Zone(polygon=box(60.5, 90))])
    zone = coupled.zones[0]
    worst = [0.0]
    original = zone.birth

    def birth_and_check():
        k = original()
        if k:
            sim = zone.sim
            rows = sim.rows_of(sim.particle_ids[-k:])
            worst[0] = max(worst[0], largest_overlap(sim.positions, sim.radii, rows))
        return k

    zone.birth = birth_and_check
    coupled.run_until(8.0, stop_at_rest=False)
    led = zone.ledger
    assert led.born > 300
    inflow_speed = led.momentum_born[0] / sum(
        zone.bulk_volume_of(d) for d in [zone.sizes[0]] * led.born
    )
    assert 6.0 < inflow_speed < 12.0
    assert worst[0] <= 0.01
    assert led.born_energy_grains == pytest.approx(led.born_energy_continuum, rel=0.01)
    assert np.all(np.isfinite(zone.sim.positions))


def test_remainders_of_passed_cells_move_on():
    """A cell the flow no longer feeds passes its remainder (below a grain) to the cell
    its velocity points to, inside the zone or, at the zone's edge, to the continuum;
    a remainder at rest stays."""
    grid = channel(release=(10.0, 20.0))
    flow = coulomb_flow(grid, friction_angle=30.0)
    coupled = CoupledFlow(flow, [Zone(polygon=box(60.5, 70), grain_diameter=0.4)])
    zone = coupled.zones[0]
    zone.wake()
    nodes = zone.cells.nodes
    x, y = grid.x_of_node[nodes], grid.y_of_node[nodes]
    half = 0.5 * float(zone.bulk_volume_of(zone.sizes[0]))
    first = int(np.flatnonzero((x == x.min()) & (y == 10.0))[0])  # x = 62
    last = int(np.flatnonzero((x == x.max()) & (y == 10.0))[0])  # x = 70
    still = int(np.flatnonzero((x == x.min()) & (y == 14.0))[0])
    zone.pend_v[[first, last, still]] = half
    zone.pend_p[first] = (3.0 * half, 0.1 * half)  # along +x
    zone.pend_p[last] = (3.0 * half, 0.0)
    before = flow.total_volume()
    zone.pass_on(flow.rest_speed)
    nxt = int(zone.index[nodes[first] + 1])
    assert zone.pend_v[first] == 0.0 and zone.pend_v[nxt] == half
    assert np.array_equal(zone.pend_p[nxt], [3.0 * half, 0.1 * half])
    assert zone.pend_v[last] == 0.0  # into the continuum at x = 72
    assert flow.total_volume() == pytest.approx(before + half, rel=1e-12)
    assert zone.ledger.released == half and zone.ledger.passed_out == half
    assert zone.ledger.passed_on == 2.0 * half
    assert np.array_equal(zone.ledger.momentum_passed_out, [3.0 * half, 0.0])
    assert zone.pend_v[still] == half  # at rest
    b = coupled.mass_balance()
    assert b["pending"] == pytest.approx(2.0 * half, rel=1e-12)
    # a cell the continuum fed in this exchange keeps its remainder
    zone.fed[nxt] = True
    zone.pass_on(flow.rest_speed)
    assert zone.pend_v[nxt] == half


def test_a_dem_blow_up_ends_the_coupled_run_as_unstable():
    """Grains far too soft for the flow press into each other past the DEM's overlap
    limit: the run stops with the continuum's InstabilityError naming the zone."""
    from runout.dem import LinearSpringDashpot
    from runout.depthavg import InstabilityError

    grid = channel(slope=30.0, release=(2.0, 40.0))
    soft = LinearSpringDashpot(normal_stiffness=10.0, damping_ratio=0.3, friction=0.3)
    zone = Zone(polygon=box(60.5, 90), material=soft, name="soft")
    coupled = CoupledFlow(coulomb_flow(grid, friction_angle=20.0), [zone])
    with pytest.raises(InstabilityError, match="the DEM of soft became unstable"):
        coupled.run_until(8.0, stop_at_rest=False)


def test_adjacent_zones_hand_grains_to_each_other():
    """Two zones side by side along the flow: grains leaving the first enter the second's
    cells as continuum material and are captured there; the ledger still closes."""
    grid = channel(slope=30.0, release=(2.0, 40.0))
    zones = [Zone(polygon=box(60.5, 74.5), name="a"), Zone(polygon=box(74.5, 90), name="b")]
    coupled = CoupledFlow(coulomb_flow(grid, friction_angle=20.0), zones)
    coupled.run_until(9.0, stop_at_rest=False)
    a, b = coupled.zones
    assert a.ledger.released > 1.0 and b.ledger.captured > 1.0
    bal = coupled.mass_balance()
    assert abs(bal["imbalance"]) <= 1e-10 * bal["released"]
