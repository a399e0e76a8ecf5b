"""The zones of a scene's ``[dem]`` section, placed on its terrain."""

from __future__ import annotations

import numpy as np

from runout.coupling.zone import Zone, carved_elevation
from runout.dem.walls import Box, Cylinder, Wall

__all__ = ["structures_from_config", "zones_from_config"]


def _wall(cfg, base: float) -> Wall:
    cx, cy = cfg.center
    if cfg.kind == "box":
        hx, hy, hz = cfg.half_extents
        return Box(center=(cx, cy, base + hz), half_extents=(hx, hy, hz))
    h = cfg.height
    return Cylinder(
        center=(cx, cy, base + 0.5 * h),
        radius=cfg.radius,
        axis=(0.0, 0.0, 1.0),
        half_length=0.5 * h,
    )


def structures_from_config(configs, grid, carve_margin: float) -> tuple[Wall, ...]:
    """:class:`~runout.scene.config.StructureConfig` as DEM walls standing on the terrain
    with the structures carved out: each one's base is the lowest carved terrain under
    its footprint."""
    if not configs:
        return ()
    provisional = [_wall(c, 0.0) for c in configs]  # footprints only
    z = carved_elevation(grid, provisional, carve_margin)
    x, y = np.asarray(grid.x_of_node), np.asarray(grid.y_of_node)
    walls = []
    for cfg in configs:
        cx, cy = cfg.center
        hx, hy = cfg.half_extents[:2] if cfg.kind == "box" else (cfg.radius, cfg.radius)
        under = (np.abs(x - cx) <= hx) & (np.abs(y - cy) <= hy)
        if not under.any():
            under = np.zeros_like(under)
            under[int(np.argmin((x - cx) ** 2 + (y - cy) ** 2))] = True
        walls.append(_wall(cfg, float(z[under].min())))
    return tuple(walls)


def zones_from_config(dem, grid) -> list[Zone]:
    """The :class:`Zone` objects of a :class:`~runout.scene.config.DemConfig`."""
    return [
        Zone(
            polygon=z.polygon,
            grain_diameter=z.grain_diameter,
            solid_fraction=z.solid_fraction,
            grain_density=z.grain_density,
            structures=structures_from_config(z.structures, grid, z.carve_margin),
            margin_cells=z.margin_cells,
            carve_margin=z.carve_margin,
            name=z.name or f"zone {k}",
        )
        for k, z in enumerate(dem.zones)
    ]
