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
    # 0.4-0.75 x the limit and the Rayleigh step: silently wrong before the resolution limit
    return hertz_stability_map(speeds=SPEEDS, fractions=(0.1, 0.25, 0.4, 0.5, 0.75, 1.5, 2.0, 3.0),
                               restitutions=(1.0, 0.5))  # fmt: skip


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


def test_every_status_is_a_class_and_the_stable_region_reaches_the_resolution_limit():
    """Just inside the solver's resolution limit every impact is stable, just outside it
    the run stops at the contact's first step past it, at every speed and restitution."""
    for e in (1.0, 0.5):
        for v in SPEEDS:
            lim = hertz_limits(v, e)
            edge = lim["dt_resolution"] / lim["dt_limit"]
            inside = classify_hertz_impact(v, 0.9 * edge, e)
            outside = classify_hertz_impact(v, 1.1 * edge, e)
            assert inside["status"] == "stable", inside
            assert outside["status"] == "detected-unstable", outside
            assert "contact past its critical step" in outside["note"]


def test_nothing_passes_as_stable_beyond_1_5_times_the_limit(hertz_map):
    assert {r["status"] for r in hertz_map} <= CLASSES
    beyond = [r for r in hertz_map if r["dt_over_limit"] >= 1.5 - 1e-9]
    assert beyond and all(r["status"] != "stable" for r in beyond)
    # past it the DEM stops the run itself: the contact's own step check (its tangent
    # stiffness at the current overlap) at the first step in contact
    assert all(r["status"] == "detected-unstable" for r in beyond)


def test_at_half_the_limit_the_run_stops_as_under_resolved(hertz_map):
    """At 0.5 x the stability limit (4-6 steps per contact) the elastic impact used to
    rebound at e = 1.0194 (+3.9 % of the impact energy) unnoticed; now it stops."""
    half = [r for r in hertz_map if r["dt_source"] == "limit" and r["dt_over_limit"] == 0.5]
    assert len(half) == 2 * len(SPEEDS)
    assert all(r["status"] == "detected-unstable" for r in half), half


def test_hertz_silently_wrong_class_is_empty(hertz_map):
    assert not [r for r in hertz_map if r["status"] == "silently-wrong"]
