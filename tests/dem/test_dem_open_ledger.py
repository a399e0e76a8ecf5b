"""The energy ledger of an open system: particles that come and go keep it closed.

``energy()["energy_added"]`` is what added particles bring in (kinetic, gravitational and
the elastic energy of their contacts at their first force evaluation) and
``energy()["energy_removed"]`` what removed ones carry out (the same, at the last force
evaluation before the removal); ``total`` subtracts the first and adds the second, so
:meth:`energy_balance` stays at round-off for damped contacts.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from runout.dem import HertzMindlin, LinearSpringDashpot, Plane, Simulation, random_packing

pytestmark = pytest.mark.filterwarnings("ignore:particles were removed:FutureWarning")
LINEAR = LinearSpringDashpot.from_restitution(1e5, 0.5, friction=0.5, rolling_friction=0.05)
HERTZ = HertzMindlin(youngs_modulus=5e7, restitution=0.5, friction=0.4)
STOCK = (
    "kinetic_translational",
    "kinetic_rotational",
    "gravitational",
    "elastic_normal",
    "elastic_tangential",
)


def stock(e):
    return sum(e[k] for k in STOCK)


@pytest.mark.parametrize(
    "mat,sort", [(LINEAR, False), (LINEAR, True), (HERTZ, False)], ids=["linear", "sorted", "hertz"]
)
def test_a_stream_of_particles_keeps_the_ledger_closed(mat, sort):
    """Particles poured in at the top and taken out at a far wall (and now and then one at
    random, in contact or not), under tilted gravity with mass damping and the default
    time step (it changes when the second particle arrives)."""
    sim = Simulation(dim=3, gravity=(2.0, 0.0, -9.81), mass_damping=0.2, spatial_sort=sort)
    rng = np.random.default_rng(1)
    r = 0.02
    sim.add_particles([[0.0, 0.0, 0.1]], r, density=2500.0, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.add_wall(Plane(point=(0.6, 0, 0), normal=(-1, 0, 0)), material=mat)
    sim.step(10)
    worst = 0.0
    added = removed = 0
    for k in range(100):
        x = [rng.uniform(0, 0.3), rng.uniform(-0.1, 0.1), 0.3]
        try:
            sim.add_particles(
                [x],
                r,
                density=2500.0,
                velocities=[[1.0, 0.0, -1.0]],
                spins=[[0, 3, 0]],
                material=mat,
            )
            added += 1
        except ValueError:
            pass  # landed on another one
        sim.step(40)
        out = sim.particle_ids[sim.positions[:, 0] > 0.5]
        if k % 7 == 3 and sim.n_particles > 3:
            out = np.union1d(out, sim.particle_ids[[rng.integers(sim.n_particles)]])
        if out.size:
            sim.remove_particles(out)
            removed += out.size
        sim.step(3)
        worst = max(worst, abs(sim.energy_balance(relative=True)))
    e = sim.energy()
    assert added > 80 and removed > 20
    assert e["energy_added"] > e["energy_removed"] > 0.05 * e["energy_added"]
    assert e["dissipated_dashpot"] > 0.1 * e["energy_added"]
    if mat is LINEAR:  # the default step changed with the second particle
        assert e["time_step_work"] != 0.0
    assert worst < 1e-10


@pytest.fixture(scope="module")
def resting():
    pos, rad = random_packing((0, 0, 0.0), (0.2, 0.2, 0.15), solid_fraction=0.25, radius=0.012)
    sim = Simulation(dim=3, dt=1e-4)
    sim.add_particles(pos, rad, density=2500.0, material=LINEAR)
    for p, n in [((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)), ((0.2, 0, 0), (-1, 0, 0))]:
        sim.add_wall(Plane(point=p, normal=n), material=LINEAR)
    sim.run(0.3)
    return sim


def test_removed_particles_take_their_contacts_energy_with_them(resting):
    sim = copy.deepcopy(resting)
    before = sim.energy()
    ids = sim.particle_ids[sim.positions[:, 2] < 0.03][:10]  # on the floor, under others
    sim.remove_particles(ids)
    after = sim.energy()
    out = after["energy_removed"] - before["energy_removed"]
    assert out == pytest.approx(stock(before) - stock(after), rel=1e-12)
    assert after["total"] == pytest.approx(before["total"], rel=1e-13)
    # they were in contact: elastic energy left with them
    assert after["elastic_normal"] < before["elastic_normal"]
    assert before["elastic_normal"] - after["elastic_normal"] > 5e-3 * before["elastic_normal"]
    sim.step(500)  # the packing falls into the hole: still closed
    assert abs(sim.energy_balance(relative=True)) < 1e-10


@pytest.mark.parametrize("vz", [0.0, -0.2])
def test_an_added_particle_brings_its_energy_and_that_of_its_contacts(vz):
    """Added onto a fixed particle, overlapping it by 0.5 % of the radius, at rest or
    moving into it: it brings its (shadow) kinetic energy, m g z and the spring's ½ k δ²,
    all at its first force evaluation; its first half-step contact work is no one's."""
    sim = Simulation(dim=3, dt=1e-4)
    sim.add_particles([[0.0, 0.0, 0.0]], 0.012, density=2500.0, material=LINEAR, fixed=True)
    sim.add_particles([[0.5, 0.0, 0.3]], 0.012, density=2500.0, material=LINEAR)
    sim.step(20)  # the ledger runs
    r = 0.01
    z = 0.012 + 0.995 * r
    before = sim.energy()["energy_added"]
    new = sim.add_particles(
        [[0.0, 0.0, z]], r, density=2500.0, velocities=[[0.0, 0.0, vz]], material=LINEAR
    )
    sim.step(1)
    brought = sim.energy()["energy_added"] - before
    row = sim.rows_of(new)[0]
    m = sim.masses[row]
    kinetic = 0.5 * m * vz * sim.velocities[row, 2]  # ½ m v_{½}·v_{3/2}
    spring = 0.5 * LINEAR.normal_stiffness * (0.005 * r) ** 2
    assert spring > 1e-3 * m * 9.81 * z
    assert brought == pytest.approx(kinetic + m * 9.81 * z + spring, rel=1e-12)
    sim.step(2000)  # it bounces off and lands again
    assert sim.energy()["dissipated_dashpot"] > 0.1 * spring
    assert abs(sim.energy_balance(relative=True)) < 1e-10


def test_a_free_particle_added_and_removed(resting):
    """Far from everything: what comes in is ½ m v·v + m g z, what goes out likewise."""
    sim = copy.deepcopy(resting)
    e0 = sim.energy()
    new = sim.add_particles(
        [[0.1, 0.1, 1.0]], 0.01, density=2000.0, velocities=[[0.0, 0, 0.5]], material=LINEAR
    )
    m = sim.masses[sim.rows_of(new)[0]]
    sim.step(200)
    e1 = sim.energy()
    dt = sim.dt
    # entry at the first force evaluation: shadow kinetic energy ½ m v_{½}·v_{3/2}
    v1, v2 = 0.5, 0.5 - 9.81 * dt
    assert e1["energy_added"] - e0["energy_added"] == pytest.approx(
        0.5 * m * v1 * v2 + m * 9.81 * 1.0, rel=1e-12
    )
    z, vz = sim.positions[sim.rows_of(new)[0], 2], sim.velocities[sim.rows_of(new)[0], 2]
    sim.remove_particles(new)
    e2 = sim.energy()
    # exit at the last force evaluation: x_n = x_{n+1} − v_{n+½} dt, ½ m v_{n−½}·v_{n+½}
    out = e2["energy_removed"] - e1["energy_removed"]
    assert out == pytest.approx(
        0.5 * m * (vz + 9.81 * dt) * vz + m * 9.81 * (z - vz * dt), rel=1e-10
    )
    sim.step(100)
    assert abs(sim.energy_balance(relative=True)) < 1e-10


def test_a_wall_added_mid_run_restarts_the_balance(resting):
    sim = copy.deepcopy(resting)
    sim.add_wall(Plane(point=(0, 0, 2.0), normal=(0, 0, -1)), material=LINEAR)  # a lid
    sim.step(300)
    assert abs(sim.energy_balance(relative=True)) < 1e-10
    assert sim.energy()["dissipated_dashpot"] > 0  # the cumulative parts were kept
