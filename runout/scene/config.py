"""The validated scene as frozen dataclasses (one per table of a scene file).

:mod:`runout.scene.schema` parses and checks scene files into these; they can also be
built directly and changed with :func:`dataclasses.replace`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runout.constants import SOLVER_DEFAULTS as D

__all__ = [
    "BOUNDARY_KINDS",
    "SIDES",
    "STRUCTURE_KINDS",
    "DemConfig",
    "EnsembleConfig",
    "InflowConfig",
    "OutputConfig",
    "ProfileConfig",
    "ReleaseConfig",
    "RheologyConfig",
    "RunConfig",
    "Scene",
    "StructureConfig",
    "TerrainConfig",
    "ZoneConfig",
]

STRUCTURE_KINDS = ("box", "cylinder")

BOUNDARY_KINDS = ("open", "closed", "periodic")
SIDES = ("north", "south", "east", "west")


# -- the dataclasses -----------------------------------------------------------------------
@dataclass(frozen=True)
class ProfileConfig:
    """A slope section: points interpolated by a cubic spline, run as a channel of ``width``."""

    x: tuple[float, ...]
    z: tuple[float, ...]
    width: float
    spacing: float
    end_conditions: str = "natural"
    end_slopes: tuple[float, float] | None = None


@dataclass(frozen=True)
class TerrainConfig:
    """``[terrain]``: exactly one of ``path``, ``synthetic`` (+ its parameters) or ``profile``."""

    path: Path | None = None
    synthetic: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    profile: ProfileConfig | None = None
    crs: str | None = None
    coarsen: int = 1


@dataclass(frozen=True)
class InflowConfig:
    """A hydrograph: total volume discharge (m³/s) at ``time`` (s), linear in between."""

    time: tuple[float, ...]
    discharge: tuple[float, ...]
    point: tuple[float, float] | None = None
    segment: tuple[tuple[float, float], tuple[float, float]] | None = None

    @property
    def volume(self) -> float:
        """Volume the hydrograph delivers (m³): the trapezoidal integral."""
        t, q = self.time, self.discharge
        return float(sum(0.5 * (q[i] + q[i + 1]) * (t[i + 1] - t[i]) for i in range(len(t) - 1)))


@dataclass(frozen=True)
class ReleaseConfig:
    """``[release]``: where the material starts (area and amount) and any inflow hydrographs."""

    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    polygons_file: Path | None = None
    mask: Path | None = None
    interval: tuple[float, float] | None = None
    thickness: float | None = None
    thickness_file: Path | None = None
    volume: float | None = None
    inflow: tuple[InflowConfig, ...] = ()


@dataclass(frozen=True)
class RheologyConfig:
    """``[rheology]``: a model of :data:`runout.rheology.MODELS` and its parameters."""

    model: str
    parameters: dict[str, float] = field(default_factory=dict)

    def build(self):
        """The rheology object (validated when the scene was parsed)."""
        from runout.rheology import MODELS

        return MODELS[self.model](**self.parameters)


@dataclass(frozen=True)
class RunConfig:
    """``[run]``: duration, snapshots and solver settings."""

    end_time: float = 300.0
    output_interval: float | None = None
    cfl: float = D.cfl
    order: int = D.order
    wet_threshold: float = D.wet_threshold
    arrival_threshold: float = D.arrival_threshold
    entrainment_coefficient: float = D.entrainment_coefficient
    erodible_thickness: float | None = None
    erodible_thickness_file: Path | None = None
    stop_at_rest: bool = True
    rest_speed: float = D.rest_speed
    stop_energy_fraction: float = D.stop_energy_fraction
    curvature: bool = D.curvature
    seal_deposits: bool = D.seal_deposits
    threads: int | None = None
    boundaries: dict[str, str] = field(default_factory=lambda: dict.fromkeys(SIDES, "open"))

    @property
    def snapshot_interval(self) -> float:
        """``output_interval``, or ``end_time / 50`` when not given (s)."""
        return self.output_interval if self.output_interval is not None else self.end_time / 50.0


@dataclass(frozen=True)
class OutputConfig:
    """``[output]``: the result file and what goes into it and next to it."""

    path: Path | None = None
    fields: tuple[str, ...] = ("flow__thickness", "flow__speed")
    rasters: tuple[str, ...] = ()
    raster_format: str = "asc"
    maps: tuple[str, ...] = ()
    precision: str = "double"
    compression: int = 4


@dataclass(frozen=True)
class EnsembleConfig:
    """``[ensemble]``: the scenarios :class:`runout.hazard.Ensemble` makes of the scene.

    ``sweep`` maps scene keys (``"section.key"``) to the values of a full-factorial
    sweep; ``sample`` maps keys to ``(low, high)`` ranges of an ``n``-point Latin
    hypercube (seeded by ``seed``). A plain run of the scene ignores the table.
    """

    sweep: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    sample: tuple[tuple[str, tuple[float, float]], ...] = ()
    n: int | None = None
    seed: int | None = None


@dataclass(frozen=True)
class StructureConfig:
    """``[[dem.zones.structures]]``: a wall inside a zone, standing on the terrain.

    ``kind`` ``"box"`` (a check dam, a wall: ``half_extents`` along x, y and up) or
    ``"cylinder"`` (a pier: vertical, ``radius``, ``height``); ``center`` is its map
    position ``[x, y]``; its base is the lowest terrain under its footprint.
    """

    kind: str
    center: tuple[float, float]
    half_extents: tuple[float, float, float] | None = None
    radius: float | None = None
    height: float | None = None
    name: str = ""


@dataclass(frozen=True)
class ZoneConfig:
    """``[[dem.zones]]``: one DEM zone (see :class:`runout.coupling.Zone`)."""

    polygon: tuple[tuple[float, float], ...]
    grain_diameter: float = 0.5
    solid_fraction: float = 0.6
    grain_density: float = 2650.0
    margin_cells: int = 2
    carve_margin: float = 0.0
    structures: tuple[StructureConfig, ...] = ()
    name: str = ""


@dataclass(frozen=True)
class DemConfig:
    """``[dem]``: the DEM zones of a coupled run.

    ``enabled = false`` runs the scene continuum-only (its zones ignored);
    ``fluid_density`` (kg/m³, 0: dry grains) enters the zones' bulk density, which must
    equal the rheology's; ``vtk = true`` writes the zones' grains at every snapshot as
    VTK files (for ParaView) into a folder ``<result stem>_vtk`` next to the result.
    """

    zones: tuple[ZoneConfig, ...] = ()
    enabled: bool = True
    fluid_density: float = 0.0
    seed: int = 0
    vtk: bool = False


@dataclass(frozen=True)
class Scene:
    """A validated scene: what to run and where to write it.

    Build one with :func:`load_scene` (from a file), :func:`parse_scene` (from TOML
    text or a dict), or directly from the dataclasses; change one with
    :func:`dataclasses.replace`.
    """

    terrain: TerrainConfig
    release: ReleaseConfig
    rheology: RheologyConfig
    run: RunConfig = field(default_factory=RunConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    ensemble: EnsembleConfig | None = None
    dem: DemConfig | None = None
    name: str = "scene"
    description: str = ""
    source: Path | None = None
    text: str = ""
    overrides: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain JSON-able data (paths as strings)."""

        def plain(value):
            if dataclasses.is_dataclass(value):
                return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
            if isinstance(value, Mapping):
                return {k: plain(v) for k, v in value.items()}
            if isinstance(value, tuple | list):
                return [plain(v) for v in value]
            if isinstance(value, Path):
                return str(value)
            return value

        out = {
            k: plain(getattr(self, k)) for k in ("terrain", "release", "rheology", "run", "output")
        }
        if self.dem is not None:  # (scenes without one keep their hash)
            out["dem"] = plain(self.dem)
        out["scene"] = {"name": self.name, "description": self.description}
        return out

    def config_hash(self) -> str:
        """SHA-256 of the resolved configuration, the input files by content.

        File paths enter by the SHA-256 of the file's bytes and its name, so the hash
        does not depend on where the files live, and changes when a DEM changes.
        The output settings do not enter: the same physics gives the same hash.
        """
        config = self.to_dict()
        del config["output"]
        del config["scene"]

        def files(value):
            if isinstance(value, dict):
                return {k: files(v) for k, v in value.items()}
            if isinstance(value, list):
                return [files(v) for v in value]
            return value

        config = files(config)
        for section, key in (
            ("terrain", "path"),
            ("release", "polygons_file"),
            ("release", "mask"),
            ("release", "thickness_file"),
            ("run", "erodible_thickness_file"),
        ):
            value = config[section][key]
            if value:
                digest = hashlib.sha256(Path(value).read_bytes()).hexdigest()
                config[section][key] = f"{Path(value).name} sha256:{digest}"
        text = json.dumps(config, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
