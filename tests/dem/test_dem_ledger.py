"""The energy ledger of damped impacts closes to round-off (the leapfrog's work identity).

With the shadow kinetic energy ``½ m v_{n−½}·v_{n+½}`` the trapezoidal work of every force
equals the change of kinetic energy exactly, so booking the contact dissipation as the
contact work minus the change of elastic energy closes the balance to round-off, at any
time step — as long as the step in which a contact opens (whose interval still holds the
second half of the contact's last work and the release of its elastic energy) is booked
too. Before that was done, the README's bounce lost 3.7 % (default dt), 1.1 % (0.05) and
0.22 % (0.01 of the critical step): first order in dt, the dashpot force's last half-step.
"""

from __future__ import annotations

import numpy as np
import pytest

from runout.dem import HertzMindlin, LinearSpringDashpot, Plane, Simulation


def readme_bounce(dt_fraction, material=None, velocity=(0.0, 0.0, 0.0), spin=(0.0, 0.0, 0.0)):
    """The README's snippet: a ball dropped from 0.5 m on a plane, restitution 0.5."""
    sim = Simulation(dim=3, gravity=(0.0, 0.0, -9.81), dt_fraction=dt_fraction)
    rock = material or LinearSpringDashpot.from_restitution(2e5, 0.5, friction=0.5)
    sim.add_particles(
        [[0.0, 0.0, 0.5]], 0.05, density=2650.0, velocities=[velocity], spins=[spin], material=rock
    )
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=rock)
    sim.run(1.0)
    return sim


@pytest.mark.parametrize("dt_fraction", [0.2, 0.05, 0.01])
def test_readme_bounce_ledger_closes_to_round_off(dt_fraction):
    sim = readme_bounce(dt_fraction)
    e = sim.energy()
    m = sim.masses[0]
    released = m * 9.81 * (0.5 - 0.05)  # the ball ends resting on the plane
    # it did bounce and settle: almost all the released energy went into the dashpots
    assert e["kinetic_translational"] < 1e-6 * released
    assert e["dissipated_dashpot"] == pytest.approx(released, rel=1e-3)
    assert abs(sim.energy_balance(relative=True)) < 1e-9
    assert abs(sim.energy_balance()) < 1e-9 * released
    # the direct per-contact estimate stays an independent O(dt) check
    assert e["dissipated_contacts_direct"] != pytest.approx(e["dissipated_dashpot"], rel=1e-6)


@pytest.mark.parametrize(
    "material",
    [
        LinearSpringDashpot.from_restitution(2e5, 0.5, friction=0.5, rolling_friction=0.05),
        HertzMindlin(youngs_modulus=1e8, restitution=0.5, friction=0.3),
    ],
    ids=["linear-friction-rolling", "hertz"],
)
def test_oblique_spinning_bounce_ledger_closes(material):
    """Sliding, rolling resistance and the Hertz clamp: every contact end is booked."""
    sim = readme_bounce(0.2, material, velocity=(1.0, 0.0, 0.0), spin=(0.0, 5.0, 0.0))
    e = sim.energy()
    assert e["dissipated_friction"] > 0.01 * e["dissipated_dashpot"] > 0
    assert abs(sim.energy_balance(relative=True)) < 1e-9


def test_step_that_opens_a_contact_is_booked():
    """Stepping one step at a time: the residual never jumps when the ball leaves the plane."""
    rock = LinearSpringDashpot.from_restitution(2e5, 0.5, friction=0.5)
    sim = Simulation(dim=3, dt_fraction=0.2)
    sim.add_particles([[0.0, 0.0, 0.06]], 0.05, density=2650.0, material=rock)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=rock)
    res = []
    touching = []
    for _ in range(300):
        sim.step(1)
        res.append(sim.energy_balance())
        touching.append(sim.energy()["elastic_normal"] > 0)
    touching = np.array(touching)
    opened = np.flatnonzero(touching[:-1] & ~touching[1:]) + 1
    assert opened.size >= 1  # it bounced off at least once
    scale = sim.masses[0] * 9.81 * 0.01
    assert np.abs(res).max() < 1e-9 * scale
