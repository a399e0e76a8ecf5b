"""add_particles checks overlaps through the cell grid of the last list build (O(k)).

The grid holds every particle present at the last neighbour-list build, binned where it
was then; each has moved less than half the skin since (else a rebuild is due and the
check searches everything, as it does before the first step). Particles added since are
checked directly. The indexed check must find exactly the pairs the full search finds.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import runout.dem._lifecycle as lifecycle_module
from runout.dem import LinearSpringDashpot, Plane, Simulation, random_packing

pytestmark = pytest.mark.filterwarnings("ignore:particles were removed:FutureWarning")
MAT = LinearSpringDashpot(normal_stiffness=1e5, damping_ratio=0.3, friction=0.5)


def bed(periodic=True, sort=True):
    rng = np.random.default_rng(3)
    per = (periodic, periodic, False)
    pos, rad = random_packing(
        (0, 0, 0.0), (1.0, 1.0, 0.3), solid_fraction=0.25, radius=0.03, periodic=per, rng=3
    )
    rad = rad * rng.uniform(0.6, 1.0, rad.size)
    sim = Simulation(
        dim=3,
        gravity=(3.0, 0.0, -9.81),
        domain=((0, 0, -0.1), (1.0, 1.0, 2.0)) if periodic else None,
        periodic=per if periodic else None,
        spatial_sort=sort,
    )
    sim.add_particles(
        pos, rad, density=2500.0, material=MAT, velocities=rng.normal(0, 0.5, pos.shape)
    )
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=MAT)
    return sim


def full_search(sim, x3, rad):
    ref = copy.deepcopy(sim)
    ref._grid = None
    return ref._touching(x3, rad)


@pytest.mark.parametrize("periodic,sort", [(True, True), (False, False)])
def test_indexed_check_finds_what_the_full_search_finds(periodic, sort):
    sim = bed(periodic, sort)
    rng = np.random.default_rng(0)
    found = 0
    for rnd in range(4):
        sim.step(150)
        if rnd == 1:
            sim.remove_particles(sim.particle_ids[::7])
        if rnd == 2:  # pending particles: added since the last build
            sim.add_particles(
                [[0.5, 0.5, 1.5], [0.2, 0.7, 1.5]], 0.03, density=2500.0, material=MAT
            )
        assert sim._grid is not None
        x3 = np.column_stack(
            [rng.uniform(0, 1, 400), rng.uniform(0, 1, 400), rng.uniform(0, 1.6, 400)]
        )
        if periodic:
            x3[:, :2] = np.minimum(x3[:, :2], 1.0 - 1e-9)
        r3 = rng.uniform(0.01, 0.05, 400)
        a, b = sim._touching(x3, r3)
        ra, rb = full_search(sim, x3, r3)
        np.testing.assert_array_equal(a, ra)
        np.testing.assert_array_equal(b, rb)
        found += a.size
    assert found > 300  # many touching pairs were found, against old, pending and new ones


def test_the_grid_is_used_and_the_new_particle_is_listed_at_the_next_step(monkeypatch):
    sim = bed()
    sim.step(50)
    x = sim.positions
    top = int(np.argmax(x[:, 2]))
    r = 0.02
    pos = x[top] + [0.0, 0.0, sim.radii[top] + 0.995 * r]  # touching the topmost one

    def no_full_search(*args, **kwargs):
        raise AssertionError("the full search was used")

    monkeypatch.setattr(lifecycle_module, "build_verlet", no_full_search)
    new = sim.add_particles([pos], r, density=2500.0, material=MAT)
    monkeypatch.undo()
    sim.step(1)
    pair = sorted((int(new[0]), int(sim.particle_ids[top])))
    assert pair in sim.contact_pairs().tolist()
    assert pair in sim.neighbour_pairs().tolist()


def test_an_overlap_found_through_the_grid_names_the_particles():
    sim = bed()
    sim.step(50)
    x = sim.positions
    target = 17
    with pytest.raises(
        ValueError, match=f"particle 0 overlaps existing particle {sim.particle_ids[target]} by"
    ):
        sim.add_particles([x[target] + [0.0, 0.0, 0.01]], 0.02, density=2500.0, material=MAT)
    # particles moved by hand: their largest move is measured, same answer
    pos = sim.positions
    pos[target] += [0.0, 0.0, 0.2]
    sim.positions = pos
    assert not sim._grid_ok
    with pytest.raises(ValueError, match=f"existing particle {sim.particle_ids[target]} by"):
        sim.add_particles([pos[target] + [0.0, 0.0, 0.01]], 0.02, density=2500.0, material=MAT)
    sim.add_particles([x[target] + [0.0, 0.0, 0.01]], 0.02, density=2500.0, material=MAT)
    # the full search, before any step
    sim = bed()
    x = sim.positions
    with pytest.raises(ValueError, match=f"existing particle {sim.particle_ids[target]} by"):
        sim.add_particles([x[target] + [0.0, 0.0, 0.01]], 0.02, density=2500.0, material=MAT)
