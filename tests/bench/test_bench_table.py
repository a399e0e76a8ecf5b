"""The bench table: columns, statuses, convergence of the Ritter ladder, classification."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from runout.bench import run_bench
from runout.bench.cases import linear_impact_trial, radial_dam_break_trial, ritter_trial
from runout.bench.run import COLUMNS, STATUSES, run_trial


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    ds = run_bench(quick=True, directory=out, repeat=1, charts=False, stability=False)
    return ds, out


def test_quick_table_has_the_columns_statuses_and_attributes(quick):
    ds, out = quick
    assert set(COLUMNS) <= set(ds.data_vars)
    assert ds["row"].size > 20
    runout = ds.where(ds["code"] == "runout", drop=True)
    assert set(runout["status"].values) == {"stable"}  # the quick ladder is all stable
    assert set(ds["status"].values) <= {*STATUSES, "absent"}
    assert set(ds["case"].values) >= {"ritter", "uniform-voellmy", "lake-at-rest",
                                      "impact-linear-wall"}  # fmt: skip
    for key in ("machine", "numba_threads", "numpy", "numba", "first_call_s_depthavg"):
        assert key in ds.attrs
    # the same table on disk, as netCDF and as CSV
    back = xr.open_dataset(out / "bench.nc")
    np.testing.assert_array_equal(back["status"].values, ds["status"].values)
    lines = [ln for ln in (out / "bench.csv").read_text().splitlines() if not ln.startswith("#")]
    assert len(lines) == ds["row"].size + 1
    assert lines[0].split(",")[:4] == ["row", "method", "code", "case"]
    # updates are cells × steps
    rit = ds.where((ds["case"] == "ritter") & (ds["code"] == "runout"), drop=True)
    np.testing.assert_array_equal(rit["updates"].values, rit["resolution"] * rit["steps"])
    assert np.all(rit["peak_memory_bytes"] > 0)


@pytest.mark.parametrize(("order", "low", "high", "finest"), [(1, 0.5, 1.0, 0.015),
                                                             (2, 0.9, 1.3, 0.004)])  # fmt: skip
def test_ritter_errors_fall_at_the_observed_order(quick, order, low, high, finest):
    """L1 of thickness at n = 50, 100, 200: observed order log2(e_n / e_2n) in bounds.

    Measured (this machine): order 1 about 0.54 and 0.62, order 2 about 1.03 and 1.09; a
    dam break's discontinuous front keeps both below their design orders.
    """
    ds, _ = quick
    sel = ds.where((ds["case"] == "ritter") & (ds["code"] == "runout")
                   & (ds["order"] == order), drop=True)  # fmt: skip
    e = sel["l1_thickness"].values[np.argsort(sel["resolution"].values)]
    observed = np.log2(e[:-1] / e[1:])
    assert np.all((observed > low) & (observed < high)), observed
    assert e[-1] < finest
    assert np.all(np.isfinite(sel["front_position_error"].values))


def test_dem_impact_errors_against_the_analytic_values(quick):
    ds, _ = quick
    sel = ds.where((ds["case"] == "impact-linear-wall") & (ds["code"] == "runout"), drop=True)
    f = sel["dt_over_critical"].values
    assert np.all(np.diff(np.sort(f)) > 0) and f.min() <= 0.011
    finest = np.argmin(f)
    assert sel["restitution_error"].values[finest] < 0.002
    assert sel["contact_time_error"].values[finest] < 0.01
    # the error grows with the step (an O(dt) dashpot on the half-step velocity)
    order = np.argsort(f)
    assert sel["restitution_error"].values[order][-1] > sel["restitution_error"].values[finest]


def test_lake_stays_at_rest_and_voellmy_layer_follows_its_ode(quick):
    ds, _ = quick
    lake = ds.where(ds["case"] == "lake-at-rest", drop=True)
    assert np.all(lake["max_speed"] < 1e-12)
    layer = ds.where(ds["case"] == "uniform-voellmy", drop=True)
    assert np.all(layer["speed_error"] < 0.01)


def test_forced_unstable_runs_are_detected_not_silently_wrong():
    # DEM: a linear impact at 2.5 × the critical step
    row = run_trial(linear_impact_trial(2.5, zeta=0.0), repeat=1)
    assert row["status"] == "detected-unstable", row["note"]
    assert math.isnan(row["restitution_error"])
    # depth-averaged: the 2-D dam break at twice the Courant limit
    row = run_trial(radial_dam_break_trial(2, 2.0), repeat=1)
    assert row["status"] == "detected-unstable", row["note"]
    assert "became unstable" in row["note"]


def test_a_blow_up_the_solver_misses_is_classified_silently_wrong():
    """Ritter in a one-cell-wide channel at a forced Courant number 4 (from 2 √(g h0)/dx):
    the solver finishes without an error, but the total energy grows (measured: +13 %
    at order 1, +16 % at order 2). The bench must call that silently wrong."""
    dx = 20.0 / 50
    for order in (1, 2):
        row = run_trial(ritter_trial(50, order, fixed_dt=4.0 * dx / (2.0 * math.sqrt(9.81))), 1)
        assert row["status"] == "silently-wrong"
        assert "energy grew" in row["note"]


def test_an_impact_two_steps_long_is_detected():
    """At 0.9 × the critical step (stable by the oscillator's limit) the contact lasts one
    step and the sphere would rebound faster than it came (e = 1.77, exact 0.53; the bench
    called it silently wrong): the DEM's per-contact energy audit now stops the run when
    the contact opens (measured: its normal force did 2.1 × the incoming kinetic energy of
    work, 0.98 × its reference energy, the elastic energy of its one step)."""
    row = run_trial(linear_impact_trial(0.9), repeat=1)
    assert row["status"] == "detected-unstable"
    assert "contact created energy" in row["note"]
    assert row["steps"] <= 6
