"""The DEM Hertz stability map: the derived limit, the exact impact, and the classes.

Tolerances: the derived limit's ratio to the exact contact time is checked against
``1 / (I √(15/8))`` with ``I`` from quadrature to 1e-6 (relative); Hertz's rounded 2.87
against the exact ``2 I (15/16)^{2/5}`` to 0.1 %; the solver's contact time at 1 % of the
limit (about 200 steps per contact) against the exact one to 1e-3; the damped ODE's
restitution against Tsuji's nominal one to 1e-4.
"""

from __future__ import annotations

import math

import pytest
from scipy.integrate import quad

from runout.bench.stability_hertz import (
    HERTZ_LIMIT_FRACTION,
    classify_hertz_impact,
    hertz_limits,
    hertz_stability_map,
)

CLASSES = {"stable", "detected-unstable", "silently-wrong"}
SPEEDS = (0.01, 1.0, 30.0)


@pytest.fixture(scope="module")
def hertz_map():
    return hertz_stability_map(speeds=SPEEDS, fractions=(0.1, 0.25, 0.5, 1.5, 2.0, 3.0))


def test_the_limit_is_a_fixed_fraction_of_the_contact_time():
    integral, _ = quad(lambda x: 1.0 / math.sqrt(1.0 - x**2.5), 0.0, 1.0, limit=200)
    expected = 1.0 / (integral * math.sqrt(15.0 / 8.0))
    assert HERTZ_LIMIT_FRACTION == pytest.approx(expected, rel=1e-6)
    for v in (0.01, 0.3, 30.0):
        lim = hertz_limits(v)
        assert lim["dt_limit"] / lim["contact_time"] == pytest.approx(expected, rel=1e-6)
        # Hertz's 2.87 is 2 I (15/16)^{2/5} = 2.8683 rounded
        assert lim["contact_time_hertz"] / lim["contact_time"] == pytest.approx(1.0, abs=1e-3)


def test_the_solver_measures_the_exact_contact_time_and_restitution():
    for v in (0.01, 30.0):
        row = classify_hertz_impact(v, 0.01)
        assert row["status"] == "stable"
        assert row["contact_time_ratio"] == pytest.approx(1.0, abs=1e-3)
        assert row["rebound"] == pytest.approx(1.0, abs=1e-3)
    damped = hertz_limits(1.0, 0.5)
    assert damped["restitution_exact"] == pytest.approx(0.5, abs=1e-4)
    assert damped["zeta"] > 0.0
    assert damped["dt_limit"] < hertz_limits(1.0)["dt_limit"]


def test_every_status_is_a_class_and_the_stable_region_reaches_a_quarter_of_the_limit(hertz_map):
    assert {r["status"] for r in hertz_map} <= CLASSES
    for v in SPEEDS:
        mine = [r for r in hertz_map if r["speed"] == v and r["dt_source"] == "limit"]
        assert all(r["status"] == "stable" for r in mine if r["dt_over_limit"] <= 0.25), mine


def test_nothing_passes_as_stable_beyond_1_5_times_the_limit(hertz_map):
    beyond = [r for r in hertz_map if r["dt_over_limit"] >= 1.5 - 1e-9]
    assert beyond and all(r["status"] != "stable" for r in beyond)
    # past it the DEM stops the run itself: the contact's own step check (its tangent
    # stiffness at the current overlap) at the first step in contact
    assert all(r["status"] == "detected-unstable" for r in beyond)


@pytest.mark.xfail(
    strict=True,
    reason="measured: at 0.5 x the derived limit (dt = 0.248 t_c, 4 steps per contact) the "
    "elastic impact rebounds at e = 1.0194 at every speed (0.01, 1, 30 m/s): 3.9 % of the "
    "impact energy created, above the 2 % allowed (e <= 1.01)",
)
def test_stable_at_half_the_limit(hertz_map):
    half = [r for r in hertz_map if r["dt_source"] == "limit" and r["dt_over_limit"] == 0.5]
    assert half and all(r["status"] == "stable" for r in half)


@pytest.mark.xfail(
    strict=True,
    reason="measured: with the DEM's per-contact checks every run from 0.9 x the derived "
    "limit on stops (0.9 x: 'contact created energy' at step 3; 1.1 x and beyond: 'contact "
    "past its critical step' at step 2); left silently wrong are the elastic impacts with 3 "
    "to 5 steps per contact: 0.5 x the limit (e = 1.019, +3.9 % of the impact energy, at "
    "every speed) and the solver's own critical (Rayleigh) step at 1 m/s (0.407 x, e = "
    "1.014) and 10 m/s (0.646 x, e = 1.033): the leapfrog's error, above the map's 2 % "
    "but far below the audit's 50 % of the contact's reference energy (correct runs reach "
    "0.135 of it)",
)
def test_hertz_silently_wrong_class_is_empty(hertz_map):
    assert not [r for r in hertz_map if r["status"] == "silently-wrong"]
