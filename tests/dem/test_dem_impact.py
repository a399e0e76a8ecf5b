"""Normal impacts: restitution and contact duration against the analytic values (1 %).

Linear spring–dashpot: ``e = exp(−π ζ / √(1 − ζ²))``, ``t_c = π / (ω_n √(1 − ζ²))`` with
``ω_n = √(k/m*)``, ``m* = m`` on a wall and ``m/2`` for two equal spheres.
Hertz: elastic contact time ``2 δ_max/v0 ∫₀¹ (1 − x^{5/2})^{-1/2} dx`` ≈
``2.87 (m*²/(R* E*² v0))^{1/5}``; with Tsuji damping the nominal restitution (which
LAMMPS 2021's polynomial misses: 0.616 for 0.5).
The dashpot uses the half-step velocity (as in velocity-Verlet codes), an O(dt) error in
``e``: the impacts run at dt = critical/500, where it is below 0.2 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.dem import (
    HertzMindlin,
    LinearSpringDashpot,
    restitution_from_damping_ratio,
    tsuji_alpha,
    tsuji_restitution,
)
from tests.dem.dem_helpers import (
    hertz_contact_time,
    linear_contact_time,
    pair_overlap,
    run_impact,
    sphere_on_wall,
    two_spheres,
    wall_overlap,
)

TOL = 0.01
K = 1e4
DTF = 0.002


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2, 0.4, 0.7])
@pytest.mark.parametrize("kind", ["wall", "pair"])
def test_linear_normal_impact(zeta, kind):
    mat = LinearSpringDashpot(normal_stiffness=K, damping_ratio=zeta, friction=0.0)
    if kind == "wall":
        sim = sphere_on_wall(mat, v0=1.0, dt_fraction=DTF)
        tc, _ = run_impact(sim, wall_overlap, chunk=5)
        e = sim.velocities[0, -1] / 1.0
        meff = sim.masses[0]
    else:
        sim = two_spheres(mat, v0=1.0, dt_fraction=DTF)
        tc, _ = run_impact(sim, pair_overlap, chunk=5)
        e = sim.velocities[1, 0] - sim.velocities[0, 0]
        meff = 0.5 * sim.masses[0]
    e_exact = restitution_from_damping_ratio(zeta)
    tc_exact = linear_contact_time(K, meff, zeta)
    assert e == pytest.approx(e_exact, rel=TOL)
    assert tc == pytest.approx(tc_exact, rel=TOL)


def test_restitution_formula_round_trip():
    for e in (0.1, 0.5, 0.9):
        z = LinearSpringDashpot.from_restitution(K, e).damping_ratio
        assert restitution_from_damping_ratio(z) == pytest.approx(e, rel=1e-12)


# glass-like spheres, E = 4.8e10 Pa, ν = 0.2, ρ = 2800, R = 0.01 m, v0 = 1 and 10 m/s
GLASS = dict(youngs_modulus=4.8e10, poisson_ratio=0.2, friction=0.0)


@pytest.mark.parametrize("v0", [1.0, 10.0])
@pytest.mark.parametrize("kind", ["wall", "pair"])
def test_hertz_elastic_impact(kind, v0):
    mat = HertzMindlin(restitution=1.0, **GLASS)
    rigid = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.2, restitution=1.0, friction=0.0)
    estar_pp = GLASS["youngs_modulus"] / (2.0 * (1.0 - 0.2**2))
    estar_w = GLASS["youngs_modulus"] / (1.0 - 0.2**2)
    r = 0.01
    if kind == "wall":
        sim = sphere_on_wall(
            mat, v0=v0, radius=r, density=2800.0, dt_fraction=0.01, wall_material=rigid
        )
        sim.dt = hertz_contact_time(sim.masses[0], r, estar_w, v0) / 1000
        tc, _ = run_impact(sim, wall_overlap, chunk=5)
        e = sim.velocities[0, -1] / v0
        exact = hertz_contact_time(sim.masses[0], r, estar_w, v0)
        approx = 2.87 * (sim.masses[0] ** 2 / (r * estar_w**2 * v0)) ** 0.2
    else:
        sim = two_spheres(mat, v0=v0, radius=r, density=2800.0)
        meff = 0.5 * sim.masses[0]
        sim.dt = hertz_contact_time(meff, r / 2, estar_pp, v0) / 1000
        tc, _ = run_impact(sim, pair_overlap, chunk=5)
        e = (sim.velocities[1, 0] - sim.velocities[0, 0]) / v0
        exact = hertz_contact_time(meff, r / 2, estar_pp, v0)
        approx = 2.87 * (meff**2 / (r / 2 * estar_pp**2 * v0)) ** 0.2
    assert exact == pytest.approx(approx, rel=2e-3)  # the 2.87 constant
    assert tc == pytest.approx(exact, rel=TOL)
    assert e == pytest.approx(1.0, rel=TOL)


@pytest.mark.parametrize("e_nom", [0.3, 0.5, 0.8, 0.95])
def test_hertz_damped_restitution(e_nom):
    mat = HertzMindlin(restitution=e_nom, **GLASS)
    rigid = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.2, restitution=e_nom, friction=0.0)
    r = 0.01
    v0 = 2.0
    sim = sphere_on_wall(mat, v0=v0, radius=r, density=2800.0, wall_material=rigid)
    estar_w = GLASS["youngs_modulus"] / (1.0 - 0.2**2)
    sim.dt = hertz_contact_time(sim.masses[0], r, estar_w, v0) / 1000
    run_impact(sim, wall_overlap, chunk=5)
    assert sim.velocities[0, -1] / v0 == pytest.approx(e_nom, rel=TOL)


def test_tsuji_alpha_inverts_and_lammps_polynomial_is_off():
    # our α(e) reproduces e exactly; Tsuji's polynomial fit (LAMMPS 2021) gives 0.616 at 0.5
    for e in (0.2, 0.5, 0.9):
        assert tsuji_restitution(tsuji_alpha(e)) == pytest.approx(e, abs=1e-9)
    e = 0.5
    poly = 1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4
    poly += -18.022 * e**5 + 4.8218 * e**6
    # LAMMPS lets the dashpot pull at the end of the contact: reproduce its 0.616
    assert tsuji_restitution(poly, clamp=False) == pytest.approx(0.616, abs=2e-3)
    assert abs(tsuji_restitution(poly) - 0.5) > 0.1


@pytest.mark.parametrize("v0", [0.5, 5.0])
def test_hertz_restitution_independent_of_speed(v0):
    mat = HertzMindlin(restitution=0.6, **GLASS)
    sim = two_spheres(mat, v0=v0, radius=0.01, density=2800.0)
    estar = GLASS["youngs_modulus"] / (2.0 * (1.0 - 0.2**2))
    sim.dt = hertz_contact_time(0.5 * sim.masses[0], 0.005, estar, v0) / 1000
    run_impact(sim, pair_overlap, chunk=5)
    e = (sim.velocities[1, 0] - sim.velocities[0, 0]) / v0
    assert e == pytest.approx(0.6, rel=TOL)
    assert math.isfinite(e) and np.all(np.isfinite(sim.positions))


@pytest.mark.parametrize(
    "mat",
    [
        LinearSpringDashpot(normal_stiffness=K, damping_ratio=0.3, friction=0.3),
        HertzMindlin(
            restitution=0.7, friction=0.3, **{k: v for k, v in GLASS.items() if k != "friction"}
        ),
    ],
    ids=["linear", "hertz"],
)
@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_disks_in_2d_reproduce_sphere_impacts(mat, angle):
    """Disks (sphere mass and inertia) in the x–z plane give the 3-D results exactly."""
    out = {}
    for dim in (3, 2):
        sim = sphere_on_wall(mat, dim=dim, v0=1.0, dt_fraction=0.002, angle_deg=angle)
        tc, n = run_impact(sim, wall_overlap, chunk=5)
        spin = sim.spins[0, 1] if dim == 3 else -sim.spins[0]
        out[dim] = (tc, n, sim.velocities[0, 0], sim.velocities[0, -1], spin)
    for a, b in zip(out[3], out[2], strict=True):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-14)
