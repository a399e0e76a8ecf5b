"""Contact detection: the cell + Verlet lists find exactly the brute-force pairs."""

from __future__ import annotations

import numpy as np
import pytest

from runout.dem import LinearSpringDashpot, Plane, Simulation, random_packing
from runout.dem.neighbours import brute_force_pairs, build_verlet, transpose


def as_set(pairs):
    return {(int(a), int(b)) for a, b in pairs}


def verlet_pairs(x, r, skin, lo, length, periodic, parallel=False):
    ptr, nbr = build_verlet(
        x, r, np.zeros(len(r), dtype=np.bool_), skin, lo, length, periodic, parallel
    )
    rows = np.repeat(np.arange(len(r)), np.diff(ptr))
    # rows are sorted, neighbours ascending within a row
    for i in range(len(r)):
        row = nbr[ptr[i] : ptr[i + 1]]
        assert np.all(np.diff(row) > 0) and np.all(row > i)
    return np.column_stack([rows, nbr])


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("periodic", ["none", "x", "all"])
@pytest.mark.parametrize("skin", [0.0, 0.25])
@pytest.mark.parametrize("parallel", [False, True])
def test_verlet_equals_brute_force(dim, periodic, skin, parallel):
    rng = np.random.default_rng(7)
    n = 600
    length = np.array([12.0, 9.0, 10.0])
    if dim == 2:
        length[1] = 1.0
    x = rng.random((n, 3)) * length
    if dim == 2:
        x[:, 1] = 0.0
    r = np.exp(rng.normal(np.log(0.3), 0.5, n)).clip(0.05, 1.2)  # polydisperse
    per = np.zeros(3, dtype=np.bool_)
    if periodic == "x":
        per[0] = True
    elif periodic == "all":
        per[[0, 2]] = True
        if dim == 3:
            per[1] = True
    lo = np.zeros(3)
    got = as_set(verlet_pairs(x, r, skin, lo, length, per, parallel))
    ref = as_set(brute_force_pairs(x, r, skin, lo, length, per))
    assert len(ref) > 100
    assert got == ref


def test_transpose_lists_every_pair_once():
    rng = np.random.default_rng(1)
    x = rng.random((300, 3)) * 5
    r = np.full(300, 0.3)
    per = np.zeros(3, dtype=np.bool_)
    ptr, nbr = build_verlet(x, r, np.zeros(300, np.bool_), 0.2, np.zeros(3), np.ones(3), per)
    rptr, rk = transpose(ptr, nbr, 300)
    for j in range(300):
        ks = rk[rptr[j] : rptr[j + 1]]
        assert np.all(nbr[ks] == j)
    assert np.array_equal(np.sort(rk), np.arange(nbr.size))


def test_lists_stay_valid_through_rebuilds():
    """A periodic gas: after many steps and rebuilds, every overlapping pair at the current
    positions is in the Verlet list, and the contacts of the last force evaluation are the
    brute-force overlaps at those positions."""
    L = 1.0
    pos, rad = random_packing(
        (0, 0, 0), (L, L, L), radius=0.04, solid_fraction=0.25, periodic=(True, True, True), rng=2
    )
    mat = LinearSpringDashpot(normal_stiffness=1e5, damping_ratio=0.0, friction=0.3)
    sim = Simulation(
        dim=3,
        gravity=(0, 0, 0),
        domain=((0, 0, 0), (L, L, L)),
        periodic=(True, True, True),
        dt_fraction=0.05,
        skin=0.01,
    )
    rng = np.random.default_rng(0)
    sim.add_particles(
        pos, rad, density=1000.0, velocities=rng.normal(0, 1.0, pos.shape), material=mat
    )
    sim.step(3000)
    assert sim.n_rebuilds > 20
    listed = as_set(sim.neighbour_pairs())
    now = as_set(sim.brute_force_pairs(0.0))
    assert now <= listed
    # positions of the last force evaluation
    x_prev = sim._p.x - sim._p.v * sim.dt
    length = sim._fpar[10:13].copy()
    ref = as_set(
        brute_force_pairs(x_prev, sim._p.rad, 0.0, sim._fpar[7:10].copy(), length, sim._periodic)
    )
    got = as_set(sim.contact_pairs())
    assert len(ref) > 5
    assert got == ref


def test_history_survives_rebuild():
    """A sheared contact: a forced Verlet rebuild mid-contact changes nothing."""

    def run(force_rebuild):
        mat = LinearSpringDashpot(normal_stiffness=1e5, damping_ratio=0.1, friction=10.0)
        sim = Simulation(dim=3, gravity=(0, 0, -9.81), dt_fraction=0.05)
        sim.add_particles([[0, 0, 0]], 0.01, density=2500.0, material=mat, fixed=True)
        sim.add_particles(
            [[0.0, 0.0, 0.02 - 1e-6]],
            0.01,
            density=2500.0,
            velocities=[[0.05, 0.0, 0.0]],
            material=mat,
        )
        out = []
        for k in range(40):
            before = sim.n_rebuilds
            if force_rebuild and k == 20:
                sim.positions = sim.positions  # invalidates the list
            sim.step(5)
            if force_rebuild and k == 20:
                assert sim.n_rebuilds == before + 1
            out.append(sim.velocities[1].copy())
            if k == 19:
                loaded = np.abs(sim._ht).max()
        return np.array(out), loaded

    a, loaded = run(False)
    b, _ = run(True)
    assert loaded > 0  # a tangential spring is loaded when the list is rebuilt
    np.testing.assert_array_equal(a, b)


def test_fixed_pairs_are_not_listed():
    mat = LinearSpringDashpot(normal_stiffness=1e5)
    sim = Simulation(dim=3)
    base = np.array([[0.0, 0, 0], [0.02, 0, 0], [0.04, 0, 0]])
    sim.add_particles(base, 0.01, material=mat, fixed=True)
    sim.add_particles([[0.0, 0.0, 0.02]], 0.01, material=mat)
    sim.add_wall(Plane(point=(0, 0, -0.01), normal=(0, 0, 1)), material=mat)
    sim.step(1)
    pairs = as_set(sim.neighbour_pairs())
    assert all(3 in p for p in pairs) and (0, 3) in pairs
