"""Hazard maps of a hand-made ensemble equal the hand-computed fractions."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from runout.hazard.maps import (
    SWISS_DEBRIS_FLOW,
    IntensityTable,
    class_with_probability,
    exceedance,
    intensity,
    quantiles,
    zoning,
)

NAN = np.nan
# three successful scenarios and one failed on a 2 x 3 grid; the cell (0, 2) is off the
# terrain. The failed scenario has huge values, which must never count.
PRESSURE = np.array(
    [
        [[5e3, 20e3, 0.0], [10e3, 0.0, 30e3]],
        [[15e3, 10e3, 0.0], [10.1e3, 0.0, 30e3]],
        [[25e3, 5e3, 0.0], [9e3, 0.0, 30e3]],
        [[1e9, 1e9, 1e9], [1e9, 1e9, 1e9]],  # failed
    ]
)
THICKNESS = np.array(
    [
        [[2.0, 0.05, 0.0], [0.5, 0.0, 1.5]],
        [[1.5, 0.2, 0.0], [1.0, 0.0, 1.5]],
        [[0.0, 0.3, 0.0], [2.0, 0.0, 1.5]],
        [[9.0, 9.0, 9.0], [9.0, 9.0, 9.0]],
    ]
)
SPEED = np.array(
    [
        [[2.0, 1.0, 0.0], [3.0, 0.0, 0.5]],
        [[2.0, 1.0, 0.0], [3.0, 0.0, 2.0]],
        [[0.0, 1.0, 0.0], [3.0, 0.0, 2.0]],
        [[9.0, 9.0, 9.0], [9.0, 9.0, 9.0]],
    ]
)
ARRIVAL = np.array(
    [
        [[1.0, 2.0, NAN], [3.0, NAN, 5.0]],
        [[2.0, 4.0, NAN], [NAN, NAN, 6.0]],
        [[3.0, NAN, NAN], [NAN, NAN, 7.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    ]
)


@pytest.fixture
def ds():
    z = np.array([[100.0, 90.0, NAN], [80.0, 70.0, 60.0]])
    names = ["a", "b", "c", "f"]
    return xr.Dataset(
        {
            "flow__pressure_max": (("scenario", "y", "x"), PRESSURE, {"units": "Pa"}),
            "flow__thickness_max": (("scenario", "y", "x"), THICKNESS, {"units": "m"}),
            "flow__speed_max": (("scenario", "y", "x"), SPEED, {"units": "m s-1"}),
            "flow__arrival_time": (("scenario", "y", "x"), ARRIVAL, {"units": "s"}),
            "topographic__elevation": (("y", "x"), z),
            "status": ("scenario", ["complete", "complete", "complete", "failed"]),
            "return_period": ("scenario", [30.0, 30.0, 100.0, 300.0]),
        },
        coords={"scenario": names, "y": [0.0, 5.0], "x": [0.0, 5.0, 10.0]},
    )


def test_exceedance_equals_hand_computed_fractions(ds):
    p = exceedance(ds, "flow__pressure_max", 10e3)
    # strictly greater: 10e3 itself does not exceed 10e3
    expected = np.array([[2 / 3, 1 / 3, NAN], [1 / 3, 0.0, 1.0]])
    np.testing.assert_allclose(p.values, expected, rtol=0, atol=1e-15)
    assert p.attrs["scenarios"] == 3
    assert p.attrs["scenarios_failed"] == 1
    assert p.attrs["comparison"] == ">"


def test_failed_scenarios_left_out_of_the_dataset_are_counted(ds):
    kept = ds.isel(scenario=[0, 1, 2]).assign_attrs(scenarios_failed=2)
    p = exceedance(kept, "flow__pressure_max", 10e3)
    np.testing.assert_allclose(p.values[0, 0], 2 / 3)
    assert p.attrs["scenarios_failed"] == 2


def test_weighted_exceedance(ds):
    p = exceedance(ds, "flow__pressure_max", 10e3, weights={"a": 1.0, "b": 2.0, "c": 1.0})
    np.testing.assert_allclose(p.values[0, 0], (2.0 + 1.0) / 4.0)
    np.testing.assert_allclose(p.values[1, 0], 2.0 / 4.0)
    with pytest.raises(ValueError, match="no weight"):
        exceedance(ds, "flow__pressure_max", 10e3, weights={"a": 1.0})


def test_quantiles_and_never_reached_is_infinite(ds):
    q = quantiles(ds, "flow__pressure_max", (0.1, 0.5, 0.9))
    np.testing.assert_allclose(q.sel(quantile=0.5).values[0, 0], 15e3)
    np.testing.assert_allclose(q.sel(quantile=0.1).values[0, 0], 5e3 + 0.2 * 10e3)
    t = quantiles(ds, "flow__arrival_time", (0.1, 0.5, 0.9))
    # cell (0, 1): 2, 4, never → P50 = 4, P90 = inf; cell (1, 0): 3, never, never → P50 = inf
    assert t.sel(quantile=0.5).values[0, 1] == 4.0
    assert np.isinf(t.sel(quantile=0.9).values[0, 1])
    assert np.isinf(t.sel(quantile=0.5).values[1, 0])
    np.testing.assert_allclose(t.sel(quantile=0.1).values[0, 0], 1.2)
    assert np.isnan(t.values[0, 0, 2])  # off the terrain


def test_swiss_intensity_classes(ds):
    levels = intensity(ds).values
    # a: (0,0) h 2, v 2 → high; (0,1) h 0.05 → none; (1,0) h .5 → medium;
    #    (1,2) h 1.5 but v 0.5 → medium
    np.testing.assert_array_equal(levels[0], [[2, 0, 0], [1, 0, 1]])
    np.testing.assert_array_equal(levels[2], [[0, 1, 0], [2, 0, 2]])
    # exactly h = 1 is not high (exclusive bound)
    assert SWISS_DEBRIS_FLOW.classify({"h": np.array([1.0]), "v": np.array([5.0])})[0] == 1


def test_class_reached_with_a_probability(ds):
    c = class_with_probability(ds, 2 / 3)
    # (0,0): high in a, b → high with 2/3; (0,1): medium in b, c; (1,0): high only in c
    # (h = 1 in b is not > 1), medium or more in all; (1,2): high in b, c
    np.testing.assert_array_equal(c.values, [[2, 1, 0], [1, 0, 2]])
    np.testing.assert_array_equal(class_with_probability(ds, 1.0).values, [[0, 0, 0], [1, 0, 1]])


def test_user_table_with_inclusive_bounds(ds):
    table = IntensityTable.from_dict({"strong": ["p >= 30000"], "weak": ["p > 0"]})
    levels = intensity(ds, table).values
    np.testing.assert_array_equal(levels[0], [[1, 1, 0], [1, 0, 2]])


def test_zoning_by_return_period(ds):
    z = zoning(ds, "return_period", matrix={(1, 30.0): 2, (2, 30.0): 3, (1, 100.0): 1,
                                            (2, 100.0): 2})  # fmt: skip
    assert list(z["return_period"].values) == [30.0, 100.0]
    np.testing.assert_array_equal(z["intensity"].sel(return_period=30.0).values,
                                  [[2, 1, 0], [1, 0, 2]])  # fmt: skip
    np.testing.assert_array_equal(z["hazard_level"].values, [[3, 2, 0], [2, 0, 3]])
