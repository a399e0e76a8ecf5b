"""Which scene a name means, and which file a run writes when not told.

Shipped example names work in the Python API as in the CLI (a file of that name wins).
"""

from __future__ import annotations

import shutil

import pytest

import runout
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
    # written in the current folder, not inside the installed package
    assert (tmp_path / "inclined_plane.nc").is_file()
    assert not (example_path("inclined_plane").parent / "inclined_plane.nc").exists()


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
