"""Scene files: TOML validated into frozen dataclasses.

A scene has the tables ``[terrain]``, ``[release]``, ``[rheology]``, ``[run]``,
``[output]``, an optional ``[scene]`` (name and description) and an optional
``[ensemble]`` (the sweep and sample :class:`runout.hazard.Ensemble` makes of it; a
plain run ignores it). ``[dem]`` is reserved for the DEM coupling and refused until
that lands. Every key is checked: a wrong type, a value out of range, a missing file
or an unknown key raises :class:`~runout.scene.errors.SceneError` naming the file,
the key, the value and what was expected. Relative paths are relative to the scene
file. The README's "Scene files" section lists every key and its default.

>>> from runout.scene import parse_scene
>>> scene = parse_scene('''
... [terrain]
... synthetic = "inclined_plane"
... [release]
... polygons = [[[10, 40], [30, 40], [30, 60], [10, 60]]]
... thickness = 2.0
... [rheology]
... model = "Coulomb"
... friction_angle = 20.0
... ''')
>>> scene.run.end_time, scene.rheology.build().name
(300.0, 'Coulomb')
"""

from __future__ import annotations

import copy
import dataclasses
import json
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from runout.constants import SOLVER_DEFAULTS as D
from runout.fields import PEAK_FIELDS, SNAPSHOT_FIELDS
from runout.scene._dem_schema import parse_dem
from runout.scene.config import (
    BOUNDARY_KINDS,
    SIDES,
    EnsembleConfig,
    InflowConfig,
    OutputConfig,
    ProfileConfig,
    ReleaseConfig,
    RheologyConfig,
    RunConfig,
    Scene,
    TerrainConfig,
)
from runout.scene.errors import SceneError, Table, _is_point
from runout.scene.synthetic import GENERATORS, SyntheticParameterError, generator_parameters

__all__ = [
    "RESERVED_SECTIONS",
    "SNAPSHOT_FIELDS",
    "EnsembleConfig",
    "InflowConfig",
    "OutputConfig",
    "ProfileConfig",
    "ReleaseConfig",
    "RheologyConfig",
    "RunConfig",
    "Scene",
    "TerrainConfig",
    "apply_overrides",
    "load_scene",
    "parse_override",
    "parse_scene",
]

RESERVED_SECTIONS: dict[str, str] = {}
"""Sections that later work fills; a scene that has one is refused, not silently run without it."""


# -- overrides ----------------------------------------------------------------------------
def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``"section.key=value"``; the value is read as TOML, else taken as a string.

    >>> parse_override("rheology.friction_coefficient=0.2")
    (['rheology', 'friction_coefficient'], 0.2)
    >>> parse_override("output.path=out.nc")
    (['output', 'path'], 'out.nc')
    """
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise SceneError(f"--set {text!r}: expected section.key=value", source="--set")
    parts = key.split(".")
    if any(not p or not re.fullmatch(r"[A-Za-z0-9_\-]+", p) for p in parts):
        raise SceneError(f"--set {text!r}: {key!r} is not a dotted key", source="--set")
    value = value.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return parts, parsed


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of the raw scene ``data`` with the ``section.key=value`` overrides applied."""
    data = copy.deepcopy(data)
    for text in overrides:
        parts, value = parse_override(text)
        table = data
        for i, part in enumerate(parts[:-1]):
            node = table.setdefault(part, {})
            if not isinstance(node, dict):
                where = ".".join(parts[: i + 1])
                raise SceneError(f"--set {text!r}: {where} is not a table", source="--set")
            table = node
        table[parts[-1]] = value
    return data


# -- parsing ------------------------------------------------------------------------------
def load_scene(path: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The TOML file, or the name of a shipped example (``"demo"``; ``runout examples``
        lists them). A file of that name, if there is one, takes precedence. Relative
        paths inside the file are relative to its folder.
    overrides : sequence of str
        ``"section.key=value"`` settings applied over the file (TOML-typed values);
        paths they give are relative to the scene file too.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        If the file is missing (and the name is no example), is not TOML, or any key
        is wrong.
    """
    from runout.scene.examples import scene_path

    try:
        path = scene_path(path)
    except KeyError as exc:
        raise SceneError(f"no such scene file, and {exc.args[0]}", source=str(path)) from None
    if not path.is_file():
        raise SceneError("scene file not found", source=str(path))
    text = path.read_text(encoding="utf-8")
    return parse_scene(text, base_dir=path.parent.resolve(), source=path, overrides=overrides)


def parse_scene(
    scene: str | Mapping[str, Any],
    *,
    base_dir: str | Path = ".",
    source: str | Path | None = None,
    overrides: Sequence[str] = (),
) -> Scene:
    """Validate a scene given as TOML text or as a dict of tables.

    Parameters
    ----------
    scene : str or mapping
        TOML text, or the parsed tables.
    base_dir : str or Path
        Folder that relative paths are relative to.
    source : str or Path, optional
        The file the scene came from (for messages and the result's attributes).
    overrides : sequence of str
        ``"section.key=value"`` settings applied first.
    """
    label = str(source) if source is not None else "<scene>"
    base = Path(base_dir).resolve()
    if isinstance(scene, str):
        text = scene
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"not valid TOML: {exc}", source=label) from exc
    else:
        data = copy.deepcopy(dict(scene))
        text = ""
    try:
        data = apply_overrides(data, overrides)
    except SceneError as exc:
        raise SceneError(str(exc).partition(": ")[2], source=label) from exc
    return _parse(data, text, base, label, Path(source) if source is not None else None, overrides)


def _parse(data, text, base, label, source, overrides) -> Scene:
    for key, value in data.items():
        if key in RESERVED_SECTIONS:
            raise SceneError(
                f"[{key}] is reserved for {RESERVED_SECTIONS[key]} and not yet supported; "
                "remove the section to run the scene without it",
                key=key,
                source=label,
            )
        if not isinstance(value, dict):
            raise SceneError(
                f"{key} = {value!r}: top-level keys must be tables like [terrain]",
                key=key,
                source=label,
            )
    known = {"scene", "terrain", "release", "rheology", "run", "output", "ensemble", "dem"}
    for key in data:
        if key not in known:
            import difflib

            close = difflib.get_close_matches(key, sorted(known), n=1)
            hint = f" (did you mean [{close[0]}]?)" if close else ""
            raise SceneError(
                f"[{key}]: unknown section{hint}; the sections are "
                + ", ".join(f"[{k}]" for k in sorted(known)),
                key=key,
                source=label,
            )
    for required in ("terrain", "release", "rheology"):
        if required not in data:
            raise SceneError(
                f"[{required}] is missing: {_missing_section_hint(required)} "
                "(`runout examples` lists complete scenes)",
                key=required,
                source=label,
            )

    def table(name):
        return Table(data.get(name, {}), name, label, base)

    meta = table("scene")
    meta.check_keys({"name", "description"})
    name = meta.string("name", source.stem if source else "scene")
    description = meta.string("description", "")
    meta.finish()
    terrain = _terrain(table("terrain"))
    release = _release(table("release"), terrain)
    rheology = _rheology(table("rheology"))
    run = _run(table("run"), terrain)
    output = _output(table("output"), source, name)
    ensemble = _ensemble(table("ensemble")) if "ensemble" in data else None
    dem = parse_dem(table("dem")) if "dem" in data else None
    return Scene(
        terrain=terrain,
        release=release,
        rheology=rheology,
        run=run,
        output=output,
        ensemble=ensemble,
        dem=dem,
        name=name,
        description=description,
        source=source.resolve() if source else None,
        text=text,
        overrides=tuple(overrides),
    )


def _missing_section_hint(section: str) -> str:
    """What a scene must say in a required ``section`` that it left out."""
    if section == "terrain":
        return (
            "give path = a DEM file (ESRI ASCII or GeoTIFF), synthetic = one of "
            + ", ".join(sorted(GENERATORS))
            + ", or profile = a slope section"
        )
    if section == "release":
        return (
            "give where and how much: polygons (or mask) with thickness (or volume), "
            "or [[release.inflow]] hydrographs"
        )
    from runout.rheology import MODELS

    return "give model = one of " + ", ".join(sorted(MODELS)) + " and its parameters"


def _terrain(t: Table) -> TerrainConfig:
    kinds = [k for k in ("path", "synthetic", "profile") if t.has(k)]
    if len(kinds) != 1:
        found = ", ".join(kinds) if kinds else "none of them"
        raise t.fail(
            f"give exactly one of path (a DEM file), synthetic (a generated terrain) or "
            f"profile (a slope section); found {found}"
        )
    common = {"path", "synthetic", "profile", "crs", "coarsen"}
    if kinds[0] == "synthetic" and t.raw("synthetic") in GENERATORS:
        t.check_keys(common | set(generator_parameters(t.raw("synthetic"))))
    elif kinds[0] != "synthetic":
        t.check_keys(common)
    crs = t.string("crs")
    if crs is not None:
        from runout.scene.raster import crs_to_wkt

        try:
            crs_to_wkt(crs, strict=True)  # checked when rasterio is there to check it
        except ValueError as exc:
            raise t.error("crs", "a coordinate reference system such as 'EPSG:31287'") from exc
    factor = t.integer("coarsen", 1, minimum=1)
    if kinds[0] == "path":
        path = t.path("path", what="DEM file")
        t.finish()
        return TerrainConfig(path=path, crs=crs, coarsen=factor)
    if kinds[0] == "synthetic":
        name = t.string("synthetic", choices=sorted(GENERATORS))
        defaults = generator_parameters(name)
        params: dict[str, Any] = {}
        for key, default in defaults.items():
            if not t.has(key):
                continue
            if isinstance(default, bool):
                params[key] = t.boolean(key, default)
            else:
                params[key] = t.number(key, default)
        t.finish(extra=defaults)
        try:  # generating once checks the combination of the parameters
            GENERATORS[name](**params)
        except SyntheticParameterError as exc:
            if exc.parameter in params:
                raise t.error(exc.parameter, f"a valid value: {exc.message}") from exc
            default = defaults.get(exc.parameter)
            raise t.fail(f"{exc.message} (with its default {default!r})", exc.parameter) from exc
        return TerrainConfig(synthetic=name, parameters=params, crs=crs, coarsen=factor)
    p = t.table("profile")
    assert p is not None
    p.check_keys({"x", "z", "width", "spacing", "end_conditions", "end_slopes"})
    x = p.numbers("x", min_length=2, increasing=True, unit="m")
    z = p.numbers("z", min_length=2, unit="m")
    if x is None:
        raise p.error("x", "a list of horizontal distances along the section (m)")
    if z is None:
        raise p.error("z", "a list of elevations (m), one per x")
    if len(z) != len(x):
        raise p.error("z", f"{len(x)} elevations, one per x")
    width = p.number("width", required=True, minimum=0.0, exclusive_minimum=True, unit="m")
    spacing = p.number("spacing", required=True, minimum=0.0, exclusive_minimum=True, unit="m")
    ends = p.string("end_conditions", "natural", choices=("natural", "clamped"))
    slopes = p.numbers("end_slopes", min_length=2)
    if slopes is not None:
        if len(slopes) != 2:
            raise p.error("end_slopes", "two gradients dz/dx [first, last]")
        if ends != "clamped":
            raise p.fail("end_slopes are used only with end_conditions = 'clamped'", "end_slopes")
    if (x[-1] - x[0]) / spacing < 2.0:
        raise p.error("spacing", f"less than half the profile's length ({x[-1] - x[0]:g} m)")
    p.finish()
    t.finish()
    return TerrainConfig(
        profile=ProfileConfig(x, z, width, spacing, ends, slopes), crs=crs, coarsen=factor
    )


def _polygons(t: Table) -> tuple[tuple[tuple[tuple[float, float], ...], ...], Path | None]:
    value = t.raw("polygons")
    expected = (
        "a list of polygons, each a list of at least 3 [x, y] points, e.g. "
        "[[[0, 0], [10, 0], [10, 10]]] (a single polygon needs one more pair of brackets), "
        "or the path of a JSON/GeoJSON file of polygons"
    )
    if value is None:
        return (), None
    if isinstance(value, str):
        path = t.path("polygons", what="release polygon file")
        assert path is not None
        try:
            polygons = _polygons_from_json(json.loads(path.read_text()))
        except (ValueError, KeyError, TypeError) as exc:
            raise t.fail(f"{path}: not a JSON file of polygons ({exc})", "polygons") from exc
        return polygons, path
    if not isinstance(value, list) or not value:
        raise t.error("polygons", expected)
    out = []
    for poly in value:
        if not isinstance(poly, list) or len(poly) < 3 or not all(_is_point(p) for p in poly):
            raise t.error("polygons", expected)
        out.append(tuple((float(p[0]), float(p[1])) for p in poly))
    return tuple(out), None


def _polygons_from_json(doc: Any) -> tuple[tuple[tuple[float, float], ...], ...]:
    """Exterior rings from ``{"polygons": [...]}`` or GeoJSON (Polygon, MultiPolygon, features)."""
    rings: list = []

    def geometry(g):
        if g["type"] == "Polygon":
            rings.append(g["coordinates"][0])
        elif g["type"] == "MultiPolygon":
            rings.extend(p[0] for p in g["coordinates"])
        elif g["type"] == "Feature":
            geometry(g["geometry"])
        elif g["type"] == "FeatureCollection":
            for f in g["features"]:
                geometry(f)
        else:
            raise ValueError(f"unsupported GeoJSON type {g['type']!r}")

    if isinstance(doc, dict) and "polygons" in doc:
        rings = list(doc["polygons"])
    else:
        geometry(doc)
    out = []
    for ring in rings:
        if len(ring) < 3 or not all(_is_point(p[:2]) for p in ring):
            raise ValueError("every polygon needs at least 3 [x, y] points")
        out.append(tuple((float(p[0]), float(p[1])) for p in ring))
    if not out:
        raise ValueError("no polygon in the file")
    return tuple(out)


def _release(t: Table, terrain: TerrainConfig) -> ReleaseConfig:
    t.check_keys({"polygons", "mask", "interval", "thickness", "volume", "inflow"})
    polygons, polygons_file = _polygons(t)
    mask = t.path("mask", what="release mask raster")
    interval = t.numbers("interval", min_length=2, increasing=True, unit="m")
    if interval is not None:
        if len(interval) != 2:
            raise t.error("interval", "[x_start, x_end] along the profile (m)")
        if terrain.profile is None:
            raise t.fail("interval is for profile scenes; use polygons or mask", "interval")
        x0, x1 = terrain.profile.x[0], terrain.profile.x[-1]
        if interval[1] <= x0 or interval[0] >= x1:
            raise t.fail(
                f"[{interval[0]:g}, {interval[1]:g}] lies outside the profile ({x0:g} to {x1:g} m)",
                "interval",
            )
    areas = [k for k, v in (("polygons", polygons), ("mask", mask), ("interval", interval)) if v]
    if len(areas) > 1:
        raise t.fail(f"give one release area, found {', '.join(areas)}")
    thickness = None
    thickness_file = None
    if isinstance(t.raw("thickness"), str):
        thickness_file = t.path("thickness", what="release thickness raster")
    else:
        thickness = t.number("thickness", minimum=0.0, exclusive_minimum=True, unit="m, bed-normal")
    volume = t.number("volume", minimum=0.0, exclusive_minimum=True, unit="m³")
    if thickness is not None and volume is not None:
        raise t.fail("give thickness or volume, not both", "volume")
    inflow = _inflows(t)
    if areas and thickness is None and thickness_file is None and volume is None:
        raise t.fail(f"the release {areas[0]} needs a thickness (m) or a volume (m³)")
    if (thickness is not None or volume is not None) and not areas and thickness_file is None:
        key = "thickness" if thickness is not None else "volume"
        raise t.fail("needs a release area: polygons, mask or (profiles) interval", key)
    if not areas and thickness_file is None and not inflow:
        raise t.fail(
            "nothing is released: give polygons, mask or interval with a thickness or volume, "
            "a thickness raster, or an [[release.inflow]] hydrograph"
        )
    t.finish()
    return ReleaseConfig(
        polygons=polygons,
        polygons_file=polygons_file,
        mask=mask,
        interval=tuple(interval) if interval else None,  # type: ignore[arg-type]
        thickness=thickness,
        thickness_file=thickness_file,
        volume=volume,
        inflow=inflow,
    )


def _inflows(t: Table) -> tuple[InflowConfig, ...]:
    raw = t.raw("inflow")
    if raw is None:
        return ()
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise t.error("inflow", "an array of tables [[release.inflow]]")
    out = []
    for i, item in enumerate(raw):
        f = Table(item, f"release.inflow[{i}]", t.source, t.base_dir)
        f.check_keys({"time", "discharge", "point", "segment"})
        time = f.numbers("time", min_length=2, increasing=True, minimum=0.0, unit="s")
        discharge = f.numbers("discharge", min_length=2, minimum=0.0, unit="m³/s")
        if time is None:
            raise f.error("time", "a list of times (s), strictly increasing")
        if discharge is None:
            raise f.error("discharge", "a list of discharges (m³/s), one per time")
        if len(discharge) != len(time):
            raise f.error("discharge", f"{len(time)} discharges (m³/s), one per time")
        point = f.point("point")
        seg_raw = f.raw("segment")
        segment = None
        if seg_raw is not None:
            if not (
                isinstance(seg_raw, list) and len(seg_raw) == 2 and all(map(_is_point, seg_raw))
            ):
                raise f.error("segment", "two points [[x0, y0], [x1, y1]] (map coordinates, m)")
            segment = tuple((float(p[0]), float(p[1])) for p in seg_raw)
        if (point is None) == (segment is None):
            raise f.fail("give exactly one of point = [x, y] or segment = [[x0, y0], [x1, y1]]")
        if max(discharge) <= 0.0:
            raise f.error("discharge", "a hydrograph with some discharge > 0")
        f.finish()
        out.append(InflowConfig(time, discharge, point, segment))  # type: ignore[arg-type]
    return tuple(out)


def _rheology(t: Table) -> RheologyConfig:
    from runout.rheology import MODELS

    valid = ", ".join(sorted(MODELS))
    model = t.raw("model")
    if model is None:
        raise t.error("model", f"the name of a rheology: one of {valid}")
    if not isinstance(model, str) or model not in MODELS:
        raise t.error("model", f"one of {valid}")
    cls = MODELS[model]
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    t.check_keys({"model", *names})
    required = [
        f.name
        for f in dataclasses.fields(cls)
        if f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING  # type: ignore[misc]
    ]
    params = {}
    for key in names:
        if t.has(key):
            params[key] = t.number(key)
    missing = [k for k in required if k not in params]
    if missing:
        raise t.error(missing[0], f"a number: {model} needs {', '.join(required)}")
    t.finish()
    try:
        cls(**params)
    except ValueError as exc:
        message = str(exc)
        key = next((k for k in names if re.search(rf"\b{k}\b", message)), None)
        if key is None:
            raise t.fail(message) from exc
        raise t.error(key, f"a valid value ({message})") from exc
    return RheologyConfig(model, params)


def _run(t: Table, terrain: TerrainConfig) -> RunConfig:
    t.check_keys(set(RunConfig.__dataclass_fields__) - {"erodible_thickness_file"})
    end_time = t.number(
        "end_time", RunConfig.end_time, minimum=0.0, exclusive_minimum=True, unit="s"
    )
    interval = t.number("output_interval", minimum=0.0, exclusive_minimum=True, unit="s")
    if interval is not None and interval > end_time:
        raise t.error("output_interval", f"an interval <= end_time ({end_time:g} s)")
    cfl = t.number(
        "cfl", D.cfl, minimum=0.0, exclusive_minimum=True, maximum=1.0, unit="Courant number"
    )
    order = t.integer("order", D.order, choices=(1, 2))
    wet = t.number("wet_threshold", D.wet_threshold, minimum=0.0, exclusive_minimum=True, unit="m")
    arrival = t.number(
        "arrival_threshold", D.arrival_threshold, minimum=0.0, exclusive_minimum=True, unit="m"
    )
    entrain = t.number(
        "entrainment_coefficient", D.entrainment_coefficient, minimum=0.0, unit="1/m"
    )
    erodible = None
    erodible_file = None
    if isinstance(t.raw("erodible_thickness"), str):
        erodible_file = t.path("erodible_thickness", what="erodible thickness raster")
    else:
        erodible = t.number("erodible_thickness", minimum=0.0, unit="m")
    if entrain > 0.0 and erodible is None and erodible_file is None:
        raise t.fail(
            "entrainment_coefficient > 0 needs erodible_thickness (m, or a raster)",
            "entrainment_coefficient",
        )
    stop = t.boolean("stop_at_rest", RunConfig.stop_at_rest)
    rest_speed = t.number("rest_speed", D.rest_speed, minimum=0.0, unit="m/s")
    curvature = t.boolean("curvature", D.curvature)
    seal = t.boolean("seal_deposits", D.seal_deposits)
    stop_fraction = t.number(
        "stop_energy_fraction",
        D.stop_energy_fraction,
        minimum=0.0,
        maximum=1.0,
        exclusive_maximum=True,
        unit="(fraction of the peak kinetic energy)",
    )
    threads = t.integer("threads", 0, minimum=0) or None
    boundaries = _boundaries(t, terrain)
    t.finish()
    return RunConfig(
        end_time=end_time,  # type: ignore[arg-type]
        output_interval=interval,
        cfl=cfl,  # type: ignore[arg-type]
        order=order,
        wet_threshold=wet,  # type: ignore[arg-type]
        arrival_threshold=arrival,  # type: ignore[arg-type]
        entrainment_coefficient=entrain,  # type: ignore[arg-type]
        erodible_thickness=erodible,
        erodible_thickness_file=erodible_file,
        stop_at_rest=stop,
        rest_speed=rest_speed,  # type: ignore[arg-type]
        stop_energy_fraction=stop_fraction,  # type: ignore[arg-type]
        curvature=curvature,
        seal_deposits=seal,
        threads=threads,
        boundaries=boundaries,
    )


def _boundaries(t: Table, terrain: TerrainConfig) -> dict[str, str]:
    profile = terrain.profile is not None
    default = dict.fromkeys(SIDES, "open")
    if profile:
        default.update(north="closed", south="closed")
    raw = t.raw("boundaries")
    if raw is None:
        return default
    if isinstance(raw, str):
        if raw not in BOUNDARY_KINDS:
            raise t.error("boundaries", f"one of {', '.join(map(repr, BOUNDARY_KINDS))} or a table")
        sides = dict.fromkeys(SIDES, raw)
        if profile:
            sides.update(north="closed", south="closed")
    else:
        b = Table(raw, "run.boundaries", t.source, t.base_dir)
        sides = {s: b.string(s, default[s], choices=BOUNDARY_KINDS) for s in SIDES}
        b.finish()
        if profile and (sides["north"] != "closed" or sides["south"] != "closed"):
            raise t.fail(
                "a profile scene is a channel: its north and south sides are its walls "
                "(closed); set only east and west",
                "boundaries",
            )
    for a, b_ in (("north", "south"), ("east", "west")):
        if (sides[a] == "periodic") != (sides[b_] == "periodic"):
            raise t.error("boundaries", f"{a} and {b_} both periodic or neither", raw)
    return sides


def _output(t: Table, source: Path | None, name: str) -> OutputConfig:
    t.check_keys(OutputConfig.__dataclass_fields__)
    path = t.path("path", must_exist=False, what="result file")
    if path is not None and path.suffix.lower() != ".nc":
        raise t.error("path", "a netCDF file name ending in .nc")
    fields = _names(t, "fields", SNAPSHOT_FIELDS, ("flow__thickness", "flow__speed"))
    rasters = _names(t, "rasters", PEAK_FIELDS, ())
    raster_format = t.string("raster_format", "asc", choices=("asc", "tif"))
    maps = _names(t, "maps", PEAK_FIELDS, ())
    precision = t.string("precision", "double", choices=("double", "single"))
    compression = t.integer("compression", 4, choices=range(0, 10))
    t.finish()
    return OutputConfig(
        path=path,
        fields=fields,
        rasters=rasters,
        raster_format=raster_format,  # type: ignore[arg-type]
        maps=maps,
        precision=precision,  # type: ignore[arg-type]
        compression=compression,
    )


def _names(t: Table, key: str, allowed: Sequence[str], default: tuple[str, ...]) -> tuple[str, ...]:
    value = t.raw(key)
    if value is None:
        return default
    expected = "a list of names from " + ", ".join(allowed)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise t.error(key, expected)
    for v in value:
        if v not in allowed:
            raise t.error(key, expected, v)
    return tuple(dict.fromkeys(value))


ENSEMBLE_SECTIONS = ("terrain", "release", "rheology", "run")
"""The sections whose keys an ``[ensemble]`` may vary."""


def _scene_key(t: Table, table: str, key: str) -> str:
    section, _, name = key.partition(".")
    if section not in ENSEMBLE_SECTIONS or not name:
        raise t.fail(
            f"{key!r}: a scene key 'section.key' of "
            + ", ".join(f"[{s}]" for s in ENSEMBLE_SECTIONS)
            + ' (quote it in TOML: "rheology.friction_coefficient" = ...)',
            f"{table}.{key}",
        )
    return key


def _ensemble(t: Table) -> EnsembleConfig:
    t.check_keys({"sweep", "sample", "n", "seed"})
    sweep: list[tuple[str, tuple[Any, ...]]] = []
    table = t.table("sweep")
    if table is not None:
        for key, values in table.data.items():
            _scene_key(t, "sweep", key)
            if not isinstance(values, list) or not values:
                raise table.error(key, "a non-empty list of values", values)
            sweep.append((key, tuple(values)))
            table.raw(key)
    sample: list[tuple[str, tuple[float, float]]] = []
    table = t.table("sample")
    if table is not None:
        for key in list(table.data):
            _scene_key(t, "sample", key)
            bounds = table.numbers(key, min_length=2, increasing=True)
            if bounds is None or len(bounds) != 2:
                raise table.error(key, "[low, high] with low < high")
            sample.append((key, (float(bounds[0]), float(bounds[1]))))
    n = t.integer("n", None, minimum=1)  # type: ignore[arg-type]
    seed = t.integer("seed", None, minimum=0)  # type: ignore[arg-type]
    if sample and n is None:
        raise t.fail("a sample needs n, the number of Latin-hypercube points", "n")
    if n is not None and not sample:
        raise t.fail("n is the number of sample points; give a [ensemble.sample]", "n")
    if not sweep and not sample:
        raise t.fail("give a [ensemble.sweep] or a [ensemble.sample] (or both)")
    t.finish()
    return EnsembleConfig(sweep=tuple(sweep), sample=tuple(sample), n=n, seed=seed)
