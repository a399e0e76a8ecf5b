"""Particles that come and go: stable ids, removal, records across removals."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

from runout.dem import LinearSpringDashpot, Plane, Simulation, random_packing

FRICTIONAL = LinearSpringDashpot(
    normal_stiffness=5e4, damping_ratio=0.3, friction=0.5, rolling_friction=0.05
)
FRICTIONLESS = LinearSpringDashpot(normal_stiffness=5e4, damping_ratio=0.3, friction=0.0)
DT = 1e-4
# the warning of the first removal is checked in test_ids_are_stable_never_reused_and_warned_about
pytestmark = pytest.mark.filterwarnings("ignore:particles were removed:FutureWarning")


def box_walls(sim, mat, side=0.2):
    for p, n in [
        ((0, 0, 0), (0, 0, 1)),
        ((0, 0, 0), (1, 0, 0)),
        ((side, 0, 0), (-1, 0, 0)),
        ((0, 0, 0), (0, 1, 0)),
        ((0, side, 0), (0, -1, 0)),
    ]:
        sim.add_wall(Plane(point=p, normal=n), material=mat)


def settled(mat, *, spatial_sort=False, t=0.6, energy_growth_limit=1e3):
    """A polydisperse packing settled in a box (contacts with sliding and sticking springs)."""
    pos, rad = random_packing((0, 0, 0.0), (0.2, 0.2, 0.15), solid_fraction=0.25, radius=0.012)
    rad = rad * np.random.default_rng(2).uniform(0.8, 1.0, rad.size)
    sim = Simulation(
        dim=3,
        dt=DT,
        spatial_sort=spatial_sort,
        parallel=False,
        energy_growth_limit=energy_growth_limit,
    )
    sim.add_particles(pos, rad, density=2500.0, material=mat)
    box_walls(sim, mat)
    sim.run(t)
    return sim


@pytest.fixture(scope="module")
def packing():
    return settled(FRICTIONAL)


def springs_by_id(sim):
    """Tangential springs of the contacts, keyed by the particle-id pair (i < j)."""
    ii = np.repeat(np.arange(sim.n_particles), np.diff(sim._ptr))
    out = {}
    for k in np.flatnonzero(sim._pst[:, 0] > 0):
        a, b = int(sim._p.order[ii[k]]), int(sim._p.order[sim._nbr[k]])
        sign = 1.0 if a < b else -1.0
        out[(min(a, b), max(a, b))] = sign * sim._ht[k]
    return out


def middle_ids(sim, count=12):
    """Ids of the particles nearest the centre of the packing."""
    x = sim.positions
    centre = np.median(x, axis=0)
    rows = np.argsort(np.linalg.norm(x - centre, axis=1))[:count]
    return sim.particle_ids[np.sort(rows)][::-1]  # not in row order


def state(sim):
    return np.concatenate([sim.positions.ravel(), sim.velocities.ravel(), sim.spins.ravel()])


def test_ids_are_stable_never_reused_and_warned_about(packing):
    sim = copy.deepcopy(packing)
    n0 = sim.n_particles
    np.testing.assert_array_equal(sim.particle_ids, np.arange(n0))
    assert sim.particle_ids.dtype == np.int64
    gone = [3, 10, 11]
    with pytest.warns(FutureWarning, match="not row indices"):
        sim.remove_particles(gone)
    keep = np.setdiff1d(np.arange(n0), gone)
    np.testing.assert_array_equal(sim.particle_ids, keep)
    np.testing.assert_array_equal(sim.rows_of([12, 4]), [9, 3])
    r_before = packing.radii
    np.testing.assert_array_equal(sim.radii, r_before[keep])
    np.testing.assert_array_equal(sim.positions, packing.positions[keep])
    # new ids continue after the largest ever given; the second removal does not warn
    ids = sim.add_particles([[0.1, 0.1, 0.4]], 0.01, density=2500.0, material=FRICTIONAL)
    assert ids.tolist() == [n0]
    assert sim.particle_ids[-1] == n0 and sim.n_particles == n0 - 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim.remove_particles([n0])
    assert n0 not in sim.particle_ids
    sim.step(20)  # and it runs
    with pytest.raises(ValueError, match="particle id 3 is not in the simulation"):
        sim.rows_of([3])


def test_remove_returns_what_left_in_the_order_of_ids(packing):
    sim = copy.deepcopy(packing)
    ids = np.array([40, 7, 25])
    rows = sim.rows_of(ids)
    exp_pos = sim.positions[rows]
    out = sim.remove_particles(ids)
    np.testing.assert_array_equal(out.ids, ids)
    np.testing.assert_array_equal(out.positions, exp_pos)
    np.testing.assert_array_equal(out.velocities, packing.velocities[ids])
    np.testing.assert_array_equal(out.spins, packing.spins[ids])
    np.testing.assert_array_equal(out.radii, packing.radii[ids])
    np.testing.assert_array_equal(out.masses, packing.masses[ids])
    np.testing.assert_allclose(out.volumes, 4 / 3 * np.pi * out.radii**3, rtol=1e-15)
    np.testing.assert_allclose(out.masses, 2500.0 * out.volumes, rtol=1e-15)
    assert out.time == sim.time


@pytest.mark.parametrize(
    "ids,match",
    [
        ([5, 5], "particle id 5 is given twice"),
        ([2, 99999], "particle id 99999 is not in the simulation"),
        ([-1], "particle id -1 is not in the simulation"),
        ([1.5], "must be integers"),
    ],
)
def test_bad_ids_are_a_clear_value_error(packing, ids, match):
    sim = copy.deepcopy(packing)
    n = sim.n_particles
    with pytest.raises(ValueError, match=match):
        sim.remove_particles(ids)
    assert sim.n_particles == n  # nothing removed


def test_removal_compacts_pairs_and_keeps_the_histories(packing):
    sim = copy.deepcopy(packing)
    gone = middle_ids(sim)
    before = springs_by_id(sim)
    pairs_before = sim.neighbour_pairs()
    wall_hist = {int(i): sim._p.wht[r].copy() for r, i in enumerate(sim._p.order)}
    sim.remove_particles(gone)
    after = springs_by_id(sim)
    lost = {k for k in before if k[0] in gone or k[1] in gone}
    assert len(lost) > 15  # the removed particles had contacts
    assert after.keys() == before.keys() - lost
    assert sum(np.any(h != 0) for h in after.values()) > 200
    for key, h in after.items():
        np.testing.assert_array_equal(h, before[key])
    # the neighbour list lost exactly the pairs of the removed particles, without a rebuild
    keep = ~np.isin(pairs_before, gone).any(axis=1)
    np.testing.assert_array_equal(sim.neighbour_pairs(), pairs_before[keep])
    assert sim._ipar[5] == 0
    # wall-contact histories follow their particles
    for r in range(sim._p.n):
        np.testing.assert_array_equal(sim._p.wht[r], wall_hist[int(sim._p.order[r])])
    assert np.diff(sim._ptr).sum() == sim._nbr.size == sim._ht.shape[0] == sim._pst.shape[0]


def test_frictionless_removal_equals_a_fresh_simulation_of_the_rest():
    """No tangential history: after removing particles from the middle of a settled
    packing, the rest evolves bit for bit as a simulation built from them alone."""
    sim = settled(FRICTIONLESS)
    gone = middle_ids(sim)
    sim.remove_particles(gone)
    fresh = Simulation(dim=3, dt=DT, parallel=False, spatial_sort=False)
    fresh.add_particles(
        sim.positions,
        sim.radii,
        density=2500.0,
        velocities=sim.velocities,
        spins=sim.spins,
        material=FRICTIONLESS,
    )
    box_walls(fresh, FRICTIONLESS)
    moved = 0.0
    for _ in range(4):
        sim.step(100)
        fresh.step(100)
        np.testing.assert_array_equal(state(sim), state(fresh))
    moved = np.abs(sim.velocities).max()
    assert moved > 1e-3  # the hole made the packing move


@pytest.mark.parametrize("spatial_sort", [False, True])
def test_removal_equals_moving_the_particles_far_away(spatial_sort):
    """With friction and rolling resistance: removing particles is the same as taking them
    out of reach (their contacts end, the others keep their springs) — bit for bit
    without spatial sorting, to round-off with it (the summation order differs)."""
    # (lifting particles by hand is no energy the blow-up check knows of: it is off)
    base = settled(FRICTIONAL, spatial_sort=spatial_sort, energy_growth_limit=0.0)
    gone = middle_ids(base)
    removed = copy.deepcopy(base)
    removed.remove_particles(gone)
    far = copy.deepcopy(base)
    pos = far.positions
    rows = far.rows_of(gone)
    # high above the packing, inside the box walls (planes push back what is behind them)
    pos[rows] = [[0.03 + 0.045 * (k % 4), 0.03 + 0.05 * (k // 4), 3.0] for k in range(len(gone))]
    far.positions = pos
    keep = np.setdiff1d(far.particle_ids, gone)
    rows_keep = far.rows_of(keep)
    for _ in range(3):
        removed.step(100)
        far.step(100)
        a = np.concatenate([removed.positions, removed.velocities, removed.spins], axis=1)
        b = np.concatenate([far.positions, far.velocities, far.spins], axis=1)[rows_keep]
        if spatial_sort:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        else:
            np.testing.assert_array_equal(a, b)
    assert np.abs(removed.velocities).max() > 1e-3
    # the remaining contacts' springs, far from the hole, agree with the far-away run
    sa, sb = springs_by_id(removed), springs_by_id(far)
    assert sa.keys() == sb.keys()
    for key in sa:
        np.testing.assert_allclose(sa[key], sb[key], rtol=0, atol=1e-12)


def stepped(steps=200):
    """The packing after ``steps`` steps, no snapshot taken yet."""
    pos, rad = random_packing((0, 0, 0.0), (0.2, 0.2, 0.15), solid_fraction=0.25, radius=0.012)
    sim = Simulation(dim=3, dt=DT, parallel=False)
    sim.add_particles(pos, rad, density=2500.0, material=FRICTIONAL)
    box_walls(sim, FRICTIONAL)
    sim.step(steps)
    return sim


def test_records_and_results_across_removals():
    sim = stepped()
    n0 = sim.n_particles
    sim.record()
    t0 = sim.time
    gone = [0, 5, 6]
    sim.remove_particles(gone)
    sim.step(50)
    sim.record()
    new = sim.add_particles(
        [[0.1, 0.1, 0.4], [0.05, 0.15, 0.4]], 0.01, density=2500.0, material=FRICTIONAL
    )
    sim.step(50)
    sim.record()
    ds = sim.results()
    assert ds.attrs["layout"] == "long"
    assert ds.sizes["record"] == n0 + (n0 - 3) + (n0 - 1)
    assert ds["position"].dims == ("record", "axis")
    assert ds["spin"].dims == ("record", "spin_axis")
    np.testing.assert_array_equal(ds["n_particles"].values, [n0, n0 - 3, n0 - 1])
    np.testing.assert_array_equal(ds["snapshot_time"].values[0], t0)
    last = ds.isel(record=np.flatnonzero(ds["snapshot"].values == 2))
    np.testing.assert_array_equal(last["particle_id"].values, sim.particle_ids)
    np.testing.assert_array_equal(last["position"].values, sim.positions)
    np.testing.assert_array_equal(last["time"].values, sim.time)
    # a removed particle appears only in the first snapshot, a new one only in the last
    assert (ds["particle_id"].values == 5).sum() == 1
    assert (ds["particle_id"].values == new[1]).sum() == 1
    track = ds.isel(record=np.flatnonzero(ds["particle_id"].values == 9))
    assert track.sizes["record"] == 3
    assert track["time"].values[-1] == sim.time
    assert "energy_total" in ds and ds["energy_total"].dims == ("snapshot",)
    # the open-system ledger over the snapshots: what left, then what came in
    np.testing.assert_array_equal(ds["energy_removed"].values > 0, [False, True, True])
    np.testing.assert_array_equal(ds["energy_added"].values > 0, [False, False, True])
    np.testing.assert_allclose(ds["energy_total"].values, ds["energy_total"].values[0], rtol=1e-9)
    assert ds["wall_force"].dims == ("wall", "snapshot", "wall_axis")
    # the wide layout on request: every id recorded, NaN where absent
    wide = sim.results(layout="wide")
    np.testing.assert_array_equal(wide["particle"].values, np.arange(n0 + 2))
    assert np.isnan(wide["position"].sel(particle=5).values[1:]).all()
    assert np.isnan(wide["radius"].sel(particle=new[0]).values[:2]).all()
    np.testing.assert_array_equal(
        wide["position"].sel(particle=sim.particle_ids).isel(time=-1).values, sim.positions
    )
    with pytest.raises(ValueError, match="layout"):
        sim.results(layout="dense")


def test_results_keep_the_wide_layout_without_removals():
    sim = stepped(20)
    sim.record()
    sim.add_particles([[0.1, 0.1, 0.4]], 0.01, density=2500.0, material=FRICTIONAL)
    sim.step(10)
    sim.record()
    ds = sim.results()
    assert ds.attrs["layout"] == "wide"
    assert ds["position"].dims == ("particle", "time", "axis")
    n = sim.n_particles
    assert ds.sizes["particle"] == n and ds.sizes["time"] == 2
    assert np.isnan(ds["position"].values[n - 1, 0]).all()
    np.testing.assert_array_equal(ds["position"].values[:, 1], sim.positions)


def test_vtk_series_of_the_long_layout(tmp_path):
    from runout.dem import write_vtk_series

    sim = stepped(20)
    sim.record()
    sim.remove_particles([1, 2])
    sim.record()
    pvd = write_vtk_series(sim.results(), tmp_path)
    files = sorted(tmp_path.glob("particles_*.vtk"))
    assert pvd.exists() and len(files) == 2
    n = sim.n_particles
    assert f"POINTS {n + 2} double" in files[0].read_text()
    assert f"POINTS {n} double" in files[1].read_text()


def test_remove_everything_and_start_again():
    sim = Simulation(dim=2, dt=1e-4)
    mat = LinearSpringDashpot(normal_stiffness=1e4, damping_ratio=0.1)
    ids = sim.add_particles([[0.0, 0.1], [0.1, 0.1]], 0.01, material=mat)
    sim.add_wall(Plane(point=(0, 0), normal=(0, 1)), material=mat)
    sim.step(5)
    with pytest.warns(FutureWarning):
        out = sim.remove_particles(ids[::-1])
    assert out.spins.shape == (2,) and out.positions.shape == (2, 2)
    assert sim.n_particles == 0 and sim.particle_ids.size == 0
    with pytest.raises(ValueError, match="no particles"):
        sim.step(1)
    again = sim.add_particles([[0.0, 0.2]], 0.01, material=mat)
    assert again.tolist() == [2]
    sim.step(100)
    assert sim.positions[0, 1] < 0.2
