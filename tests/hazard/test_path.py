"""Runout along a path (AIMEC-style) on hand-made fields with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from runout.hazard import along_path


def _result(values):
    x = np.arange(101.0)
    y = np.arange(51.0)
    return xr.Dataset({"flow__pressure_max": (("y", "x"), values)}, coords={"x": x, "y": y})


def _field():
    X, Y = np.meshgrid(np.arange(101.0), np.arange(51.0))
    values = np.where((X < 60.0) & (np.abs(Y - 25.0) < 5.0), 2e3 * (1.0 - X / 100.0), 0.0)
    values[45, 90] = 1e6  # far off the path: outside a 20 m wide section
    return values


def test_runout_and_section_maximum_on_a_straight_path():
    ds = _result(_field())
    p = along_path(ds, [[0.0, 25.0], [100.0, 25.0]], threshold=500.0, width=20.0)
    # cells at x = 0 … 59 hold 2000 (1 − x/100) > 500; the bin of x = 59 ends at 60 m
    assert p.runout == pytest.approx(60.0)
    assert p.maximum[10] == pytest.approx(2e3 * 0.9)
    assert np.nanmax(p.maximum) == pytest.approx(2e3)  # the blob at y = 45 is left out
    wide = along_path(ds, [[0.0, 25.0], [100.0, 25.0]], threshold=500.0, width=60.0)
    assert wide.runout == pytest.approx(91.0)  # now the blob at x = 90 counts
    # a higher threshold: 2000 (1 − x/100) > 1500 for x < 25, the last cell x = 24
    assert along_path(ds, [[0.0, 25.0], [100.0, 25.0]], threshold=1500.0, width=20.0).runout == (
        pytest.approx(25.0)
    )


def test_bent_path_measures_along_the_line(tmp_path):
    values = np.zeros((51, 101))
    values[40, 30] = 5e3  # on the second leg, 30 m past the bend
    ds = _result(values)
    line = [[0.0, 10.0], [30.0, 10.0], [30.0, 50.0]]
    file = tmp_path / "path.json"
    file.write_text(json.dumps({"lines": [line]}))
    p = along_path(ds, file, threshold=1e3, width=10.0)
    assert p.runout == pytest.approx(61.0)  # (30, 40) is s = 30 + 30: its bin ends at 61 m
    assert (p.x[5], p.y[5]) == pytest.approx((5.5, 10.0))  # on the first leg
    assert (p.x[45], p.y[45]) == pytest.approx((30.0, 25.5))  # on the second


def test_bad_inputs():
    ds = _result(_field())
    with pytest.raises(ValueError, match="two"):
        along_path(ds, [[0.0, 0.0]])
    with pytest.raises(ValueError, match="width"):
        along_path(ds, [[0.0, 0.0], [1.0, 0.0]], width=0.0)
    with pytest.raises(ValueError, match="peak field"):
        along_path(ds, [[0.0, 0.0], [1.0, 0.0]], field="flow__speed_max")
