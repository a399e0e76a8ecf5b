"""Impact on a wall (issue 14): the reflected jump's momentum balance, and a coupled
stream against a DEM wall measured against it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from runout.coupling.analytic import jump_depth_ratio, reflected_jump

from .scenes import DRY_BULK, measure_impact, wall_channel

G = 9.81


@pytest.mark.parametrize("froude", [0.5, 1.0, 2.0, 4.0])
@pytest.mark.parametrize(("slope", "k"), [(0.0, 1.0), (20.0, 0.6)])
def test_reflected_jump_solves_mass_and_momentum(froude, slope, k):
    """The closed form against the two balances solved by root finding."""
    h = 0.8
    g_n = G * math.cos(math.radians(slope))
    u = froude * math.sqrt(g_n * h)

    def balances(v):
        h2, c = v
        return [h * (u + c) - h2 * c, 0.5 * k * g_n * (h2**2 - h**2) - h * (u + c) * u]

    guess = h * (1.0 + math.sqrt(2.0 / k) * froude)  # the deep bore's h₂ ≈ √(2/K) Fr h
    h2, c = fsolve(balances, [guess, h * u / (guess - h)], xtol=1e-13)
    assert h2 > h and c > 0.0
    jump = reflected_jump(h, u, slope=slope, earth_pressure=k, density=DRY_BULK)
    assert jump.h2 == pytest.approx(h2, rel=1e-10)
    assert jump.c == pytest.approx(c, rel=1e-10)
    # the deposit's thrust is the momentum arriving plus the incoming thrust
    arriving = DRY_BULK * (h * u * (u + c) + 0.5 * k * g_n * h**2)
    assert jump.force_per_width == pytest.approx(arriving, rel=1e-10)
    assert jump.alpha == pytest.approx(jump.force_per_width / (DRY_BULK * u**2 * h), rel=1e-12)


def test_alpha_falls_with_froude_inside_the_debris_flow_band():
    """α = K r² / (2 Fr²) from 4.8 at Fr = 0.5 to 1.5 at Fr = 2 (K = 1): the band of
    1.5–5 reported for debris flows (Hübl et al. 2009, Kwan 2012); 1 as Fr → ∞."""
    froude = np.array([0.5, 1.0, 1.5, 2.0, 3.0, 100.0])
    alpha = np.array([reflected_jump(1.0, f * math.sqrt(G)).alpha for f in froude])
    assert np.all(np.diff(alpha) < 0.0)
    assert alpha[0] == pytest.approx(4.81, abs=0.01) and alpha[3] == pytest.approx(1.53, abs=0.01)
    assert 1.0 < alpha[-1] < 1.02
    assert jump_depth_ratio(1e-6) == pytest.approx(1.0, abs=1e-5)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="positive thickness"):
        reflected_jump(0.0, 1.0)
    with pytest.raises(ValueError, match="slope"):
        reflected_jump(1.0, 1.0, slope=90.0)
    with pytest.raises(ValueError, match="earth_pressure"):
        jump_depth_ratio(1.0, 0.0)


@pytest.fixture(scope="module")
def impact():
    """A stream at Fr ≈ 2.15 against a DEM wall 21 m into the zone (0.4 m grains, the
    zone's default contact law). The stream is 2.5 grains deep, below the five the README
    recommends: it checks the force at a test's cost, not the bore (in the benchmark a
    stream 2.5 grains deep slowed as one pack, its force 1.08 of the balance; 4.9 deep it
    formed the jump's bore, 0.90)."""
    coupled, width = wall_channel(14.0, 1.5, wall_x=50.0, grain_diameter=0.4)
    return coupled, measure_impact(coupled, 10.5, width), width


def test_wall_force_after_the_jump_is_the_momentum_balance(impact):
    """The wall's mean force over the steady window against ``reflected_jump`` (K = 1)
    for the stream measured on the level bed upstream of the disturbance: within
    0.8–1.25 (seen: 0.990 at Fr 2.12, h 0.99 m, u 6.62 m/s, 204.1 kN against 206.2)."""
    coupled, m, width = impact
    assert 1.8 < m["froude"] < 2.5
    jump = reflected_jump(m["h"], m["u"], earth_pressure=1.0, density=DRY_BULK)
    ratio = m["force"] / (jump.force_per_width * width)
    assert 0.8 <= ratio <= 1.25, (ratio, m["window"])
    # α = F / (ρ u² h w): the prediction is 1.49 here (seen: 1.47)
    assert 1.2 <= m["alpha"] <= 1.9
    assert abs(m["imbalance"]) <= 1e-9 * coupled.mass_balance()["inflow"]


def test_slower_stream_against_the_wall_is_the_momentum_balance():
    """As above for a slower stream (16 m³/s on a level bed, Coulomb 1°): within 0.8–1.25
    (seen: 0.895 at Fr 1.43, h 1.24 m, u 4.98 m/s, 159.1 kN against 177.8; before the
    inlet's thrust reached the grains, 0.74: the continuum's deposit stood against the
    pile and pushed on nothing)."""
    coupled, width = wall_channel(16.0, 0.0, wall_x=50.0, grain_diameter=0.4, friction_angle=1.0)
    m = measure_impact(coupled, 10.0, width)
    assert m["froude"] < 1.6
    jump = reflected_jump(m["h"], m["u"], earth_pressure=1.0, density=DRY_BULK)
    assert 0.8 <= m["force"] / (jump.force_per_width * width) <= 1.25
    # inside the band reported for debris flows, 1.5–5 (predicted 1.82, seen 1.63)
    assert 1.5 <= m["alpha"] <= 5.0


def test_default_stiffness_is_made_for_the_stream_behind_the_front():
    """The zone wakes on the front's tip, which carries no velocity: the default
    stiffness is made for the fastest continuum anywhere then (5.8 m/s here; it was the
    floor, 5 m/s, when the zone and its margin, which held 0 m/s, were looked at)."""
    coupled, _ = wall_channel(14.0, 1.5, wall_x=50.0, grain_diameter=0.4)
    zone = coupled.zones[0]
    speeds = []
    coupled.run_until(2.5, output_interval=0.05, callback=lambda m: speeds.append(
        zone.arriving_speed()) if not zone.awake else None, stop_at_rest=False)  # fmt: skip
    assert zone.awake and zone.material is not None
    mass = zone.grain_density * math.pi / 6.0 * 0.4**3
    # the speed the stiffness holds: k_n = m (v / 0.1 r)²
    v = 0.02 * math.sqrt(zone.material.normal_stiffness / mass)
    assert v > 5.5 and v >= max(speeds)
