"""The ``[dem]`` section: zones from a scene file, run by ``runout.run`` and the CLI."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import runout
from runout.scene import load_scene
from runout.scene.errors import SceneError

SCENE = """
[terrain]
synthetic = "inclined_plane"
spacing = 2.0
slope = 30.0
slope_length = 60.0
runout_length = 40.0
width = 20.0
transition_radius = 10.0

[release]
polygons = [[[4.0, 4.0], [16.0, 4.0], [16.0, 16.0], [4.0, 16.0]]]
thickness = 1.0

[rheology]
model = "Coulomb"
friction_angle = 25.0
density = 1590.0

[run]
end_time = {end_time}
output_interval = 1.0
boundaries = "closed"

[dem]
{dem}

[[dem.zones]]
name = "pier"
polygon = {polygon}
grain_diameter = 0.5

[[dem.zones.structures]]
kind = "cylinder"
center = {pier}
radius = 0.6
height = 3.0
"""


def _scene(tmp_path, *, polygon, pier, dem="", end_time=8.0):
    path = tmp_path / "zoned.toml"
    path.write_text(
        textwrap.dedent(SCENE).format(polygon=polygon, pier=pier, dem=dem, end_time=end_time)
    )
    return path


def test_scene_zones_are_parsed(tmp_path):
    scene = load_scene(_scene(tmp_path, polygon="[[60, 0], [80, 0], [80, 20], [60, 20]]",
                              pier="[70.0, 10.0]"))  # fmt: skip
    assert scene.dem.enabled and len(scene.dem.zones) == 1
    zone = scene.dem.zones[0]
    assert zone.name == "pier" and zone.grain_diameter == 0.5
    assert zone.structures[0].kind == "cylinder" and zone.structures[0].radius == 0.6


def test_scene_zone_with_a_bad_density_is_refused(tmp_path):
    path = _scene(tmp_path, polygon="[[60, 0], [80, 0], [80, 20], [60, 20]]",
                  pier="[70.0, 10.0]", dem="fluid_density = 1000.0")  # fmt: skip
    with pytest.raises(SceneError, match=r"\[dem\] .*bulk density"):
        runout.run(path, tmp_path / "out.nc")


def test_structure_outside_its_zone_in_a_scene_is_refused(tmp_path):
    path = _scene(tmp_path, polygon="[[60, 0], [80, 0], [80, 20], [60, 20]]", pier="[20.0, 10.0]")
    with pytest.raises(SceneError, match=r"structure 0 .* outside the zone"):
        runout.run(path, tmp_path / "out.nc")


def test_disabled_and_unreached_zones_give_the_continuum_result(tmp_path):
    """dem.enabled = false runs without the zones; a zone never reached changes nothing."""
    far = "[[94, 0], [100, 0], [100, 20], [94, 20]]"
    path = _scene(tmp_path, polygon=far, pier="[97.0, 10.0]", end_time=4.0)
    runout.run(path, tmp_path / "zoned.nc")
    runout.run(path, tmp_path / "plain.nc", overrides=["dem.enabled=false"])
    with (
        runout.open_result(tmp_path / "zoned.nc") as a,
        runout.open_result(tmp_path / "plain.nc") as b,
    ):
        for name in ("flow__thickness", "flow__thickness_max", "flow__speed_max"):
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
        assert a.attrs["summary_steps"] == b.attrs["summary_steps"]


def test_zone_in_the_path_runs_from_the_cli(tmp_path, capsys):
    """A zone on the slope: grains are born and the mass balance closes."""
    from runout.cli import main

    path = _scene(tmp_path, polygon="[[40, 0], [56, 0], [56, 20], [40, 20]]", pier="[48.0, 10.0]",
                  end_time=6.0, dem="vtk = true")  # fmt: skip
    assert main(["run", str(path), "-o", str(tmp_path / "coupled.nc")]) == 0
    out = capsys.readouterr().out
    assert "mass-balance error" in out
    with runout.open_result(tmp_path / "coupled.nc") as ds:
        assert abs(float(ds.attrs["summary_mass_balance_error"])) < 1e-10 * 200.0
        # the grains' deposit counts: released = deposit + outflow
        released = float(ds.attrs["summary_release_volume"])
        assert float(ds.attrs["summary_deposit_volume"]) == pytest.approx(released, rel=1e-9)
        assert float(ds["flow__thickness_max"].sel(x=slice(40, 56)).max()) > 0.05
        # the pier's load and the zone's grains over time
        assert ds["structure__force"].dims == ("time", "structure", "axis")
        assert str(ds["structure"].values[0]) == "pier/structure 0"
        assert float(ds["structure__force_peak"].max()) > 0.0
        assert float(ds["structure__force"].sel(axis="x").max()) > 0.0  # pushed downslope
        assert float(ds["zone__particles"].max()) > 50
        # the grains' solid volume is φ times their bulk volume
        n_last = float(ds["zone__particles"].isel(time=-1, zone=0))
        assert float(ds["zone__solid_volume"].isel(time=-1, zone=0)) == pytest.approx(
            n_last * np.pi / 6.0 * 0.5**3, rel=1e-12
        )
    vtk = sorted((tmp_path / "coupled_vtk").glob("zone0_*.vtk"))
    assert vtk and "POINTS" in vtk[-1].read_text()
