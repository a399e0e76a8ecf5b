"""Spatial sorting: renumbering the particles in cell order changes nothing but round-off.

The engine may keep its particles in the order of their contact-detection cells (renumbered
at every neighbour-list rebuild). Trajectories, energies, contacts and their tangential
springs must then be those of the unsorted run up to the summation order of the contact
forces, and everything the user sees stays in particle-id order.
"""

from __future__ import annotations

import numpy as np
import pytest

from runout.dem import (
    InstabilityError,
    LinearSpringDashpot,
    Plane,
    Simulation,
    random_packing,
)

L = 1.0
H = 0.3


def sheared_bed(spatial_sort, parallel=False, seed=5, **kw):
    """A frictional polydisperse bed on a plane, periodic in x and y, under tilted gravity,
    with rolling resistance; particles given in a shuffled order."""
    rng = np.random.default_rng(seed)
    pos, rad = random_packing(
        (0, 0, 0.0),
        (L, L, H),
        solid_fraction=0.25,
        radius=0.04,
        periodic=(True, True, False),
        rng=seed,
    )
    rad = rad * rng.uniform(0.7, 1.0, rad.size)  # polydisperse
    perm = rng.permutation(rad.size)
    pos, rad = pos[perm], rad[perm]
    mat = LinearSpringDashpot(
        normal_stiffness=1e5,
        damping_ratio=0.3,
        friction=0.5,
        tangential_damping_ratio=0.1,
        rolling_friction=0.05,
    )
    sim = Simulation(
        dim=3,
        gravity=(5.0, 0.0, -30.0),
        domain=((0, 0, -0.1), (L, L, 2.0)),
        periodic=(True, True, False),
        dt_fraction=0.1,
        skin=0.004,
        spatial_sort=spatial_sort,
        parallel=parallel,
        **kw,
    )
    sim.add_particles(
        pos, rad, density=2500.0, material=mat, velocities=rng.normal(0, 0.3, pos.shape)
    )
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    return sim


def springs_by_id(sim):
    """Tangential springs of the contacts, keyed by the particle-id pair (i < j)."""
    ii = np.repeat(np.arange(sim.n_particles), np.diff(sim._ptr))
    out = {}
    for k in np.flatnonzero(sim._pst[:, 0] > 0):
        a, b = int(sim._p.order[ii[k]]), int(sim._p.order[sim._nbr[k]])
        sign = 1.0 if a < b else -1.0  # the spring of (j, i) is minus that of (i, j)
        out[(min(a, b), max(a, b))] = sign * sim._ht[k]
    return out


@pytest.fixture(scope="module")
def reference():
    sim = sheared_bed(spatial_sort=False)
    sim.run(0.15, record_interval=0.05)
    return sim


@pytest.mark.parametrize("parallel", [False, True])
def test_sorted_run_equals_unsorted_to_round_off(reference, parallel):
    ref = reference
    sim = sheared_bed(spatial_sort=True, parallel=parallel)
    sim.run(0.15, record_interval=0.05)
    assert not ref._sorted
    assert sim._sorted and sim._nsorts > 3  # renumbered at several rebuilds
    assert sim.n_rebuilds == ref.n_rebuilds > 3
    # the particles did move: contacts opened and closed, springs slid
    moved = np.abs(ref.unwrapped_positions - ref._records[0]["unwrapped"]).max()
    assert moved > 0.02
    vscale = np.abs(ref.velocities).max()
    np.testing.assert_allclose(sim.positions, ref.positions, rtol=0, atol=1e-10)
    np.testing.assert_allclose(sim.unwrapped_positions, ref.unwrapped_positions, atol=1e-10)
    np.testing.assert_allclose(sim.velocities, ref.velocities, rtol=0, atol=1e-8 * vscale)
    np.testing.assert_allclose(sim.spins, ref.spins, rtol=0, atol=1e-8 * np.abs(ref.spins).max())
    # contacts and their tangential springs (the histories followed the renumbering)
    np.testing.assert_array_equal(sim.contact_pairs(), ref.contact_pairs())
    np.testing.assert_array_equal(sim.neighbour_pairs(), ref.neighbour_pairs())
    a, b = springs_by_id(sim), springs_by_id(ref)
    assert a.keys() == b.keys() and len(a) > 100
    spring = max(np.abs(h).max() for h in b.values())
    assert spring > 0
    for key, h in b.items():
        np.testing.assert_allclose(a[key], h, rtol=0, atol=1e-7 * spring)
    # energies, wall force and the records, in particle-id order
    ea, eb = sim.energy(), ref.energy()
    for key, val in eb.items():
        assert ea[key] == pytest.approx(val, rel=1e-7, abs=1e-12), key
    np.testing.assert_allclose(sim.wall_forces, ref.wall_forces, rtol=1e-7)
    ds_a, ds_b = sim.results(), ref.results()
    np.testing.assert_allclose(ds_a["position"].values, ds_b["position"].values, atol=1e-10)
    np.testing.assert_array_equal(
        ds_a["coordination_number"].values, ds_b["coordination_number"].values
    )
    np.testing.assert_allclose(
        ds_a["mean_normal_force"].values, ds_b["mean_normal_force"].values, rtol=1e-6, atol=1e-9
    )
    assert abs(sim.energy_balance()) == pytest.approx(abs(ref.energy_balance()), abs=1e-9)


def test_ids_stay_put_when_sorted():
    """Ids returned by add_particles, the setters and particles added after a renumbering."""
    sim = sheared_bed(spatial_sort=True)
    n0 = sim.n_particles
    x0 = sim.positions
    r0 = sim.radii
    sim.step(50)
    assert sim._sorted and np.any(sim._p.order != np.arange(n0))
    np.testing.assert_array_equal(sim.radii, r0)
    # each row is still the same particle
    assert np.abs(sim.unwrapped_positions - x0).max() < 0.05
    # the setters address particles by id
    vel = sim.velocities
    vel[7] = (0.0, 0.0, 1.0)
    sim.velocities = vel
    np.testing.assert_array_equal(sim.velocities[7], (0.0, 0.0, 1.0))
    pos = sim.positions
    pos[3] = (0.5, 0.5, 1.5)
    sim.positions = pos
    np.testing.assert_array_equal(sim.positions[3], (0.5, 0.5, 1.5))
    ids = sim.add_particles([[0.2, 0.2, 1.8]], 0.02, density=2500.0, material=sim._materials[0])
    assert ids.tolist() == [n0]
    sim.step(20)
    assert sim.positions[n0, 2] < 1.8 and sim.radii[n0] == 0.02
    np.testing.assert_array_equal(sim.radii[:n0], r0)


@pytest.mark.parametrize(
    "growth,kick,reason,with_other",
    [
        (1e3, (0.0, 0.0, -400.0), "energy growth", False),
        (0.0, (0.0, 0.0, -60.0), "overlap", False),  # through the bed into the plane
        (0.0, (60.0, 0.0, 0.0), "overlap", True),  # into a neighbour
    ],
)
def test_blow_up_names_the_particle_id_when_sorted(growth, kick, reason, with_other):
    sim = sheared_bed(spatial_sort=True, energy_growth_limit=growth)
    sim.step(20)
    assert sim._sorted
    target = 11
    assert sim._rank[target] != target  # its internal row is another
    vel = sim.velocities
    vel[target] = kick
    sim.velocities = vel
    with pytest.raises(InstabilityError) as info:
        sim.step(400)
    err = info.value
    assert err.reason == reason
    # particle ids, not internal rows
    assert target in (err.particle, err.other)
    assert (err.other >= 0) == with_other
    assert f"particle {err.particle}" in str(err)
