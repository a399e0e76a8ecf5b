"""The per-contact checks: each contact's own critical step, and its energy audit.

Step check: a contact whose linearised oscillator (its effective mass, its damping ratio;
for Hertz the tangent stiffness ``2 E* √(R* δ)`` at its overlap) is integrated past the
central-difference limit stops the run (reason ``"contact past its critical step"``).

Energy audit: the work ``W`` of a contact's normal force on the particles over its life
is, for the leapfrog, the contact's exact share of the change of the half-step kinetic
energy: for a binary impact ``W = (e² − 1) ½ m* v²`` to round-off (checked below where the
reference energy is the incoming kinetic energy, i.e. damped impacts). A contact that
opens with ``W > contact_energy_limit × E_ref`` stops the run (``"contact created
energy"``).

Tolerances: the restitution of the damped linear impact (ζ = 0.2, exact 0.5266) at 0.1
and 0.3 of the critical step was measured 0.5302 and 0.5329 (0.7 %, 1.2 %): 2 % is
asserted; the Hertz elastic impact at 0.01 m/s and 3 × the Rayleigh step gave e = 1.0024:
1 % is asserted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.bench.cases import DEM_K, DEM_R, DEM_RHO, GLASS, _impact_state
from runout.bench.stability import resting_sphere
from runout.dem import (
    HertzMindlin,
    InstabilityError,
    LinearSpringDashpot,
    Plane,
    Simulation,
    restitution_from_damping_ratio,
)

STEP = "contact past its critical step"
ENERGY = "contact created energy"


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.3, 0.6])
@pytest.mark.parametrize("fraction", [1.02, 1.5])
def test_resting_sphere_past_critical_stops(fraction, zeta):
    sim, *_ = resting_sphere(fraction, zeta)
    with pytest.raises(InstabilityError, match="contact of particle 0 with wall 0") as info:
        sim.step(2000)
    err = info.value
    assert err.reason == STEP
    assert err.particle == 0 and err.other == -1 and err.details["wall"] == 0
    assert err.step <= 2000
    # the ratio reported is the contact's own: here the global critical step's contact
    assert err.details["step_ratio"] == pytest.approx(fraction, rel=1e-9)


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.3, 0.6])
@pytest.mark.parametrize("fraction", [0.5, 0.9, 0.98])
def test_resting_sphere_below_critical_runs(fraction, zeta):
    sim, *_ = resting_sphere(fraction, zeta)
    sim.step(2000)
    assert sim.contact_step_ratio == pytest.approx(fraction, rel=1e-9)
    assert np.all(np.isfinite(sim.positions))


def _linear_impact(fraction, zeta=0.2, pair=False, **kw):
    mat = LinearSpringDashpot(normal_stiffness=DEM_K, damping_ratio=zeta, friction=0.0)
    state = _impact_state(mat, pair=pair, v0=1.0, radius=DEM_R, density=DEM_RHO)
    sim = state["sim"]
    if "contact_energy_limit" in kw:
        sim.contact_energy_limit = kw["contact_energy_limit"]
    sim.dt = fraction * sim.critical_time_step()
    return sim


def _restitution(sim, pair):
    v = sim.velocities
    return float(v[1, 0] - v[0, 0]) if pair else float(v[0, -1])


@pytest.mark.parametrize("pair", [False, True])
def test_damped_impact_at_09_critical_created_energy(pair):
    sim = _linear_impact(0.9, pair=pair)
    with pytest.raises(InstabilityError, match="contact created energy") as info:
        sim.step(100)
    err = info.value
    assert err.reason == ENERGY
    assert err.particle == 0
    assert err.other == (1 if pair else -1)
    assert err.details["wall"] == (-1 if pair else 0)
    # resolved in one step; the energy created (e = 1.77 without the check) is positive
    assert err.details["contact_steps"] == 1
    assert err.details["energy_created"] > 0.5 * err.details["reference_energy"]
    assert "1 steps" in str(err) and "E_ref" in str(err)
    # with the audit's stop disabled the run goes on, and the rebound is the silent 1.77
    sim = _linear_impact(0.9, pair=pair, contact_energy_limit=0.0)
    sim.step(100)
    assert _restitution(sim, pair) == pytest.approx(1.7678, abs=1e-3)
    assert sim.contact_energy_ratio > 0.5


@pytest.mark.parametrize("pair", [False, True])
@pytest.mark.parametrize("fraction", [0.1, 0.3])
def test_damped_impact_resolved_runs(fraction, pair):
    sim = _linear_impact(fraction, pair=pair)
    sim.step(int(20 / fraction) + 10)
    e_exact = restitution_from_damping_ratio(0.2)
    assert _restitution(sim, pair) == pytest.approx(e_exact, rel=0.02)
    assert sim.contact_energy_ratio < 0.0


@pytest.mark.parametrize("pair", [False, True])
@pytest.mark.parametrize("zeta", [0.2, 0.5])
@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.5])
def test_work_identity_binary_impact(fraction, zeta, pair):
    """W = (e² − 1) × incoming normal kinetic energy, to round-off (E_ref = ½ m* v² here:
    a damped contact stores less than it was brought)."""
    sim = _linear_impact(fraction, zeta=zeta, pair=pair)
    sim.step(int(20 / fraction) + 10)
    e = _restitution(sim, pair)
    assert sim.contact_energy_ratio == pytest.approx(e * e - 1.0, abs=1e-12)


def test_work_identity_across_list_rebuilds():
    """The pair's audit is carried over neighbour-list rebuilds (a tiny skin: one every
    few steps during the contact) and spatial renumbering."""
    zeta = 0.3
    mat = LinearSpringDashpot(normal_stiffness=DEM_K, damping_ratio=zeta, friction=0.0)
    sim = Simulation(dim=3, gravity=(0.0, 0.0, 0.0), skin=1e-5, spatial_sort=True)
    # the second particle first: the pair changes order when the rows are sorted
    sim.add_particles([(2 * DEM_R, 0.0, 0.0), (0.0, 0.0, 0.0)], DEM_R, density=DEM_RHO,
                      velocities=[(-0.5, 0.0, 0.0), (0.5, 0.0, 0.0)], material=mat)  # fmt: skip
    sim.step(200)
    assert sim.n_rebuilds > 10
    e = float(sim.velocities[0, 0] - sim.velocities[1, 0])
    assert 0.3 < e < 0.45  # (exact 0.372; 0.400 at the default step)
    assert sim.contact_energy_ratio == pytest.approx(e * e - 1.0, abs=1e-12)


def test_polydisperse_light_particles_that_never_touch_run():
    """dt above the global critical step (set by the light particle) but below that of the
    heavy pair's contact: runs while the light particle touches nothing, stops once it
    does."""
    mat = LinearSpringDashpot(normal_stiffness=DEM_K, damping_ratio=0.2, friction=0.3)

    def build(light_at):
        sim = Simulation(dim=3, gravity=(0.0, 0.0, 0.0), allow_unstable=True)
        sim.add_particles([(0.0, 0.0, 0.0), (0.04, 0.0, 0.0)], 0.02, density=DEM_RHO,
                          velocities=[(0.5, 0.0, 0.0), (-0.5, 0.0, 0.0)], material=mat)  # fmt: skip
        sim.add_particles([light_at], 0.001, density=DEM_RHO, material=mat)
        heavy = 0.5 * float(sim.masses[0])
        w = math.sqrt(DEM_K / heavy)
        dt_heavy = 2.0 / w * (math.sqrt(1.0 + 0.04) - 0.2)
        sim.dt = 0.3 * dt_heavy
        assert sim.dt > 5.0 * sim.critical_time_step()  # the light one's limit
        return sim

    sim = build((0.0, 0.5, 0.0))  # far away: never touches
    sim.step(400)
    v = sim.velocities
    e = float(v[1, 0] - v[0, 0])
    assert e == pytest.approx(restitution_from_damping_ratio(0.2), rel=0.02)
    assert sim.contact_step_ratio < 0.31
    # on the heavy pair's axis, in the way of the second heavy one's rebound: its contact is
    # far past its own limit and stops the run, naming both particles
    sim = build((0.075, 0.0, 0.0))
    with pytest.raises(InstabilityError, match=STEP) as info:
        sim.step(400)
    assert {info.value.particle, info.value.other} == {1, 2}
    assert info.value.details["step_ratio"] > 5.0


def _hertz_impact(v0, fraction, steps_per_contact=0.0):
    """A glass sphere on a rigid plane; by default the stability limit alone is checked."""
    mat = HertzMindlin(restitution=1.0, **GLASS)
    rigid = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.2, restitution=1.0, friction=0.0)
    state = _impact_state(mat, pair=False, v0=v0, radius=DEM_R, density=2800.0,
                          wall_material=rigid)  # fmt: skip
    sim = state["sim"]
    sim.hertz_steps_per_contact = steps_per_contact
    sim.dt = fraction * sim.critical_time_step()
    return sim


def test_hertz_fast_impact_past_tangent_stiffness_limit():
    # 3 × the Rayleigh step: at 10 m/s the tangent stiffness 2 E* √(R* δ) at the overlap
    # reached in the first step puts the contact past its limit (measured 2.5 ×)
    sim = _hertz_impact(10.0, 3.0)
    with pytest.raises(InstabilityError, match=STEP) as info:
        sim.step(4000)
    assert info.value.details["step_ratio"] > 1.0
    assert info.value.step <= 3


def test_hertz_slow_impact_runs():
    # the same step at 0.01 m/s: a shallower overlap, a softer contact (measured 0.49 ×)
    sim = _hertz_impact(0.01, 3.0)
    sim.step(4000)
    assert sim.velocities[0, -1] / 0.01 == pytest.approx(1.0, rel=0.01)
    assert 0.3 < sim.contact_step_ratio < 1.0
    assert abs(sim.contact_energy_ratio) < 0.05


def test_hertz_step_limit_formula():
    """The check's coefficient: dt² K √(R* δ) > m* ⇔ dt ω > 2 (√(1 + ζ²) − ζ), with
    ω² = 2 E* √(R* δ)/m* and ζ = α/√6."""
    from runout.dem.materials import tsuji_alpha, wall_parameters

    mat = HertzMindlin(youngs_modulus=1e9, poisson_ratio=0.3, restitution=0.5)
    p = wall_parameters(mat, mat)
    zeta = tsuji_alpha(0.5) / math.sqrt(6.0)
    g = math.sqrt(1.0 + zeta**2) - zeta
    estar, m, rstar, delta = p[1], 0.01, 0.005, 1e-5
    w = math.sqrt(2.0 * estar * math.sqrt(rstar * delta) / m)
    dt_c = 2.0 * g / w
    q = dt_c**2 * p[14] * math.sqrt(rstar * delta) / m
    assert q == pytest.approx(1.0, rel=1e-12)


def test_hertz_resolution_limit_formula():
    """With ``N`` steps per contact: dt² K √(R* δ) > m* ⇔ ω dt > 4.030/N (the elastic
    impact's ω_max t_c = 2 I √(15/8), I from quadrature), where it is below the stability
    limit 2 (√(1 + ζ²) − ζ); N = 0 leaves the stability limit."""
    from scipy.integrate import quad

    from runout.dem._critical import step_coefficient
    from runout.dem.materials import tsuji_alpha

    integral, _ = quad(lambda x: 1.0 / math.sqrt(1.0 - x**2.5), 0.0, 1.0, limit=200)
    omega_tc = 2.0 * integral * math.sqrt(15.0 / 8.0)
    estar, alpha, m, rstar, delta = 5e8, tsuji_alpha(0.5), 0.01, 0.005, 1e-5
    w2 = 2.0 * estar * math.sqrt(rstar * delta) / m
    for steps in (4.0, 12.0, 30.0):
        k = step_coefficient(False, estar, 0.0, alpha, steps)
        dt = omega_tc / steps / math.sqrt(w2)
        assert dt**2 * k * math.sqrt(rstar * delta) / m == pytest.approx(1.0, rel=1e-6)
    zeta = alpha / math.sqrt(6.0)
    g = math.sqrt(1.0 + zeta**2) - zeta
    for steps in (0.0, 1.0):  # no limit; one below the stability limit's
        k = step_coefficient(False, estar, 0.0, alpha, steps)
        dt = 2.0 * g / math.sqrt(w2)
        assert dt**2 * k * math.sqrt(rstar * delta) / m == pytest.approx(1.0, rel=1e-12)


def test_hertz_impact_stops_at_the_resolution_limit_and_runs_inside_it():
    # 3 × the Rayleigh step at 0.01 m/s: stable (e = 1.0024 with the stability limit
    # alone, above) but about 4 steps per contact; the default 12 stops it. Inside the
    # limit derived for this impact (4.030 / (12 ω_max), ω_max at the exact deepest
    # overlap) it runs, its largest ω dt just below the limit
    from runout.bench.stability_hertz import hertz_limits

    sim = _hertz_impact(0.01, 3.0, steps_per_contact=12.0)
    assert sim.hertz_steps_per_contact == 12.0
    with pytest.raises(
        InstabilityError, match="resolution limit of hertz_steps_per_contact"
    ) as info:
        sim.step(4000)
    assert info.value.details["step_ratio"] > 1.0
    lim = hertz_limits(0.01)
    assert DEM_R == 0.01  # hertz_limits' sphere
    for fraction, ratio in ((0.98, 0.98), (1.03, None)):
        again = _hertz_impact(0.01, 1.0, steps_per_contact=12.0)
        again.dt = fraction * lim["dt_resolution"]
        if ratio is None:
            with pytest.raises(InstabilityError, match="resolution limit"):
                again.step(4000)
            continue
        again.step(4000)
        assert again.velocities[0, -1] / 0.01 == pytest.approx(1.0, abs=0.005)
        assert again.contact_step_ratio == pytest.approx(ratio, abs=0.01)


def test_hertz_steps_per_contact_is_validated():
    assert Simulation(dim=3).hertz_steps_per_contact == 12.0
    for bad in (-1.0, math.nan, math.inf, "12"):
        with pytest.raises(ValueError, match="hertz_steps_per_contact"):
            Simulation(dim=3, hertz_steps_per_contact=bad)


def test_contact_energy_limit_is_validated():
    with pytest.raises(ValueError, match="contact_energy_limit"):
        Simulation(dim=3, contact_energy_limit=-1.0)
    sim = Simulation(dim=3)
    assert sim.contact_energy_ratio == -math.inf
    assert sim.contact_energy_limit == 0.5
    with pytest.raises(ValueError, match="contact_energy_limit"):
        sim.contact_energy_limit = math.nan


def test_plane_wall_impact_step_check_names_wall():
    mat = LinearSpringDashpot(normal_stiffness=DEM_K, damping_ratio=0.1)
    sim = Simulation(dim=3, allow_unstable=True)
    sim.add_particles([[0.0, 0.0, DEM_R + 0.001]], DEM_R, density=DEM_RHO, material=mat)
    sim.add_wall(Plane(point=(1.0, 0, 0), normal=(-1, 0, 0)), material=mat)  # never touched
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.dt = 1.2 * sim.critical_time_step()
    with pytest.raises(InstabilityError, match="with wall 1") as info:
        sim.step(1000)
    assert info.value.details["wall"] == 1
