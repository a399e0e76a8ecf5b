"""Coarse stability maps: the stable region reaches the theoretical limits.

Tolerances: the depth-averaged Courant number is that of the first step (from the
resting column's wave speed); during the run the largest one reached is up to 15 %
higher (measured 1.066 at a nominal 1, order 1; 0.575 at 0.5, order 2). The DEM must be
stable at 0.98 of the analytic limit and unstable beyond 1.02 of it, and no DEM run may be
silently wrong: past the limit the sphere's wall contact is past its own critical step,
which the DEM's per-contact step check reports (``InstabilityError``, reason ``"contact
past its critical step"``) at the contact's first step. (Before that check, at 1.02 × the
critical step with damping ratios 0.3 and 0.6 the oscillation grew 17 to 20-fold over
2000 steps below the global energy-growth limit.)
"""

from __future__ import annotations

import pytest

from runout.bench.stability import dem_stability_map, depthavg_stability_map

CLASSES = {"stable", "detected-unstable", "silently-wrong"}


@pytest.fixture(scope="module")
def flow_map():
    return depthavg_stability_map(courants=(0.5, 0.9, 1.0, 1.25, 1.5, 2.0))


@pytest.fixture(scope="module")
def dem_map():
    return dem_stability_map(fractions=(0.5, 0.9, 0.98, 1.02, 1.5), zetas=(0.0, 0.1, 0.3, 0.6))


def test_depthavg_stable_up_to_the_courant_limit(flow_map):
    assert {r["status"] for r in flow_map} <= CLASSES
    for r in flow_map:
        if r["courant"] <= 1.0:  # the first-order limit, reached by both orders
            assert r["status"] == "stable", r
            assert r["courant_max"] < 1.2 * r["courant"]
    # far past it the solver stops the run itself
    assert all(r["status"] == "detected-unstable" for r in flow_map if r["courant"] >= 2.0)


def test_depthavg_silently_wrong_class_is_empty_up_to_125_percent_of_the_limit(flow_map):
    assert not [r for r in flow_map if r["status"] == "silently-wrong" and r["courant"] <= 1.25]


def test_depthavg_silently_wrong_class_is_empty(flow_map):
    assert not [r for r in flow_map if r["status"] == "silently-wrong"]


def test_dem_stable_just_below_the_analytic_limit(dem_map):
    assert {r["status"] for r in dem_map} <= CLASSES
    for r in dem_map:
        if r["dt_over_critical"] <= 0.98:
            assert r["status"] == "stable", r
        else:  # beyond the limit no run may pass as stable
            assert r["status"] != "stable", r
    assert all(r["status"] == "detected-unstable" for r in dem_map if r["dt_over_critical"] >= 1.5)


def test_dem_silently_wrong_class_is_empty(dem_map):
    assert not [r for r in dem_map if r["status"] == "silently-wrong"]
