"""External forces: row-aligned, persistent, exact for a free particle, in the ledger."""

from __future__ import annotations

import numpy as np
import pytest

from runout.dem import LinearSpringDashpot, Plane, Simulation

MAT = LinearSpringDashpot.from_restitution(1e5, 0.5, friction=0.4)
pytestmark = pytest.mark.filterwarnings("ignore:particles were removed:FutureWarning")


@pytest.mark.parametrize("dim", [2, 3])
def test_free_particle_under_a_constant_force_is_exact(dim):
    """x(t) = x0 + F t²/(2m): the leapfrog is exact for a constant force when the velocity
    given (at the half step −dt/2) is −F dt/(2m), i.e. v(0) = 0."""
    dt = 1e-3
    sim = Simulation(dim=dim, gravity=(0.0,) * dim, dt=dt)
    x0 = np.array([0.3, -0.2, 1.0][-dim:])
    f = np.array([2.0, -1.5, 0.5][-dim:])
    sim.add_particles([x0], 0.05, density=2000.0, material=MAT)
    m = sim.masses[0]
    sim.velocities = [-f * dt / (2 * m)]
    sim.external_forces = [f]
    sim.step(1000)
    t = sim.time
    assert t == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(sim.positions[0], x0 + f * t**2 / (2 * m), rtol=1e-12)
    np.testing.assert_allclose(sim.velocities[0], f / m * (t - dt / 2), rtol=1e-12)
    # the forces persist until changed
    np.testing.assert_array_equal(sim.external_forces, [f])
    # the work of the force: F·Δx, to round-off, and the ledger closes
    e = sim.energy()
    t_e = e["time"]  # energies are at the last force evaluation, x(t − dt)
    assert t_e == pytest.approx(t - dt, rel=1e-12)
    assert e["external_work"] == pytest.approx(float(f @ f) * t_e**2 / (2 * m), rel=1e-12)
    assert abs(sim.energy_balance(relative=True)) < 1e-12


def test_a_force_that_balances_gravity_keeps_a_particle_still():
    sim = Simulation(dim=3, dt=1e-3)
    ids = sim.add_particles([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]], 0.05, density=2000.0, material=MAT)
    m = sim.masses
    sim.external_forces = [[0.0, 0.0, 9.81 * m[0]], [0.0, 0.0, 0.0]]
    sim.step(500)
    np.testing.assert_array_equal(sim.positions[0], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(sim.velocities[0], [0.0, 0.0, 0.0])
    assert sim.positions[1, 2] < 0.9  # the other one falls
    assert ids.tolist() == [0, 1]


def test_forces_stay_with_their_particles():
    sim = Simulation(dim=3, dt=1e-4, spatial_sort=True)
    pos = np.array([[0.3 * k, 0.0, 0.5] for k in range(6)])
    ids = sim.add_particles(pos, 0.05, density=2000.0, material=MAT)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=MAT)
    f = np.zeros((6, 3))
    f[:, 0] = np.arange(6) + 1.0
    sim.external_forces = f
    sim.step(10)
    sim.remove_particles([ids[1], ids[4]])
    np.testing.assert_array_equal(sim.external_forces, f[[0, 2, 3, 5]])
    new = sim.add_particles([[0.0, 1.0, 0.5]], 0.05, density=2000.0, material=MAT)
    assert sim.external_forces.shape == (5, 3)
    np.testing.assert_array_equal(sim.external_forces[sim.rows_of(new)], [[0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(sim.external_forces[:4], f[[0, 2, 3, 5]])
    x_before = sim.positions
    sim.step(100)
    # pushed along x in proportion to their forces (equal masses, free in x)
    dx = sim.positions[:, 0] - x_before[:, 0]
    assert dx[sim.rows_of(new)[0]] == pytest.approx(0.0, abs=1e-15)
    ratio = dx[:4] / np.array([1.0, 3.0, 4.0, 6.0])
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
    with pytest.raises(ValueError, match="external force"):
        sim.external_forces = np.zeros((4, 3))
    with pytest.raises(ValueError, match="not finite"):
        sim.external_forces = np.full((5, 3), np.nan)


def test_a_fixed_particle_ignores_its_external_force():
    sim = Simulation(dim=2, dt=1e-4)
    sim.add_particles([[0.0, 0.0]], 0.05, material=MAT, fixed=True)
    sim.add_particles([[0.5, 0.5]], 0.05, material=MAT)
    sim.external_forces = [[100.0, 100.0], [0.0, 0.0]]
    sim.step(10)
    np.testing.assert_array_equal(sim.positions[0], [0.0, 0.0])


def test_ledger_closes_when_external_forces_push_into_a_wall():
    """Damped contacts: the external work enters the balance, which closes to round-off."""
    sim = Simulation(dim=3)
    sim.add_particles(
        [[0.0, 0.0, 0.06], [0.12, 0.0, 0.06], [0.06, 0.0, 0.2]], 0.05, density=2650.0, material=MAT
    )
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=MAT)
    m = sim.masses
    sim.external_forces = [[3.0 * m[0], 0.0, -20.0 * m[0]], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    sim.run(0.3)
    e = sim.energy()
    assert e["external_work"] > 0.1 * e["dissipated_dashpot"] > 0
    assert abs(sim.energy_balance(relative=True)) < 1e-9
