"""Parsing the ``[dem]`` section: the DEM zones of a coupled run."""

from __future__ import annotations

from runout.scene.config import STRUCTURE_KINDS, DemConfig, StructureConfig, ZoneConfig
from runout.scene.errors import Table, _is_point

__all__ = ["parse_dem"]

RANDOM_CLOSE_PACKING = 0.74  # as runout.coupling.zone (not imported: it imports the DEM)


def parse_dem(t: Table) -> DemConfig:
    """``[dem]`` with its ``[[dem.zones]]`` and their ``[[dem.zones.structures]]``."""
    t.check_keys({"enabled", "fluid_density", "seed", "vtk", "zones"})
    enabled = t.boolean("enabled", True)
    fluid = t.number("fluid_density", 0.0, minimum=0.0, unit="kg/m³")
    seed = t.integer("seed", 0, minimum=0)
    vtk = t.boolean("vtk", False)
    raw = t.raw("zones")
    if raw is None:
        raw = []
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise t.error("zones", "an array of tables [[dem.zones]]")
    zones = tuple(
        _zone(Table(item, f"dem.zones[{i}]", t.source, t.base_dir)) for i, item in enumerate(raw)
    )
    t.finish()
    return DemConfig(zones=zones, enabled=enabled, fluid_density=fluid, seed=seed, vtk=vtk)


def _zone(z: Table) -> ZoneConfig:
    z.check_keys(
        {"name", "polygon", "grain_diameter", "solid_fraction", "grain_density", "margin_cells",
         "carve_margin", "structures"}
    )  # fmt: skip
    poly = z.raw("polygon")
    if not (isinstance(poly, list) and len(poly) >= 3 and all(map(_is_point, poly))):
        raise z.error(
            "polygon", "at least three points [[x0, y0], [x1, y1], ...] (map coordinates, m)"
        )
    polygon = tuple((float(p[0]), float(p[1])) for p in poly)
    zone = ZoneConfig(
        polygon=polygon,
        grain_diameter=z.number(
            "grain_diameter", 0.5, minimum=0.0, exclusive_minimum=True, unit="m"
        ),
        solid_fraction=z.number(
            "solid_fraction",
            0.6,
            minimum=0.0,
            exclusive_minimum=True,
            maximum=RANDOM_CLOSE_PACKING,
        ),
        grain_density=z.number(
            "grain_density", 2650.0, minimum=0.0, exclusive_minimum=True, unit="kg/m³"
        ),
        margin_cells=z.integer("margin_cells", 2, minimum=1),
        carve_margin=z.number("carve_margin", 0.0, minimum=0.0, unit="m"),
        structures=_structures(z),
        name=z.string("name", "") or "",
    )
    z.finish()
    return zone


def _structures(z: Table) -> tuple[StructureConfig, ...]:
    raw = z.raw("structures")
    if raw is None:
        return ()
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise z.error("structures", "an array of tables [[dem.zones.structures]]")
    out = []
    for i, item in enumerate(raw):
        s = Table(item, f"{z.name}.structures[{i}]", z.source, z.base_dir)
        s.check_keys({"kind", "center", "half_extents", "radius", "height", "name"})
        kind = s.string("kind", required=True, choices=STRUCTURE_KINDS)
        center = s.point("center")
        if center is None:
            raise s.error("center", "its map position [x, y] (m)")
        if kind == "box":
            he = s.numbers("half_extents", min_length=3, minimum=0.0, unit="m")
            if he is None or len(he) != 3 or min(he) <= 0.0:
                raise s.error(
                    "half_extents", "three positive half sizes [along x, along y, up] (m)"
                )
            item_cfg = StructureConfig(
                kind, center, half_extents=tuple(he), name=s.string("name", "") or ""
            )
        else:
            radius = s.number(
                "radius", required=True, minimum=0.0, exclusive_minimum=True, unit="m"
            )
            height = s.number(
                "height", required=True, minimum=0.0, exclusive_minimum=True, unit="m"
            )
            item_cfg = StructureConfig(
                kind, center, radius=radius, height=height, name=s.string("name", "") or ""
            )
        s.finish()
        out.append(item_cfg)
    return tuple(out)
