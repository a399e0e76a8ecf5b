"""Result files: fields equal the grid's, CF attributes, streaming and interruption,
north-up orientation in images and GeoTIFFs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

import runout
from runout.scene.runner import prepare, run_prepared
from runout.scene.summary import RunSummary

from .conftest import write_bowl


def test_result_opens_with_xarray_alone_and_equals_the_grid(bowl_run):
    prepared, summary = bowl_run
    grid = prepared.terrain.grid
    shape = grid.shape
    nodata = prepared.terrain.nodata.reshape(shape)
    with xr.open_dataset(prepared.output) as ds:
        assert ds["flow__thickness"].dims == ("time", "y", "x")
        assert ds.sizes["y"] == shape[0] and ds.sizes["x"] == shape[1]
        assert np.array_equal(ds["x"].values, grid.x_of_node[: shape[1]])
        assert np.array_equal(ds["y"].values, grid.y_of_node[:: shape[1]])
        assert np.all(np.diff(ds["y"].values) > 0)  # ascending, south first
        for name in (
            "flow__thickness_max",
            "flow__speed_max",
            "flow__pressure_max",
            "flow__arrival_time",
            "deposit__thickness",
            "topographic__elevation",
        ):
            expected = grid.at_node[name].reshape(shape).astype(float)
            expected[nodata] = np.nan
            assert np.array_equal(ds[name].values, expected, equal_nan=True), name
        last = grid.at_node["flow__thickness"].reshape(shape).copy()
        last[nodata] = np.nan
        assert np.array_equal(ds["flow__thickness"].isel(time=-1).values, last, equal_nan=True)
        release = ds["release__thickness"].values
        assert np.allclose(
            ds["flow__thickness"].isel(time=0).values, release, rtol=1e-12, atol=0.0, equal_nan=True
        )  # h -> h / cos θ -> h: round-off
        assert np.nansum(release > 0) == 36  # 6 x 6 nodes of 4 m inside the 20 m square
        # snapshots from t = 0 every 3 s up to the end (or to where everything stopped)
        t = ds["time"].values
        assert t[0] == 0.0
        assert np.allclose(np.diff(t)[:-1], 3.0)
        assert t[-1] == pytest.approx(summary.simulated_time)
        # the mass-balance record
        assert np.allclose(ds["volume_released"].values, prepared.release.volume)
        assert ds["volume_in_domain"].values[0] == pytest.approx(prepared.release.volume, rel=1e-9)
        assert np.all(np.abs(ds["volume_imbalance"].values) < 1e-6 * prepared.release.volume)


def test_cf_attributes_and_run_metadata(bowl_run):
    prepared, summary = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        a = ds.attrs
        assert a["Conventions"] == "CF-1.8"
        assert a["status"] == "complete"
        assert a["runout_version"] == runout.__version__
        assert a["scene"] == prepared.scene.text
        assert a["config_hash"] == prepared.scene.config_hash()
        assert a["rheology"] == "Coulomb"
        assert json.loads(a["rheology_parameters"])["friction_angle"] == 12.0
        assert a["rheology_friction_angle"] == 12.0
        assert (a["run_curvature"], a["run_seal_deposits"]) == (1, 1)  # the defaults
        # the release volume the scene asked for is what the solver holds
        assert a["release_volume_on_grid"] == pytest.approx(a["release_volume"], rel=1e-12)
        assert a["release_volume"] == pytest.approx(prepared.release.volume)
        assert a["wall_time"] > 0.0 and "date_created" in a and "date_finished" in a
        assert ds["x"].attrs["standard_name"] == "projection_x_coordinate"
        assert ds["y"].attrs["standard_name"] == "projection_y_coordinate"
        assert ds["topographic__elevation"].attrs["standard_name"] == "surface_altitude"
        assert ds["time"].attrs["units"] == "s"
        for name, var in ds.data_vars.items():
            assert var.attrs.get("units"), name
            assert var.attrs.get("long_name"), name
        assert ds["flow__pressure_max"].attrs["units"] == "Pa"
        assert ds["flow__thickness"].encoding["zlib"] is True
        assert ds["flow__thickness"].encoding["chunksizes"] == (1, *prepared.terrain.grid.shape)
        stored = RunSummary.from_attrs(a)
        assert stored == summary


def test_crs_is_carried_into_the_result(tmp_path):
    pytest.importorskip("rasterio", reason="resolving 'EPSG:31287' to WKT needs the geo extra")
    scene = write_bowl(tmp_path, end_time=3.0)
    scene.write_text(
        scene.read_text().replace('path = "bowl.asc"', 'path = "bowl.asc"\ncrs = "EPSG:31287"')
    )
    ds = runout.run(scene, tmp_path / "crs.nc")
    with ds:
        assert ds.attrs["crs"] == "EPSG:31287"
        assert "Austria" in ds["crs"].attrs["crs_wkt"]
        assert ds["flow__thickness_max"].attrs["grid_mapping"] == "crs"


@pytest.mark.parametrize("exception", [RuntimeError, KeyboardInterrupt])
def test_interrupted_run_leaves_a_valid_file(tmp_path, exception):
    scene = write_bowl(tmp_path, end_time=30.0, interval=2.0)
    prepared = prepare(scene, output=tmp_path / "cut.nc")
    seen = []

    def stop_after_four(flow):
        seen.append((flow.time, flow.grid.at_node["flow__thickness"].copy()))
        if len(seen) == 4:
            raise exception("stop here")

    with pytest.raises(exception, match="stop here"):
        run_prepared(prepared, callback=stop_after_four)
    with xr.open_dataset(tmp_path / "cut.nc") as ds:
        assert ds.attrs["status"].startswith(f"interrupted: {exception.__name__}")
        assert ds["time"].values.tolist() == [0.0, 2.0, 4.0, 6.0]
        nodata = prepared.terrain.nodata.reshape(prepared.terrain.grid.shape)
        for i, (t, h) in enumerate(seen):
            expected = h.reshape(nodata.shape)
            expected[nodata] = np.nan
            assert ds["time"].values[i] == t
            assert np.array_equal(ds["flow__thickness"].values[i], expected, equal_nan=True)
        # the peak fields were written with every snapshot
        peak = ds["flow__thickness_max"].values
        assert np.nanmax(peak) >= np.nanmax(ds["flow__thickness"].values) - 1e-12
        assert np.isfinite(ds["flow__arrival_time"].values).sum() >= 36
        assert np.all(np.isnan(ds["deposit__thickness"].values))  # only at the end


def test_flow_released_in_the_north_east_ends_there(bowl_run, tmp_path):
    prepared, summary = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        deposit = ds["deposit__thickness"].values
        y, x = np.unravel_index(np.nanargmax(deposit), deposit.shape)
        # in the result (y ascending): north-east of the centre
        assert ds["x"].values[x] > 100.0 and ds["y"].values[y] > 60.0
    # runout from the top of the release, which is its south-west corner (112, 64)
    assert summary.runout_length > 0.0
    assert prepared.release.top[:2] == (112.0, 64.0)


def _coloured_centroid(png, fig):
    """Centroid (column, row fractions of the map axes) of the coloured pixels in it."""
    import matplotlib.image as mpimg

    image = mpimg.imread(png)[..., :3]
    ax = fig.axes[0]
    height = image.shape[0]
    box = ax.get_window_extent()
    scale = image.shape[1] / fig.bbox.width
    c0, c1 = int(box.x0 * scale) + 2, int(box.x1 * scale) - 2
    r0, r1 = int(height - box.y1 * scale) + 2, int(height - box.y0 * scale) - 2
    crop = image[r0:r1, c0:c1]
    colour = np.ptp(crop, axis=2) > 0.15  # the hillshade, outlines and bars are grey
    rows, cols = np.nonzero(colour)
    return cols.mean() / crop.shape[1], rows.mean() / crop.shape[0]


def test_png_is_north_up(bowl_run, tmp_path):
    import matplotlib.pyplot as plt

    from runout.scene.maps import plot_map

    prepared, _ = bowl_run
    for field in ("deposit__thickness", "flow__thickness_max"):
        png = tmp_path / f"{field}.png"
        fig = plot_map(prepared.output, field, path=png)
        col, row = _coloured_centroid(png, fig)
        plt.close(fig)
        assert col > 0.5, field  # east half
        assert row < 0.5, field  # upper half of the image: north


def test_geotiff_is_north_up(bowl_run, tmp_path):
    rasterio = pytest.importorskip(
        "rasterio", reason="GeoTIFF export needs the geo extra (pip install 'runout[geo]')"
    )
    from runout.scene.export import export_rasters

    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        (path,) = export_rasters(ds, tmp_path, ["deposit__thickness"], fmt="tif")
    with rasterio.open(path) as src:
        band = src.read(1)
        row, col = np.unravel_index(np.nanargmax(band), band.shape)
        assert row < band.shape[0] / 2 and col > band.shape[1] / 2
        x, y = src.xy(row, col)
        assert x > 100.0 and y > 60.0
        assert np.isnan(band[-1, 0])  # the south-west corner had no data


def test_esri_ascii_export_round_trip(bowl_run, tmp_path):
    from runout.scene.export import export_rasters
    from runout.scene.raster import read_raster

    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        paths = export_rasters(ds, tmp_path / "gis", stem="bowl_")
        assert [p.name for p in paths] == [
            "bowl_flow__thickness_max.asc",
            "bowl_flow__speed_max.asc",
            "bowl_flow__pressure_max.asc",
            "bowl_flow__arrival_time.asc",
            "bowl_deposit__thickness.asc",
        ]
        back = read_raster(paths[0])
        assert back.xy_of_lower_left == (0.0, 0.0) and back.spacing == 4.0
        assert np.array_equal(back.values, ds["flow__thickness_max"].values, equal_nan=True)


def test_run_returns_the_dataset_and_open_result_reads_it(tmp_path):
    scene = write_bowl(tmp_path, end_time=6.0, interval=3.0)
    ds = runout.run(scene)  # default output: next to the scene, named after it
    with ds:
        assert ds.encoding["source"] == str((tmp_path / "ne_bowl.nc").resolve())
        assert ds.sizes["time"] >= 2
    with runout.open_result(tmp_path / "ne_bowl.nc") as again:
        assert again.attrs["title"] == "ne_bowl"
    with pytest.raises(FileNotFoundError):
        runout.open_result(tmp_path / "missing.nc")


def test_release_outside_terrain_fails_before_any_computation(tmp_path, monkeypatch):
    import runout.scene.runner as runner

    scene = write_bowl(tmp_path)
    outside = "[[[510.0, 62.0], [534.0, 62.0], [534.0, 86.0], [510.0, 86.0]]]"
    text = scene.read_text()
    scene.write_text(text.replace(text.split("polygons = ")[1].splitlines()[0], outside))
    started = []
    real = runner._solver

    def spy():
        flow_cls, error, area = real()

        def make_flow(*args, **kwargs):
            started.append(True)
            return flow_cls(*args, **kwargs)

        return make_flow, error, area

    monkeypatch.setattr(runner, "_solver", spy)
    with pytest.raises(runout.scene.SceneError, match="outside the terrain") as info:
        runout.run(scene, tmp_path / "never.nc")
    assert info.value.key == "release.polygons"
    assert not started and not (tmp_path / "never.nc").exists()


def test_unstable_run_is_marked_and_keeps_its_snapshots(tmp_path):
    from runout.depthavg import InstabilityError

    scene = write_bowl(tmp_path, end_time=30.0, interval=2.0)
    prepared = prepare(scene, output=tmp_path / "blown.nc")

    def blow_up_at_6s(flow):
        if flow.time >= 6.0:
            raise InstabilityError("test blow-up", time=flow.time, step=1, node=0)

    with pytest.raises(InstabilityError, match="test blow-up"):
        run_prepared(prepared, callback=blow_up_at_6s)
    with xr.open_dataset(tmp_path / "blown.nc") as ds:
        assert ds.attrs["status"] == "unstable: test blow-up"
        assert ds["time"].values.tolist() == [0.0, 2.0, 4.0, 6.0]
        assert np.nanmax(ds["flow__thickness_max"].values) > 0.0
        assert "summary_runout_length" not in ds.attrs  # no summary of a failed run


def test_run_a_scene_given_as_a_dict(tmp_path):
    write_bowl(tmp_path)
    scene = {
        "scene": {"name": "from_dict"},
        "terrain": {"path": str(tmp_path / "bowl.asc")},
        "release": {"polygons": [[[110.0, 62.0], [134.0, 62.0], [134.0, 86.0]]], "volume": 50.0},
        "rheology": {"model": "Coulomb", "friction_angle": 12.0},
        "run": {"end_time": 4.0, "output_interval": 2.0},
    }
    with runout.run(scene, tmp_path / "dict.nc") as ds:
        assert ds.attrs["title"] == "from_dict"
        assert ds.attrs["release_volume"] == pytest.approx(50.0)
        assert json.loads(ds.attrs["scene"])["rheology"]["model"] == "Coulomb"
        assert ds["time"].values.tolist() == [0.0, 2.0, 4.0]
