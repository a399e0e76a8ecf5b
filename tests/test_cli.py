"""The runout command: every shipped example at coarse resolution, plot, info, export, demo."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from runout.cli import main
from runout.scene.examples import DEMO, list_examples

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = list_examples()
NAMES = [e.name for e in EXAMPLES]

# coarse enough for a test suite: a few thousand cells and a few simulated seconds
COARSE = {
    "dem_file": ["terrain.coarsen=2", "run.end_time=10"],
    "flume": ["terrain.coarsen=2", "run.end_time=4", "run.output_interval=1"],
    "profile": ["terrain.coarsen=3", "run.end_time=10"],
}
DEFAULT_COARSE = ["terrain.coarsen=4", "run.end_time=10", "run.output_interval=2"]


def coarse(name):
    return [arg for o in COARSE.get(name, DEFAULT_COARSE) for arg in ("--set", o)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each shipped example, run once through the CLI at coarse resolution."""
    folder = tmp_path_factory.mktemp("runs")
    out = {}
    for name in NAMES:
        path = folder / f"{name}.nc"
        code = main(["run", name, "-o", str(path), "--no-progress", *coarse(name)])
        out[name] = (code, path)
    return out


def test_the_examples_are_listed(capsys):
    assert main(["examples"]) == 0
    text = capsys.readouterr().out
    assert NAMES[0] == DEMO
    for e in EXAMPLES:
        assert e.name in text and e.description in text
        assert e.description
    assert {
        "demo",
        "inclined_plane",
        "parabolic_channel",
        "flume",
        "check_dam",
        "profile",
        "dem_file",
    } <= set(NAMES)


def test_shipped_scenes_are_the_examples_folder():
    """Scenes, data, scripts and README ship with the package, identical to examples/."""
    suffixes = (".toml", ".asc", ".geojson", ".json", ".prj", ".py", ".md")
    shipped = {
        p.name: p.read_bytes() for p in EXAMPLES[0].path.parent.iterdir() if p.suffix in suffixes
    }
    folder = {p.name: p.read_bytes() for p in (ROOT / "examples").iterdir() if p.suffix in suffixes}
    assert shipped == folder
    assert {"run_demo.py", "make_valley_dem.py", "README.md"} <= set(shipped)


@pytest.mark.parametrize("name", NAMES)
def test_every_example_has_a_python_script(name):
    script = ROOT / "examples" / f"run_{name}.py"
    assert script.is_file()
    text = script.read_text()
    assert f"{name}.toml" in text and "runout.run(" in text


def test_examples_copy(tmp_path, capsys):
    assert main(["examples", "--copy", str(tmp_path / "mine")]) == 0
    copied = sorted(p.name for p in (tmp_path / "mine").iterdir())
    assert [f"{n}.toml" for n in sorted(NAMES)] == [c for c in copied if c.endswith(".toml")]
    assert "valley_dem.asc" in copied
    # the scripts that use the scenes come along, and the README that describes them
    scripts = sorted(p.name for p in (ROOT / "examples").glob("*.py"))
    assert scripts and set(scripts) <= set(copied)
    assert {f"run_{n}.py" for n in NAMES} <= set(copied)
    assert "README.md" in copied


def test_examples_copy_keeps_edited_files(tmp_path, capsys):
    mine = tmp_path / "mine"
    assert main(["examples", "--copy", str(mine)]) == 0
    # copying again over untouched copies is fine: nothing to lose
    capsys.readouterr()
    assert main(["examples", "--copy", str(mine)]) == 0
    assert "already holds the examples, unchanged" in capsys.readouterr().out
    edited = {"flume.toml": "# my flume\n", "run_demo.py": "print('mine')\n"}
    for name, text in edited.items():
        (mine / name).write_text(text)
    (mine / "demo.toml").unlink()  # a missing file would be copied, but nothing is
    assert main(["examples", "--copy", str(mine)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("runout: error: 2 file(s) in ") and "--force" in err
    for name in edited:
        assert str((mine / name).resolve()) in err
    assert "inclined_plane.toml" not in err
    assert {name: (mine / name).read_text() for name in edited} == edited
    assert not (mine / "demo.toml").exists()
    # --force overwrites them with the shipped files
    assert main(["examples", "--copy", str(mine), "--force"]) == 0
    out = capsys.readouterr().out
    shipped = EXAMPLES[0].path.parent
    for name in (*edited, "demo.toml"):
        assert (mine / name).read_bytes() == (shipped / name).read_bytes()
        assert str((mine / name).resolve()) in out


@pytest.mark.parametrize("name", NAMES)
def test_cli_runs_each_example(runs, name, capsys):
    code, path = runs[name]
    assert code == 0
    with xr.open_dataset(path) as ds:
        assert ds.attrs["status"] == "complete"
        assert ds.sizes["time"] >= 2
        assert float(ds["flow__thickness_max"].max()) > 0.0
        assert ds.attrs["summary_release_volume"] + ds.attrs["summary_inflow_volume"] > 0.0
        # the run conserved mass to a small fraction of what went in
        assert ds.attrs["summary_relative_mass_balance_error"] < 1e-6
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "runout length" in text and "flow__thickness_max" in text and "status" in text
    png = path.with_suffix(".png")
    assert main(["plot", str(path), "-o", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_run_prints_the_summary(tmp_path, capsys):
    code = main(
        [
            "run",
            "inclined_plane",
            "-o",
            str(tmp_path / "p.nc"),
            "--no-progress",
            *coarse("inclined_plane"),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    for label in (
        "runout length",
        "travel angle",
        "affected area",
        "peak thickness",
        "peak speed",
        "peak pressure",
        "deposit volume",
        "mass-balance error",
        "wall time",
        "result:",
    ):
        assert label in out, label
    # no maps asked for: the summary says how to make one
    assert f"maps: runout plot {tmp_path / 'p.nc'} [FIELD]" in out
    # maps and rasters asked for: the run lists the files it wrote
    code = main(
        ["run", "inclined_plane", "-o", str(tmp_path / "q.nc"), "--no-progress",
         *coarse("inclined_plane"), "--set", 'output.maps=["flow__speed_max"]',
         "--set", 'output.rasters=["deposit__thickness"]']
    )  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    listed = out.split("maps and rasters:")[1].split()
    assert sorted(Path(p).name for p in listed) == ["q_deposit__thickness.asc",
                                                    "q_flow__speed_max.png"]  # fmt: skip
    assert all(Path(p).is_file() for p in listed)


def test_run_from_a_scene_file_with_overrides(tmp_path, capsys):
    assert main(["examples", "--copy", str(tmp_path)]) == 0
    scene = tmp_path / "check_dam.toml"
    assert (
        main(
            [
                "run",
                str(scene),
                "--no-progress",
                *coarse("check_dam"),
                "--set",
                "rheology.friction_coefficient=0.2",
            ]
        )
        == 0
    )
    # default: next to the scene, named for the coarsened terrain
    with xr.open_dataset(tmp_path / "check_dam_coarsen4.nc") as ds:
        assert ds.attrs["rheology_friction_coefficient"] == 0.2
        assert "--set rheology.friction_coefficient=0.2" in ds.attrs["history"]


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--set", "rheology.model=Voelmy"], "[rheology] model = 'Voelmy'"),
        (["--set", "release.thickness=-1"], "[release] thickness = -1"),
        (["--set", "terrain.spacng=2"], "[terrain] spacng: unknown key"),
        (["--set", "novalue"], "--set 'novalue'"),
    ],
)
def test_bad_scene_exits_2_naming_the_key(tmp_path, capsys, args, fragment):
    code = main(["run", "inclined_plane", "-o", str(tmp_path / "x.nc"), *args])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("runout: error: ") and fragment in err
    assert not (tmp_path / "x.nc").exists()


def test_missing_scene_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "scene file not found" in capsys.readouterr().err
    assert main(["run", "no_such_example"]) == 2
    assert "the examples are: demo" in capsys.readouterr().err


def test_plot_options(runs, tmp_path, capsys):
    _, path = runs["demo"]
    assert (
        main(
            [
                "plot",
                str(path),
                "--field",
                "flow__thickness",
                "--time",
                "4",
                "-o",
                str(tmp_path / "t4.png"),
            ]
        )
        == 0
    )
    assert (tmp_path / "t4.png").is_file()
    assert (
        main(["plot", str(path), "--profile", "0,0,1590,0", "-o", str(tmp_path / "section.png")])
        == 0
    )
    assert (tmp_path / "section.png").is_file()
    capsys.readouterr()
    assert main(["plot", str(path), "--field", "flow__speed_max", "--time", "4"]) == 2
    assert "no time dimension" in capsys.readouterr().err
    assert main(["plot", str(path), "--field", "nonsense"]) == 2
    assert "no field 'nonsense'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["plot", str(path), "--profile", "0,0,1"])
    capsys.readouterr()
    assert main(["plot", str(path), "--field", "flow__thickness", "--time", "1e4"]) == 2
    err = capsys.readouterr().err
    assert "time 10000 s is outside the snapshots of flow__thickness" in err
    assert "which run from t = 0 s to t = 10 s" in err
    assert main(["plot", str(path), "--profile", "0,0,99999,0"]) == 2
    err = capsys.readouterr().err
    assert "end point (99999, 0) lies outside the grid, which spans x " in err
    assert main(["plot", str(tmp_path / "missing.nc")]) == 2
    # the field may also come second, as in `runout plot RESULT.nc FIELD`
    capsys.readouterr()
    assert main(["plot", str(path), "flow__speed_max", "-o", str(tmp_path / "u.png")]) == 0
    assert (tmp_path / "u.png").is_file()
    assert capsys.readouterr().out.strip().endswith("u.png")
    assert main(["plot", str(path), "flow__speed_max", "--field", "flow__thickness_max"]) == 2
    assert "two fields given" in capsys.readouterr().err
    assert main(["plot", str(path), "nonsense"]) == 2
    assert "no field 'nonsense'" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["asc", "tif"])
def test_export(runs, tmp_path, fmt, capsys):
    if fmt == "tif":
        pytest.importorskip("rasterio", reason="GeoTIFF needs the geo extra")
    _, path = runs["dem_file"]
    assert main(["export", str(path), "-o", str(tmp_path), "--format", fmt]) == 0
    written = sorted(p.name for p in tmp_path.glob(f"*.{fmt}"))
    assert written == sorted(
        f"dem_file_{f}.{fmt}"
        for f in (
            "flow__thickness_max",
            "flow__speed_max",
            "flow__pressure_max",
            "flow__arrival_time",
            "deposit__thickness",
        )
    )
    capsys.readouterr()
    assert main(["export", str(path), "--fields", "flow__depth"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("runout: error: ") and "no field 'flow__depth'" in err


def test_export_of_a_snapshot_field_is_a_clear_error(runs, tmp_path, capsys):
    _, path = runs["dem_file"]
    code = main(["export", str(path), "-o", str(tmp_path), "--fields", "flow__thickness"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("runout: error: ") and "Traceback" not in err
    assert "cannot export 'flow__thickness' (time, y, x)" in err
    assert "snapshot field" in err
    listed = err.partition("the fields that can be exported are: ")[2].strip().split(", ")
    assert {"flow__thickness_max", "deposit__thickness", "topographic__elevation"} <= set(listed)
    assert "flow__thickness" not in listed
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_demo_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "demo-out"
    code = main(
        [
            "demo",
            "-o",
            str(out),
            "--no-progress",
            "--set",
            "terrain.spacing=16",
            "--set",
            "run.end_time=10",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    for name in (
        "demo.nc",
        "peak_thickness.png",
        "peak_speed.png",
        "peak_pressure.png",
        "deposit.png",
        "section.png",
        "rheology_profiles.png",
        "flow__thickness_max.asc",
        "deposit__thickness.asc",
    ):
        assert (out / name).is_file(), name
        assert str((out / name).resolve()) in printed, name
    assert "runout length" in printed


def test_python_m_runout(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "runout", "examples"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0 and "demo" in done.stdout
    done = subprocess.run(
        [sys.executable, "-m", "runout"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2 and "run" in done.stdout
