"""The depth-averaged (bed slope, rheology) stability map, coarse.

Tolerances: the mass ledger closes to 1e-9 of the release (the bench's tolerance); on a
plane the largest speed stays within 1.05 × the characteristic bound
``g sinθ t + 2 c₀``; the Coulomb (δ = 25°) and Chen (φ = 20°) releases on 10° come to
rest before the end time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.bench.stability_slopes import BEDS, RHEOLOGIES, T_END, slope_stability_map

CLASSES = {"stable", "detected-unstable", "silently-wrong"}


@pytest.fixture(scope="module")
def slope_map():
    return slope_stability_map(beds=("10°", "80°", "60°→flat"))


def test_beds_are_continuous_and_follow_their_angles():
    for bed in BEDS:
        x = np.linspace(0.0, bed.map_length, 2001)
        z = bed.elevation(x)
        assert np.all(np.diff(z) <= 0.0)
        drop = sum(length * math.sin(math.radians(a)) for a, length in bed.segments)
        assert -z[-1] == pytest.approx(drop, rel=1e-12)
        dzdx = -np.diff(z) / np.diff(x)
        mid = 0.5 * (x[1:] + x[:-1])
        angles = np.degrees(np.arctan(dzdx))
        inner = np.abs(angles - bed.slope(mid)) < 1e-6
        assert inner.mean() > 0.99  # all but the cells spanning a break


def test_every_status_is_a_class_and_the_defaults_finish(slope_map):
    assert len(slope_map) == 3 * len(RHEOLOGIES)
    assert {r["status"] for r in slope_map} <= CLASSES
    # the solver's defaults never blow up here
    assert not [r for r in slope_map if r["status"] == "detected-unstable"]
    for r in slope_map:
        assert r["mass_error"] <= 1e-9, r
        if r["plane"]:
            assert r["plane_ratio"] <= 1.05, r


def test_yield_criteria_stop_the_release(slope_map):
    for name in ("Coulomb", "Chen"):
        (row,) = [r for r in slope_map if r["rheology"] == name and r["bed"] == "10°"]
        assert row["status"] == "stable", row
        assert row["time_reached"] < T_END


@pytest.mark.xfail(
    strict=True,
    reason="measured (solver defaults, first order, 1 m cells along the bed): the release's "
    "rear is smeared upslope of where its material is, and the smeared material has the "
    "speed of the layer, which accelerates as a whole at g sinθ -- Frictionless 80°: "
    "7.72 m/s in the cell above the release, 1.99 x the bound there (free fall from "
    "z_r + 2 h0 cosθ, 3.88 m/s with the 5 %), and 1.3-1.7 x in the release's top cells "
    "while they still hold 0.28-0.39 m (exact: the rear edge runs 2c0 = 3.7 m/s slower "
    "than the layer; the scheme resolves that fan, of length ~6 h0/tanθ = 2.1 m, over "
    "two cells). It is all that is left silently wrong in the full map: 12 of 72 runs "
    "(Frictionless 7, Coulomb 4, Voellmy 1; second order 4 of 72). Not the time step: "
    "CFL 0.2 / 0.4 / 0.8 / 1.0 give 1.96 / 1.99 / 1.98 / 1.93 x. It converges with the "
    "cells: 80° Frictionless 1.99 / 1.50 / 1.15 / 1.03 x at 1 / 0.5 / 0.25 / 0.125 m "
    "cells (Coulomb 1.91 / 1.45 / 1.10 / 0.98 x); second order at 1 m: 1.18 x. Tried "
    "(80° Frictionless, 1 m): the exact Godunov flux at faces with a dry side, 1.90 x; "
    "limited slopes in the edge cells only (θ 1.5), 1.99 x, and with θ 2 on the depth, "
    "1.53 x; both, 1.50 x: the edge cell holds fan material at the fan's mean speed, "
    "about c0/2 below the layer's, where the edge itself runs 2c0 below it. On the "
    "four real-terrain sites (5 m cells, 1 m release) the same appears with Coulomb "
    "mu 0.45 in 1-8 cells per site at the release tops on 40-56° slopes, at most "
    "1.46 x the same bound from the highest release cell (avaGar), and nowhere with "
    "Voellmy. (The creep of viscous and yield films upslope above the reachable height, "
    "22 runs, was HLL's diffusion of depth on bed-parallel faces: fixed by no uphill "
    "mass flux against the face velocities where the surface runs with the bed.)",
)
def test_slope_silently_wrong_class_is_empty(slope_map):
    assert not [r for r in slope_map if r["status"] == "silently-wrong"]
