"""export_rasters refuses what it cannot write, naming the field and what can be exported."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from runout.scene.export import export_rasters


def _result() -> xr.Dataset:
    x = 2.0 * np.arange(4)
    y = 2.0 * np.arange(3)
    grid = np.zeros((3, 4))
    return xr.Dataset(
        {
            "topographic__elevation": (("y", "x"), grid),
            "flow__thickness_max": (("y", "x"), grid + 1.0),
            "flow__thickness": (("time", "y", "x"), np.stack([grid, grid])),
            "volume_moving": (("time",), [1.0, 0.0]),
        },
        coords={"x": x, "y": y, "time": [0.0, 1.0]},
    )


def test_exportable_fields_are_the_maps_without_time():
    from runout.scene.export import exportable_fields

    assert exportable_fields(_result()) == ["topographic__elevation", "flow__thickness_max"]


@pytest.mark.parametrize(
    ("field", "message"),
    [
        ("flow__thickness", r"cannot export 'flow__thickness' \(time, y, x\).*snapshot field"),
        ("volume_moving", r"cannot export 'volume_moving' \(time\).*not a map of the grid"),
        ("flow__depth", r"no field 'flow__depth' in the result"),
    ],
)
def test_fields_that_cannot_be_exported(tmp_path, field, message):
    with pytest.raises(ValueError, match=message) as info:
        export_rasters(_result(), tmp_path / "gis", ["flow__thickness_max", field])
    assert str(info.value).endswith(
        "the fields that can be exported are: topographic__elevation, flow__thickness_max"
    )
    assert not (tmp_path / "gis").exists()  # checked before anything is written


def test_an_exportable_field_is_written(tmp_path):
    (path,) = export_rasters(_result(), tmp_path, ["flow__thickness_max"])
    assert path.name == "flow__thickness_max.asc" and path.stat().st_size > 0
