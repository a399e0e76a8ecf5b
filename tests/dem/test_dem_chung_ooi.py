"""The Chung & Ooi (2011) impact benchmarks, against exact solutions (1 %).

Chung, Y. C. & Ooi, J. Y. (2011) Benchmark tests for verifying discrete element modelling
codes at particle impact level, Granular Matter 13, 643–656. Their tests 1–3 are normal
impacts (elastic sphere–sphere; sphere–rigid plane; with damping, several restitution
coefficients), tests 4–5 oblique impacts of a sphere on a rigid plane over a range of
incident angles (rebound tangential velocity and spin).

Exact references used here:

* elastic Hertz impact: ``δ_max = (15 m* v²/(16 E* √R*))^{2/5}``, ``F_max = (4/3) E* √R*
  δ_max^{3/2}``, ``t_c = 2 δ_max/v ∫₀¹ (1 − x^{5/2})^{-1/2} dx``, ``e = 1``;
* oblique impact, linear springs with ``k_t/k_n = 2/7`` and no damping: the tangential and
  normal periods of a solid sphere coincide and ``F_t/F_n`` is constant while sticking, so
  the contact either sticks throughout (``v_t0 ≤ (7/2) μ v_n0``: the contact-point velocity
  reverses, ``v_t = (3/7) v_t0``, ``ω R = (10/7) v_t0``) or slides throughout
  (``v_t = v_t0 − 2 μ v_n0``, ``ω R = 5 μ v_n0``) — an exact piecewise curve;
* oblique Hertz–Mindlin impacts at angles of gross sliding: impulse ratio μ exactly,
  ``v_t = v_t0 − μ (1 + e) v_n0``, ``ω R = (5/2) μ (1 + e) v_n0``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.dem import HertzMindlin, LinearSpringDashpot
from tests.dem.dem_helpers import (
    hertz_contact_time,
    pair_overlap,
    run_impact,
    sphere_on_wall,
    two_spheres,
    wall_overlap,
)

TOL = 0.01

# alumina sphere (C&O tests 3–5): R = 2.5 mm, E = 3.8e11 Pa, ν = 0.23, ρ = 4000 kg/m³,
# μ = 0.092, speed 3.9 m/s; the plane is rigid.
ALUMINA = dict(youngs_modulus=3.8e11, poisson_ratio=0.23)
RIGID = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.23, restitution=1.0, friction=0.092)


@pytest.mark.parametrize(
    "E,nu,rho,radius,v0",
    [
        (4.8e10, 0.20, 2800.0, 0.010, 10.0),  # glass-like
        (2.0e10, 0.25, 2500.0, 0.010, 10.0),  # limestone-like
    ],
)
def test_co1_elastic_sphere_sphere(E, nu, rho, radius, v0):
    mat = HertzMindlin(youngs_modulus=E, poisson_ratio=nu, restitution=1.0, friction=0.0)
    sim = two_spheres(mat, v0=v0, radius=radius, density=rho)
    meff = 0.5 * sim.masses[0]
    rstar = 0.5 * radius
    estar = E / (2.0 * (1.0 - nu * nu))
    tc_exact = hertz_contact_time(meff, rstar, estar, v0)
    sim.dt = tc_exact / 1000.0
    dmax = 0.0
    fmax = 0.0
    t_in = None
    while True:
        sim.step(2)
        d = pair_overlap(sim)
        dmax = max(dmax, d)
        if d > 0:
            fmax = max(fmax, 4.0 / 3.0 * estar * math.sqrt(rstar) * d**1.5)
            t_in = t_in or sim.time
        elif t_in is not None:
            break
    d_exact = (15.0 * meff * v0**2 / (16.0 * estar * math.sqrt(rstar))) ** 0.4
    f_exact = 4.0 / 3.0 * estar * math.sqrt(rstar) * d_exact**1.5
    assert dmax == pytest.approx(d_exact, rel=TOL)
    assert fmax == pytest.approx(f_exact, rel=TOL)
    assert (sim.velocities[1, 0] - sim.velocities[0, 0]) / v0 == pytest.approx(1.0, rel=TOL)


@pytest.mark.parametrize(
    "E,nu,rho",
    [(7.0e10, 0.33, 2699.0), (4.0e10, 0.35, 1800.0)],  # Al alloy, Mg alloy (C&O test 2)
)
def test_co2_elastic_sphere_rigid_plane(E, nu, rho):
    radius, v0 = 0.1, 0.2
    mat = HertzMindlin(youngs_modulus=E, poisson_ratio=nu, restitution=1.0, friction=0.0)
    rigid = HertzMindlin(youngs_modulus=1e30, poisson_ratio=nu, restitution=1.0, friction=0.0)
    sim = sphere_on_wall(mat, v0=v0, radius=radius, density=rho, wall_material=rigid)
    estar = E / (1.0 - nu * nu)
    tc_exact = hertz_contact_time(sim.masses[0], radius, estar, v0)
    sim.dt = tc_exact / 1000.0
    tc, _ = run_impact(sim, wall_overlap, chunk=2)
    assert tc == pytest.approx(tc_exact, rel=TOL)
    assert sim.velocities[0, -1] / v0 == pytest.approx(1.0, rel=TOL)


@pytest.mark.parametrize("e_nom", [0.2, 0.4, 0.6, 0.8, 1.0])
def test_co3_damped_normal_impact(e_nom):
    mat = HertzMindlin(restitution=e_nom, friction=0.092, **ALUMINA)
    wall = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.23, restitution=e_nom, friction=0.0)
    r, v0 = 0.0025, 3.9
    sim = sphere_on_wall(mat, v0=v0, radius=r, density=4000.0, wall_material=wall)
    estar = ALUMINA["youngs_modulus"] / (1 - 0.23**2)
    sim.dt = hertz_contact_time(sim.masses[0], r, estar, v0) / 1000.0
    run_impact(sim, wall_overlap, chunk=5)
    assert sim.velocities[0, -1] / v0 == pytest.approx(e_nom, rel=TOL)


def _oblique_linear_exact(angle, mu, v0, radius):
    vn = v0 * math.cos(math.radians(angle))
    vt = v0 * math.sin(math.radians(angle))
    if vt <= 3.5 * mu * vn:
        return 3.0 / 7.0 * vt, 10.0 / 7.0 * vt / radius
    return vt - 2.0 * mu * vn, 5.0 * mu * vn / radius


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("angle", [2.0, 5.0, 10.0, 15.0, 25.0, 35.0, 50.0, 65.0, 80.0])
def test_co4_oblique_linear_exact_curve(angle, dim):
    mu, v0, r = 0.092, 3.9, 0.0025
    mat = LinearSpringDashpot(normal_stiffness=1e6, damping_ratio=0.0, friction=mu)
    sim = sphere_on_wall(
        mat, dim=dim, v0=v0, radius=r, density=4000.0, dt_fraction=0.002, angle_deg=angle
    )
    run_impact(sim, wall_overlap, chunk=5)
    vt_exact, w_exact = _oblique_linear_exact(angle, mu, v0, r)
    vt0 = v0 * math.sin(math.radians(angle))
    spin = sim.spins[0, 1] if dim == 3 else -sim.spins[0]
    assert abs(sim.velocities[0, 0] - vt_exact) <= TOL * vt0
    assert abs(spin * r - w_exact * r) <= TOL * vt0
    assert sim.velocities[0, -1] == pytest.approx(v0 * math.cos(math.radians(angle)), rel=TOL)


@pytest.mark.parametrize("angle", [45.0, 60.0, 75.0, 85.0])
@pytest.mark.parametrize("e_nom", [1.0, 0.5])
def test_co5_oblique_hertz_mindlin_sliding(angle, e_nom):
    mu, v0, r = 0.092, 3.9, 0.0025
    mat = HertzMindlin(restitution=e_nom, friction=mu, **ALUMINA)
    wall = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.23, restitution=e_nom, friction=mu)
    sim = sphere_on_wall(mat, v0=v0, radius=r, density=4000.0, wall_material=wall, angle_deg=angle)
    estar = ALUMINA["youngs_modulus"] / (1 - 0.23**2)
    vn0 = v0 * math.cos(math.radians(angle))
    vt0 = v0 * math.sin(math.radians(angle))
    sim.dt = hertz_contact_time(sim.masses[0], r, estar, vn0) / 1000.0
    run_impact(sim, wall_overlap, chunk=5)
    jt = mu * (1.0 + e_nom) * vn0
    assert abs(sim.velocities[0, 0] - (vt0 - jt)) <= TOL * vt0
    assert abs(sim.spins[0, 1] * r - 2.5 * jt) <= TOL * 2.5 * jt
    assert sim.velocities[0, 2] == pytest.approx(e_nom * vn0, rel=TOL)
    assert np.all(np.isfinite(sim.positions))
