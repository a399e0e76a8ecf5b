"""What the command says about wrong inputs: only its own message, never a library's noise."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from runout.cli import main
from runout.scene.examples import example_path
from runout.scene.raster import Raster, write_esri_ascii


@pytest.fixture
def dem_scene(tmp_path):
    """The dem_file example (a DEM, a GeoJSON release) copied into tmp_path."""
    for name in ("dem_file.toml", "valley_dem.asc", "valley_release.geojson"):
        shutil.copy(example_path("dem_file").parent / name, tmp_path / name)
    return tmp_path / "dem_file.toml"


def test_bad_crs_shows_only_our_message(dem_scene, capfd):
    pytest.importorskip("rasterio", reason="the CRS is checked with rasterio (geo extra)")
    code = main(["run", str(dem_scene), "--no-progress", "--set", "terrain.crs=EPSG:999999"])
    assert code == 2
    err = capfd.readouterr().err  # file-descriptor level: GDAL/PROJ write there directly
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("runout: error: ")
    assert "[terrain] crs = 'EPSG:999999': expected a coordinate reference system" in lines[0]
    assert "PROJ" not in err and "ERROR 1" not in err


def test_info_on_a_raster_describes_it(tmp_path, capsys):
    z = np.arange(12.0).reshape(3, 4) * 10.0 + 500.0  # 500 to 610 m
    z[0, 0] = np.nan
    path = write_esri_ascii(tmp_path / "dem.asc", Raster(z, 5.0, (1000.0, 2000.0)))
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "a raster, not a result file" in out
    assert "3 rows x 4 columns, cells of 5 m" in out
    assert "x 997.5 to 1017.5 m, y 1997.5 to 2012.5 m" in out  # cell edges
    assert "elevation 510 to 610 m" in out
    assert "1 cell without data" in out
    assert "crs          not known" in out
    assert "xarray" not in out


def test_info_on_something_else_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / "notes.txt"
    path.write_text("hello\n")
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("runout: error: ") and str(path) in err
    assert "neither a result file (.nc, written by runout run) nor a raster" in err
    assert "xarray" not in err and "engine" not in err


def test_info_on_a_scene_file_says_to_run_it(dem_scene, capsys):
    assert main(["info", str(dem_scene)]) == 2
    err = capsys.readouterr().err
    assert f"{dem_scene}: a scene file, not a result file; `runout run {dem_scene}`" in err
