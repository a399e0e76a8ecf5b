"""Which scene a name means, and which file a run writes when not told.

Shipped example names work in the Python API as in the CLI (a file of that name wins),
and a run on coarsened terrain never takes the file name of the full-resolution run.
"""

from __future__ import annotations

import shutil

import pytest
import xarray as xr

import runout
from runout.cli import main
from runout.scene import SceneError, load_scene
from runout.scene.examples import example_path
from runout.scene.runner import prepare

QUICK = ["terrain.coarsen=4", "run.end_time=2", "run.output_interval=1"]


@pytest.fixture
def scene_copy(tmp_path):
    """An editable copy of the inclined-plane example in tmp_path."""
    path = tmp_path / "inclined_plane.toml"
    shutil.copy(example_path("inclined_plane"), path)
    return path


# -- example names in the API ---------------------------------------------------------------
def test_run_accepts_an_example_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with runout.run("inclined_plane", overrides=QUICK) as ds:
        assert ds.attrs["status"] == "complete"
        assert ds.attrs["title"] == "inclined_plane"
    # written in the current folder (not inside the installed package), coarsened name
    assert (tmp_path / "inclined_plane_coarsen4.nc").is_file()
    assert not (example_path("inclined_plane").parent / "inclined_plane_coarsen4.nc").exists()


def test_prepare_and_load_scene_accept_example_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_scene("flume").name == "flume"
    prepared = prepare("demo", overrides=["terrain.spacing=40"])
    assert prepared.scene.name == "demo"
    assert prepared.output == tmp_path / "demo.nc"


def test_a_file_of_that_name_takes_precedence(tmp_path, monkeypatch, scene_copy):
    monkeypatch.chdir(tmp_path)
    text = scene_copy.read_text().replace('name = "inclined_plane"', 'name = "mine"')
    (tmp_path / "demo").write_text(text)  # a scene file called "demo", no suffix
    assert load_scene("demo").name == "mine"
    assert prepare("demo").output == tmp_path / "mine.nc"


def test_unknown_name_lists_the_examples(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    expected = r"no such scene file, and no example scene 'demo2'.*the examples are: demo"
    with pytest.raises(SceneError, match=expected):
        runout.run("demo2")
    with pytest.raises(SceneError, match="scene file not found"):
        runout.run("demo2.toml")


# -- the default result file of a coarsened run -----------------------------------------------
@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ([], "inclined_plane.nc"),
        (["terrain.coarsen=1"], "inclined_plane.nc"),
        (["terrain.coarsen=4"], "inclined_plane_coarsen4.nc"),
        (["output.path=out/result.nc"], "out/result.nc"),
        (["output.path=out/result.nc", "terrain.coarsen=2"], "out/result_coarsen2.nc"),
    ],
)
def test_default_output_of_a_coarsened_run(scene_copy, overrides, name):
    assert prepare(scene_copy, overrides=overrides).output == scene_copy.parent / name


def test_explicit_output_is_kept_for_a_coarsened_run(scene_copy, tmp_path):
    prepared = prepare(scene_copy, output=tmp_path / "exact.nc", overrides=QUICK)
    assert prepared.output == tmp_path / "exact.nc"


def test_cli_coarsened_run_keeps_the_full_resolution_result(scene_copy, capsys):
    full = scene_copy.with_suffix(".nc")
    full.write_bytes(b"the full-resolution result")
    args = [a for o in QUICK for a in ("--set", o)]
    assert main(["run", str(scene_copy), "--no-progress", *args]) == 0
    assert full.read_bytes() == b"the full-resolution result"
    quick = scene_copy.with_name("inclined_plane_coarsen4.nc")
    with xr.open_dataset(quick) as ds:
        assert ds.attrs["status"] == "complete"
    assert str(quick) in capsys.readouterr().out


def test_cli_example_name_writes_in_the_current_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = [a for o in QUICK for a in ("--set", o)]
    assert main(["run", "inclined_plane", "--no-progress", *args]) == 0
    assert (tmp_path / "inclined_plane_coarsen4.nc").is_file()
    assert not (tmp_path / "inclined_plane.nc").exists()
