"""Time step as a fraction of the critical one, 0.05 … 2 (``allow_unstable=True``).

A sphere resting on a plane under gravity, released from 1.1 × its static overlap: one
linear contact, whose exact stability limit for the central-difference scheme with a
dashpot is ``dt_c = 2/ω (√(1 + ζ²) − ζ)`` (what ``critical_time_step()`` returns).
Below it the motion stays bounded (energy conserved for ζ = 0, decaying for ζ > 0); past
it the run must stop with a message naming the step and the particle, keeping the records.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.dem import InstabilityError, LinearSpringDashpot, Plane, Simulation

K = 1e4
R = 0.01
RHO = 2500.0


def resting(fraction, zeta):
    mat = LinearSpringDashpot(normal_stiffness=K, damping_ratio=zeta, friction=0.5)
    m = RHO * 4 / 3 * math.pi * R**3
    d_eq = m * 9.81 / K
    sim = Simulation(dim=3, allow_unstable=True)
    sim.add_particles([[0.0, 0.0, R - 1.1 * d_eq]], R, density=RHO, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    crit = sim.critical_time_step()
    w = math.sqrt(K / m)
    assert crit == pytest.approx(2.0 / w * (math.sqrt(1 + zeta**2) - zeta), rel=1e-12)
    sim.dt = fraction * crit
    return sim, d_eq


@pytest.mark.parametrize("zeta", [0.0, 0.3])
@pytest.mark.parametrize("fraction", [0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 0.98])
def test_stable_below_critical(fraction, zeta):
    sim, d_eq = resting(fraction, zeta)
    z_eq = R - d_eq
    amp0 = 0.1 * d_eq
    # leapfrog orbit of an undamped oscillator started at rest: |x| <= A / √(1 − (ω dt/2)²)
    bound = 1.01 * amp0 / math.sqrt(1.0 - fraction**2)
    e0 = None
    for _ in range(20):
        sim.run(sim.time + 200 * sim.dt, record_interval=50 * sim.dt)
        amp = abs(sim.positions[0, 2] - z_eq)
        assert amp < bound  # bounded, as the scheme's theory says
        e = sim.energy()
        mech = e["kinetic_translational"] + e["gravitational"] + e["elastic_normal"]
        e0 = mech if e0 is None else e0
    assert np.all(np.isfinite(sim.positions))
    if zeta == 0.0:
        # the leapfrog's conserved energy: bounded to round-off below the limit
        assert abs(sim.energy_balance()) < 1e-9 * abs(e["gravitational"])
    else:
        assert abs(sim.positions[0, 2] - z_eq) < 0.05 * amp0  # decayed


@pytest.mark.parametrize("zeta", [0.0, 0.3])
@pytest.mark.parametrize("fraction", [1.05, 1.25, 1.5, 2.0])
def test_blow_up_detected_beyond_critical(fraction, zeta):
    sim, _ = resting(fraction, zeta)
    with pytest.raises(InstabilityError, match=r"unstable at step \d+ .* of particle 0") as info:
        sim.run(10_000 * sim.dt, record_interval=20 * sim.dt)
    err = info.value
    assert err.particle == 0
    # the sphere's wall contact is past its own critical step from the first step
    assert err.reason == "contact past its critical step"
    assert err.details["step_ratio"] == pytest.approx(fraction, rel=1e-9)
    assert 0 < err.step < 10_000
    ds = sim.results()
    assert ds.sizes["time"] >= 2  # the records so far, plus the state at the blow-up
    assert np.all(np.isfinite(ds["position"].isel(time=0).values))
    assert ds["time"].values[-1] == pytest.approx(err.time)


def test_fixed_dt_above_critical_is_refused():
    mat = LinearSpringDashpot(normal_stiffness=K, damping_ratio=0.1)
    sim = Simulation(dim=3)
    sim.add_particles([[0.0, 0.0, R]], R, density=RHO, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.dt = 1.2 * sim.critical_time_step()
    with pytest.raises(ValueError, match="above the critical time step"):
        sim.step(1)
    sim.dt = None  # back to the default: a safe fraction
    assert sim.dt == pytest.approx(sim.dt_fraction * sim.critical_time_step())
    sim.step(10)
    assert sim.n_steps == 10
