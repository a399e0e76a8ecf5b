"""Ensembles: the scenario list, runs on a LocalCluster, resume, failures, one Dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from runout.hazard import Ensemble, read_manifest
from runout.hazard.ensemble import format_value
from tests.hazard.conftest import SCENE, SMALL

FIELDS = ("flow__thickness_max", "flow__speed_max", "flow__pressure_max", "flow__arrival_time")


def _same(a, b, names=(*FIELDS, "deposit__thickness")) -> bool:
    return all(np.array_equal(a[n].values, b[n].values, equal_nan=True) for n in names)


# -- the scenario list ---------------------------------------------------------------------
def test_sweep_is_full_factorial():
    ens = Ensemble(
        SCENE,
        sweep={"rheology.friction_angle": [18.0, 22.0], "release.thickness": [1.0, 2.0, 3.0]},
        overrides=SMALL,
    )
    assert len(ens) == 6
    combos = {tuple(s.parameters.values()) for s in ens}
    assert combos == {(a, t) for a in (18.0, 22.0) for t in (1.0, 2.0, 3.0)}


def test_latin_hypercube_is_seeded_and_stratified():
    sample = {"rheology.friction_angle": (15.0, 25.0), "release.thickness": stats.uniform(1, 2)}
    a = Ensemble(SCENE, sample=sample, n=8, seed=3, overrides=SMALL)
    b = Ensemble(SCENE, sample=sample, n=8, seed=3, overrides=SMALL)
    c = Ensemble(SCENE, sample=sample, n=8, seed=4, overrides=SMALL)
    assert [s.name for s in a] == [s.name for s in b]
    assert [s.name for s in a] != [s.name for s in c]
    angles = np.array([s.parameters["rheology.friction_angle"] for s in a])
    # one point in each of the 8 strata of [15, 25)
    assert sorted(np.floor((angles - 15.0) / 10.0 * 8).astype(int)) == list(range(8))
    thick = np.array([s.parameters["release.thickness"] for s in a])
    assert np.all((thick >= 1.0) & (thick < 3.0))


def test_sweep_times_sample_and_explicit_scenarios():
    ens = Ensemble(
        SCENE,
        sweep={"rheology.friction_angle": [18.0, 22.0]},
        sample={"release.thickness": (1.0, 3.0)},
        n=3,
        scenarios=[[], {"release.polygons": [[[10, 30], [50, 30], [50, 70], [10, 70]]]}],
        seed=0,
        overrides=SMALL,
    )
    assert len(ens) == 2 * 3 * 2


def test_one_at_a_time_and_duplicates_kept_once():
    ens = Ensemble(
        SCENE,
        vary={"rheology.friction_angle": [18.0, 20.0], "release.thickness": [2.0, 3.0]},
        overrides=SMALL,
    )
    # friction_angle = 20 and thickness = 2 are both the scene itself: one scenario
    assert len(ens) == 3


def test_name_is_a_hash_of_the_resolved_configuration():
    a = Ensemble(SCENE, sweep={"rheology.friction_angle": [20.0]}, overrides=SMALL)
    b = Ensemble(SCENE, overrides=SMALL)  # 20° is the scene's own value
    assert [s.name for s in a] == [s.name for s in b]
    assert len(a.scenarios[0].name) == 12
    c = Ensemble(SCENE, sweep={"rheology.friction_angle": [20.0]}, overrides=SMALL, threads=2)
    assert c.scenarios[0].name != a.scenarios[0].name


def test_name_changes_with_the_version(monkeypatch):
    import runout.hazard.ensemble as module

    a = Ensemble(SCENE, overrides=SMALL).scenarios[0].name
    monkeypatch.setattr(module, "__version__", "999.0")
    assert Ensemble(SCENE, overrides=SMALL).scenarios[0].name != a


def test_format_value_round_trips_floats():
    from runout.scene.schema import parse_override

    for v in (0.1, 1 / 3, 1e-300, 12345.678901234567):
        assert parse_override(f"a.b={format_value(v)}")[1] == v


# -- running -------------------------------------------------------------------------------
SWEEP = {"rheology.friction_angle": [18.0, 22.0, 26.0], "release.thickness": [2.0]}


@pytest.fixture(scope="module")
def serial(tmp_path_factory, warm):
    """The sweep run in this process, one scenario after another."""
    folder = tmp_path_factory.mktemp("serial")
    ens = Ensemble(SCENE, sweep=SWEEP, overrides=SMALL)
    records = ens.run(None, directory=folder)
    return ens, folder, records


def test_serial_run_completes_and_writes_the_manifest(serial):
    ens, folder, records = serial
    assert [r["status"] for r in records] == ["complete"] * 3
    rows = read_manifest(folder)
    assert [r["scenario"] for r in rows] == [s.name for s in ens]
    assert all(float(r["wall_time"]) > 0 for r in rows)
    assert {r["parameter:rheology.friction_angle"] for r in rows} == {"18.0", "22.0", "26.0"}
    assert all((folder / f"{s.name}.nc").is_file() for s in ens)
    assert not list(folder.glob(".partial-*"))


def test_local_cluster_is_bit_identical_to_serial(serial, tmp_path):
    ens, folder, _ = serial
    records = ens.run("local", workers=2, directory=tmp_path)
    assert [r["status"] for r in records] == ["complete"] * 3
    assert len({r["worker"] for r in records}) >= 1
    for s in ens:
        with (
            xr.open_dataset(folder / f"{s.name}.nc") as a,
            xr.open_dataset(tmp_path / f"{s.name}.nc") as b,
        ):
            assert _same(a, b), s.name


def test_resume_runs_only_the_missing(serial, tmp_path):
    ens, _, _ = serial
    first = ens.run(None, directory=tmp_path, limit=2)
    assert [r["status"] for r in first] == ["complete", "complete", "pending"]
    assert [r["status"] for r in read_manifest(tmp_path)] == ["complete", "complete", "pending"]
    files = [tmp_path / f"{s.name}.nc" for s in ens]
    (files[0]).unlink()  # as if interrupted before this one was renamed
    mtime = files[1].stat().st_mtime_ns
    ran = []
    ens.run(None, directory=tmp_path, on_result=lambda r: ran.append(r["scenario"]))
    assert sorted(ran) == sorted([ens.scenarios[0].name, ens.scenarios[2].name])
    assert files[1].stat().st_mtime_ns == mtime
    assert all(f.is_file() for f in files)
    ran.clear()
    ens.run(None, directory=tmp_path, on_result=lambda r: ran.append(r["scenario"]))
    assert ran == []
    assert [r["status"] for r in read_manifest(tmp_path)] == ["complete"] * 3


def test_failures_are_recorded_and_the_rest_finish(tmp_path, warm):
    outside = [[[5000.0, 5000.0], [5010.0, 5000.0], [5010.0, 5010.0]]]
    ens = Ensemble(
        SCENE,
        scenarios=[
            ["rheology.friction_angle=22.0"],
            ["rheology.friction_angle=-5.0"],  # refused when the scene is resolved
            {"release.polygons": outside},  # refused by the worker: the release is off the map
            ["rheology.friction_angle=26.0"],
        ],
        overrides=SMALL,
    )
    records = ens.run(None, directory=tmp_path)
    assert [r["status"] for r in records] == ["complete", "failed", "failed", "complete"]
    assert "friction_angle" in records[1]["error"]
    assert records[2]["error"].startswith("SceneError")
    rows = read_manifest(tmp_path)
    assert [r["status"] for r in rows] == ["complete", "failed", "failed", "complete"]
    assert rows[1]["error"] and rows[2]["error"]
    # a resumed run retries the failed ones, unless told not to
    ran = []
    ens.run(None, directory=tmp_path, retry_failed=False, on_result=lambda r: ran.append(r))
    assert ran == []
    ens.run(None, directory=tmp_path, on_result=lambda r: ran.append(r["scenario"]))
    assert ran == [ens.scenarios[2].name]
    ds = ens.open()
    assert ds.sizes["scenario"] == 2
    assert ds.attrs["scenarios_failed"] == 2
    assert ens.scenarios[1].name in json.loads(ds.attrs["failed_scenarios"])


def test_open_stacks_scenarios(serial):
    ens, folder, records = serial
    ds = ens.open(folder)
    assert ds.sizes["scenario"] == 3
    assert ds["flow__thickness_max"].dims == ("scenario", "y", "x")
    assert ds["flow__thickness_max"].chunks[0] == (1, 1, 1)
    np.testing.assert_array_equal(ds["rheology.friction_angle"].values, [18.0, 22.0, 26.0])
    lengths = ds["summary_runout_length"].values
    assert np.all(np.diff(lengths) < 0)  # more friction, shorter runout
    np.testing.assert_allclose(lengths, [r["summary_runout_length"] for r in records])
    with xr.open_dataset(folder / f"{ens.scenarios[1].name}.nc") as one:
        assert _same(ds.isel(scenario=1).load(), one)


def test_open_refuses_different_grids(tmp_path, warm):
    ens = Ensemble(SCENE, sweep={"terrain.spacing": [8.0, 10.0]}, overrides=SMALL[1:])
    ens.run(None, directory=tmp_path)
    with pytest.raises(ValueError, match="grids differ"):
        ens.open()


def test_the_scene_ensemble_table_gives_the_scenarios(tmp_path):
    """Without sweep or sample arguments, the scene's [ensemble] table makes the list:
    the same scenarios as the same sweep and sample given as arguments."""
    from runout.scene import load_scene

    text = load_scene(SCENE).text + (
        '\n[ensemble]\nsweep = { "rheology.friction_angle" = [18.0, 22.0] }\n'
        'sample = { "release.thickness" = [1.0, 3.0] }\nn = 3\nseed = 5\n'
    )
    path = tmp_path / "scene.toml"
    path.write_text(text)
    from_table = Ensemble(str(path), overrides=SMALL)
    from_arguments = Ensemble(
        str(path),
        sweep={"rheology.friction_angle": [18.0, 22.0]},
        sample={"release.thickness": (1.0, 3.0)},
        n=3,
        seed=5,
        overrides=SMALL,
    )
    assert len(from_table) == 6
    assert [s.name for s in from_table] == [s.name for s in from_arguments]
