"""Scene files: every key validated, clear errors naming the key, overrides, defaults."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pytest

from runout.scene import SceneError, load_scene, parse_scene
from runout.scene.schema import apply_overrides, parse_override

BASE = """
[terrain]
synthetic = "inclined_plane"
spacing = 5.0
[release]
polygons = [[[10, 40], [30, 40], [30, 60], [10, 60]]]
thickness = 2.0
[rheology]
model = "Coulomb"
friction_angle = 20.0
"""


def scene_text(**replace: str) -> str:
    """BASE with whole lines replaced: key 'section.key' -> new line text ('' deletes)."""
    lines = BASE.strip().splitlines()
    section = ""
    out = []
    for line in lines:
        if line.startswith("["):
            section = line.strip("[]")
            out.append(line)
            continue
        key = f"{section}.{line.split('=')[0].strip()}"
        if key in replace:
            if replace[key]:
                out.append(replace.pop(key))
        else:
            out.append(line)
    extra = {}
    for key, text in replace.items():
        extra.setdefault(key.split(".")[0], []).append(text)
    result = []
    section = ""
    for line in out:
        if line.startswith("["):
            result.extend(extra.pop(section, []))
            section = line.strip("[]")
        result.append(line)
    result.extend(extra.pop(section, []))
    for sec, texts in extra.items():
        result.append(f"[{sec}]")
        result.extend(texts)
    return "\n".join(result) + "\n"


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_base_scene_defaults(tmp_path):
    scene = load_scene(write(tmp_path, BASE))
    assert scene.name == "scene"
    assert scene.terrain.synthetic == "inclined_plane"
    assert scene.terrain.parameters == {"spacing": 5.0}
    assert scene.release.thickness == 2.0
    assert scene.release.polygons[0][0] == (10.0, 40.0)
    assert scene.rheology.build().parameters() == {
        "friction_angle": 20.0,
        "cohesion": 0.0,
        "pore_pressure_ratio": 0.0,
        "density": 2000.0,
    }
    run = scene.run
    assert (run.end_time, run.cfl, run.order, run.wet_threshold, run.arrival_threshold) == (
        300.0,
        0.4,
        1,
        1e-4,
        0.01,
    )
    assert run.snapshot_interval == pytest.approx(6.0)  # end_time / 50
    # a run ends at rest by default (issue 12): no energy-fraction cut-off
    assert (run.stop_energy_fraction, run.rest_speed, run.curvature) == (0.0, 1e-3, True)
    assert run.seal_deposits is True
    assert run.boundaries == dict.fromkeys(("north", "south", "east", "west"), "open")
    assert scene.output.fields == ("flow__thickness", "flow__speed")
    assert scene.output.path is None
    assert scene.text == BASE
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.name = "other"  # type: ignore[misc]


@pytest.mark.parametrize(
    ("section", "fragments"),
    [
        ("terrain", ("path = a DEM file", "inclined_plane", "profile")),
        ("release", ("polygons", "thickness", "[[release.inflow]]")),
        ("rheology", ("model = one of", "Coulomb", "Voellmy")),
    ],
)
def test_a_missing_section_says_what_to_write(tmp_path, section, fragments):
    blocks = ["[" + block for block in BASE.strip().lstrip("[").split("\n[")]
    text = "\n".join(b for b in blocks if not b.startswith(f"[{section}]")) + "\n"
    assert f"[{section}]" not in text and text.count("[") >= 2
    with pytest.raises(SceneError, match=rf"\[{section}\] is missing") as err:
        load_scene(write(tmp_path, text))
    for fragment in (*fragments, "runout examples"):
        assert fragment in str(err.value), str(err.value)


BAD = [
    # (replacements, key named in the message, fragment of the message)
    ({"terrain.synthetic": 'synthetic = "inclined_plain"'}, "terrain.synthetic", "inclined_plane"),
    ({"terrain.spacing": "spacng = 5.0"}, "terrain.spacng", "did you mean 'spacing'"),
    ({"terrain.spacing": "spacing = -5.0"}, "terrain.spacing", "must be > 0"),
    ({"terrain.spacing": 'spacing = "five"'}, "terrain.spacing", "expected a number"),
    ({"terrain.slope": "slope = 95.0"}, "terrain.slope", "degrees"),
    (
        {"terrain.synthetic": 'path = "missing.asc"', "terrain.spacing": ""},
        "terrain.path",
        "not found",
    ),
    ({"terrain.synthetic": 'path = "dem.asc"'}, "terrain.spacing", "unknown key"),
    ({"terrain.coarsen": "coarsen = 0"}, "terrain.coarsen", "an integer >= 1"),
    ({"release.thickness": "thickness = -1.0"}, "release.thickness", "> 0"),
    ({"release.thickness": "thickness = 0.0"}, "release.thickness", "> 0"),
    ({"release.thickness": "thicknes = 1.0"}, "release.thicknes", "did you mean 'thickness'"),
    ({"release.thickness": "volume = -5.0"}, "release.volume", "> 0"),
    ({"release.thickness": ""}, "release", "needs a thickness"),
    ({"release.volume": "volume = 10.0"}, "release.volume", "not both"),
    (
        {"release.polygons": "polygons = [[10, 40], [30, 40], [30, 60]]"},
        "release.polygons",
        "one more pair of brackets",
    ),
    ({"release.polygons": "polygons = [[[10, 40], [30, 40]]]"}, "release.polygons", "at least 3"),
    ({"release.polygons": 'polygons = "nowhere.json"'}, "release.polygons", "not found"),
    ({"release.polygons": 'mask = "nowhere.asc"'}, "release.mask", "not found"),
    ({"release.polygons": "", "release.thickness": ""}, "release", "nothing is released"),
    ({"release.polygons": "interval = [0, 10]"}, "release.interval", "profile scenes"),
    ({"rheology.model": 'model = "Voelmy"'}, "rheology.model", "Bingham, Chen, Coulomb"),
    ({"rheology.model": ""}, "rheology.model", "is missing"),
    ({"rheology.friction_angle": "friction_angle = 95.0"}, "rheology.friction_angle", "(0, 90)"),
    ({"rheology.friction_angle": ""}, "rheology.friction_angle", "needs friction_angle"),
    (
        {"rheology.friction_angle": "friction_angel = 20.0"},
        "rheology.friction_angel",
        "unknown key",
    ),
    ({"run.end_time": "end_time = -1.0"}, "run.end_time", "> 0"),
    (
        {"run.end_time": "end_time = 10.0", "run.output_interval": "output_interval = 20.0"},
        "run.output_interval",
        "<= end_time",
    ),
    ({"run.cfl": "cfl = 1.5"}, "run.cfl", "<= 1"),
    ({"run.seal_deposits": 'seal_deposits = "yes"'}, "run.seal_deposits", "true or false"),
    ({"run.stop_energy_fraction": "stop_energy_fraction = 1.0"}, "run.stop_energy_fraction", "< 1"),
    ({"run.order": "order = 3"}, "run.order", "one of 1, 2"),
    ({"run.boundaries": 'boundaries = "leaky"'}, "run.boundaries", "'open'"),
    ({"run.boundaries": 'boundaries = { north = "periodic" }'}, "run.boundaries", "both periodic"),
    (
        {"run.boundaries": 'boundaries = { nort = "closed" }'},
        "run.boundaries.nort",
        "did you mean 'north'",
    ),
    (
        {"run.entrainment_coefficient": "entrainment_coefficient = 0.01"},
        "run.entrainment_coefficient",
        "erodible_thickness",
    ),
    ({"run.stop_at_rest": "stop_at_rest = 1"}, "run.stop_at_rest", "true or false"),
    ({"run.threads": "threads = -1"}, "run.threads", "an integer >= 0"),
    ({"output.path": 'path = "result.txt"'}, "output.path", ".nc"),
    ({"output.fields": 'fields = ["flow__depth"]'}, "output.fields", "flow__thickness"),
    ({"output.maps": 'maps = ["flow__speed"]'}, "output.maps", "flow__speed_max"),
    ({"output.raster_format": 'raster_format = "png"'}, "output.raster_format", "'asc'"),
    ({"dem.zones": "zones = 3"}, "dem.zones", "[[dem.zones]]"),
    (
        {"dem.zones": "[[dem.zones]]\npolygon = [[0, 0], [1, 1]]"},
        "dem.zones[0].polygon",
        "three points",
    ),
    (
        {"dem.zones": "[[dem.zones]]\npolygon = [[0, 0], [1, 0], [1, 1]]\nsolid_fraction = 0.9"},
        "dem.zones[0].solid_fraction",
        "<= 0.74",
    ),
    ({"ensemble.members": "members = 10"}, "ensemble.members", "unknown key"),
    ({"ensemble.n": "n = 4"}, "ensemble.n", "[ensemble.sample]"),
    (
        {"ensemble.sweep": 'sweep = { "rheology" = [1, 2] }'},
        "ensemble.sweep.rheology",
        "section.key",
    ),
    (
        {"ensemble.sweep": 'sweep = { "output.path" = ["a.nc"] }'},
        "ensemble.sweep.output.path",
        "section.key",
    ),
    ({"ensemble.sweep": 'sweep = { "run.cfl" = [] }'}, "ensemble.sweep.run.cfl", "non-empty"),
    (
        {"ensemble.sample": 'sample = { "run.cfl" = [0.4, 0.2] }'},
        "ensemble.sample.run.cfl",
        "increas",
    ),
    ({"ensemble.sample": 'sample = { "run.cfl" = [0.2, 0.4] }'}, "ensemble.n", "needs n"),
    ({"solver.cfl": "cfl = 0.4"}, "solver", "unknown section"),
]


@pytest.mark.parametrize(("replace", "key", "fragment"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_scene_names_the_key(tmp_path, replace, key, fragment):
    path = write(tmp_path, scene_text(**replace))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert info.value.key == key
    message = str(info.value)
    assert message.startswith(str(path))
    assert fragment in message
    # the message shows the dotted key as [section] key
    section, _, rest = key.partition(".")
    assert f"[{section}]" in message
    if rest:
        assert rest.split(".")[-1] in message


def test_bad_value_message_shows_value_and_expectation(tmp_path):
    path = write(tmp_path, scene_text(**{"release.thickness": "thickness = -1.5"}))
    with pytest.raises(SceneError, match=r"\[release\] thickness = -1.5: expected a number > 0"):
        load_scene(path)


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "nope.toml")


def test_invalid_toml(tmp_path):
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(write(tmp_path, "[terrain\npath = 1"))


def test_relative_paths_are_relative_to_the_scene_file(tmp_path, monkeypatch):
    folder = tmp_path / "scenes"
    folder.mkdir()
    (folder / "dem.asc").write_text(
        "ncols 3\nnrows 3\nxllcenter 0\nyllcenter 0\ncellsize 1\n1 2 3\n4 5 6\n7 8 9\n"
    )
    text = scene_text(
        **{
            "terrain.synthetic": 'path = "dem.asc"',
            "terrain.spacing": "",
            "output.path": 'path = "out/result.nc"',
        }
    )
    path = write(folder, text)
    monkeypatch.chdir(tmp_path)
    scene = load_scene(path)
    assert scene.terrain.path == (folder / "dem.asc").resolve()
    assert scene.output.path == (folder / "out" / "result.nc").resolve()


@pytest.mark.parametrize(
    ("text", "key", "value"),
    [
        ("rheology.friction_coefficient=0.2", ["rheology", "friction_coefficient"], 0.2),
        ("run.order=2", ["run", "order"], 2),
        ("run.stop_at_rest=false", ["run", "stop_at_rest"], False),
        ("output.path=out.nc", ["output", "path"], "out.nc"),
        ('output.path="a b.nc"', ["output", "path"], "a b.nc"),
        (
            "release.polygons=[[[0,0],[1,0],[1,1]]]",
            ["release", "polygons"],
            [[[0, 0], [1, 0], [1, 1]]],
        ),
        ("terrain.profile.width = 4", ["terrain", "profile", "width"], 4),
    ],
)
def test_parse_override(text, key, value):
    assert parse_override(text) == (key, value)


@pytest.mark.parametrize("text", ["novalue", "=3", "a..b=1", "a.b c=1"])
def test_bad_override(text):
    with pytest.raises(SceneError, match="--set"):
        parse_override(text)


def test_overrides_apply_over_the_file(tmp_path):
    path = write(tmp_path, BASE)
    scene = load_scene(path, ["rheology.friction_angle=25", "run.end_time=50", "terrain.slope=35"])
    assert scene.rheology.parameters["friction_angle"] == 25.0
    assert scene.run.end_time == 50.0
    assert scene.terrain.parameters["slope"] == 35.0
    assert scene.overrides == ("rheology.friction_angle=25", "run.end_time=50", "terrain.slope=35")
    with pytest.raises(SceneError) as info:
        load_scene(path, ["rheology.friction_angle=-1"])
    assert info.value.key == "rheology.friction_angle"
    with pytest.raises(SceneError, match="not a table"):
        apply_overrides({"run": {"end_time": 1.0}}, ["run.end_time.x=1"])


def test_config_hash_follows_the_physics_not_the_output(tmp_path):
    path = write(tmp_path, BASE)
    a = load_scene(path)
    b = load_scene(path, ["output.path=elsewhere.nc"])
    c = load_scene(path, ["rheology.friction_angle=21"])
    assert a.config_hash() == b.config_hash()
    assert a.config_hash() != c.config_hash()
    assert len(a.config_hash()) == 64


def test_config_hash_includes_file_contents(tmp_path):
    dem = tmp_path / "dem.asc"
    dem.write_text("ncols 3\nnrows 3\nxllcenter 0\nyllcenter 0\ncellsize 10\n1 2 3\n4 5 6\n7 8 9\n")
    text = scene_text(**{"terrain.synthetic": 'path = "dem.asc"', "terrain.spacing": ""})
    path = write(tmp_path, text)
    first = load_scene(path).config_hash()
    dem.write_text(dem.read_text().replace("9", "10"))
    assert load_scene(path).config_hash() != first


def test_profile_scene(tmp_path):
    text = """
    [terrain.profile]
    x = [0, 50, 100, 200]
    z = [60, 30, 10, 0]
    end_conditions = "clamped"
    end_slopes = [-0.7, 0.0]
    width = 5.0
    spacing = 2.0
    [release]
    interval = [5, 20]
    thickness = 1.0
    [rheology]
    model = "Frictionless"
    [run]
    boundaries = { east = "open", west = "closed" }
    """
    scene = load_scene(write(tmp_path, text))
    p = scene.terrain.profile
    assert p is not None and p.end_slopes == (-0.7, 0.0) and p.width == 5.0
    assert scene.release.interval == (5.0, 20.0)
    assert scene.run.boundaries == {
        "north": "closed",
        "south": "closed",
        "east": "open",
        "west": "closed",
    }


@pytest.mark.parametrize(
    ("profile", "key", "fragment"),
    [
        ("x = [0, 50, 40]\nz = [3, 2, 1]", "terrain.profile.x", "strictly increasing"),
        ("x = [0, 50, 100]\nz = [3, 2]", "terrain.profile.z", "one per x"),
        (
            "x = [0, 50, 100]\nz = [3, 2, 1]\nend_slopes = [0, 0]",
            "terrain.profile.end_slopes",
            "clamped",
        ),
        (
            'x = [0, 50, 100]\nz = [3, 2, 1]\nend_conditions = "free"',
            "terrain.profile.end_conditions",
            "'natural'",
        ),
    ],
)
def test_bad_profile(tmp_path, profile, key, fragment):
    text = (
        f"[terrain.profile]\n{profile}\nwidth = 5.0\nspacing = 2.0\n"
        '[release]\ninterval = [5, 20]\nthickness = 1.0\n[rheology]\nmodel = "Frictionless"\n'
    )
    with pytest.raises(SceneError) as info:
        load_scene(write(tmp_path, text))
    assert info.value.key == key
    assert fragment in str(info.value)


def test_profile_side_walls_cannot_open(tmp_path):
    text = (
        "[terrain.profile]\nx = [0, 100]\nz = [10, 0]\nwidth = 5.0\nspacing = 2.0\n"
        '[release]\ninterval = [5, 20]\nthickness = 1.0\n[rheology]\nmodel = "Frictionless"\n'
        '[run]\nboundaries = { north = "open" }\n'
    )
    with pytest.raises(SceneError, match="north and south sides are its walls"):
        load_scene(write(tmp_path, text))


def test_inflow_tables(tmp_path):
    text = BASE + textwrap.dedent("""
    [[release.inflow]]
    point = [20.0, 50.0]
    time = [0.0, 10.0, 20.0]
    discharge = [0.0, 5.0, 0.0]
    [[release.inflow]]
    segment = [[0.0, 10.0], [0.0, 90.0]]
    time = [0.0, 4.0]
    discharge = [3.0, 3.0]
    """)
    scene = load_scene(write(tmp_path, text))
    first, second = scene.release.inflow
    assert first.point == (20.0, 50.0) and first.volume == pytest.approx(50.0)
    assert second.segment == ((0.0, 10.0), (0.0, 90.0)) and second.volume == pytest.approx(12.0)


@pytest.mark.parametrize(
    ("inflow", "key", "fragment"),
    [
        (
            "point = [1, 2]\ntime = [0, 1]\ndischarge = [1]",
            "release.inflow[0].discharge",
            "at least 2 numbers",
        ),
        (
            "point = [1, 2]\ntime = [0, 1, 2]\ndischarge = [1, 1]",
            "release.inflow[0].discharge",
            "one per time",
        ),
        (
            "point = [1, 2]\ntime = [1, 0]\ndischarge = [1, 1]",
            "release.inflow[0].time",
            "strictly increasing",
        ),
        (
            "point = [1, 2]\ntime = [0, 1]\ndischarge = [-1, 1]",
            "release.inflow[0].discharge",
            ">= 0",
        ),
        ("time = [0, 1]\ndischarge = [1, 1]", "release.inflow[0]", "exactly one of point"),
        ("point = [1]\ntime = [0, 1]\ndischarge = [1, 1]", "release.inflow[0].point", "[x, y]"),
        ("point = [1, 2]\ntime = [0, 1]\ndischarge = [0, 0]", "release.inflow[0].discharge", "> 0"),
    ],
)
def test_bad_inflow(tmp_path, inflow, key, fragment):
    text = BASE + "[[release.inflow]]\n" + inflow + "\n"
    with pytest.raises(SceneError) as info:
        load_scene(write(tmp_path, text))
    assert info.value.key == key
    assert fragment in str(info.value)


def test_release_polygons_from_geojson(tmp_path):
    import json

    ring = [[10, 40], [30, 40], [30, 60], [10, 60], [10, 40]]
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            },
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "MultiPolygon", "coordinates": [[ring], [ring]]},
            },
        ],
    }
    (tmp_path / "rel.geojson").write_text(json.dumps(doc))
    (tmp_path / "rel.json").write_text(json.dumps({"polygons": [ring]}))
    for name, count in (("rel.geojson", 3), ("rel.json", 1)):
        text = scene_text(**{"release.polygons": f'polygons = "{name}"'})
        scene = load_scene(write(tmp_path, text))
        assert len(scene.release.polygons) == count
        assert scene.release.polygons[0][1] == (30.0, 40.0)
    (tmp_path / "bad.json").write_text('{"type": "Point", "coordinates": [0, 0]}')
    with pytest.raises(SceneError, match="not a JSON file of polygons"):
        load_scene(write(tmp_path, scene_text(**{"release.polygons": 'polygons = "bad.json"'})))


def test_parse_scene_from_a_dict():
    scene = parse_scene(
        {
            "terrain": {"synthetic": "flume", "spacing": 1.0},
            "release": {"polygons": [[[1, -1], [5, -1], [5, 1], [1, 1]]], "volume": 10.0},
            "rheology": {
                "model": "Voellmy",
                "friction_coefficient": 0.2,
                "turbulence_coefficient": 500.0,
            },
        },
        overrides=["run.end_time=20"],
    )
    assert scene.run.end_time == 20.0
    assert scene.release.volume == 10.0
    assert scene.source is None and scene.text == ""


def test_synthetic_parameter_combination_is_checked(tmp_path):
    text = scene_text(
        **{
            "terrain.synthetic": 'synthetic = "parabolic_channel"',
            "terrain.spacing": "spacing = 50.0\nparabola_length = 5000.0",
        }
    )
    with pytest.raises(SceneError) as info:
        load_scene(write(tmp_path, text))
    assert info.value.key == "terrain.parabola_length"
    assert "exceeds length" in str(info.value)
    # a default that no longer fits is named with its default
    text = scene_text(**{"terrain.spacing": "spacing = 5.0\nslope_length = 10.0"})
    with pytest.raises(SceneError, match=r"transition_radius.*default 50"):
        load_scene(write(tmp_path, text))


def test_to_dict_is_plain_data(tmp_path):
    import json

    scene = load_scene(write(tmp_path, BASE))
    data = scene.to_dict()
    assert json.loads(json.dumps(data)) == data
    assert data["rheology"] == {"model": "Coulomb", "parameters": {"friction_angle": 20.0}}
    assert np.allclose(data["release"]["polygons"][0][2], [30.0, 60.0])


def test_ensemble_table(tmp_path):
    text = scene_text(
        **{
            "ensemble.sweep": 'sweep = { "rheology.friction_angle" = [20.0, 25.0] }',
            "ensemble.sample": 'sample = { "run.cfl" = [0.2, 0.4] }',
            "ensemble.n": "n = 3",
            "ensemble.seed": "seed = 7",
        }
    )
    scene = load_scene(write(tmp_path, text))
    assert scene.ensemble.sweep == (("rheology.friction_angle", (20.0, 25.0)),)
    assert scene.ensemble.sample == (("run.cfl", (0.2, 0.4)),)
    assert (scene.ensemble.n, scene.ensemble.seed) == (3, 7)
    assert load_scene(write(tmp_path, scene_text())).ensemble is None
