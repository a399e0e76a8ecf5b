"""Candidate DEM zones where the continuum is least trustworthy: :func:`suggest_zones`.

Three reasons are looked for, each a stated, checkable property of the terrain (and,
for constrictions, of a continuum run's footprint):

- **a structure in the path**: every given structure, with a ring of cells around it;
- **a drop steeper than** ``steep_angle``: connected cells whose bed is steeper (the
  depth-averaged theory assumes a bed whose slope changes slowly and a layer thin
  against the bed's radius of curvature; at a cliff neither holds);
- **a constriction**: where the footprint of a continuum run (``flow_thickness``, e.g.
  its peak thickness) is narrower than ``constriction_width`` — there the flow is a few
  cells across, and, at a given grain size, a few grains.

Nothing here runs by default: the user reads the reasons and passes the zones they
accept to :class:`~runout.coupling.CoupledFlow`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage

from runout.coupling.zone import Zone, footprint
from runout.dem.walls import Wall

__all__ = ["ZoneSuggestion", "suggest_zones"]


@dataclass(frozen=True)
class ZoneSuggestion:
    """A candidate zone and why it is suggested."""

    zone: Zone
    reason: str


def _box_polygon(x0: float, x1: float, y0: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def suggest_zones(
    grid,
    structures: Sequence[Wall] = (),
    *,
    steep_angle: float = 50.0,
    flow_thickness: ArrayLike | None = None,
    constriction_width: float | None = None,
    grain_diameter: float = 0.5,
    padding_cells: int = 3,
    min_cells: int = 2,
) -> list[ZoneSuggestion]:
    """Candidate zones, each with its reason (none is used unless the user passes it on).

    Parameters
    ----------
    grid : landlab.RasterModelGrid
        The terrain (``topographic__elevation``).
    structures : sequence of runout.dem.Box or Cylinder
        Structures in the flow's path: each gets a zone around it.
    steep_angle : float
        Beds steeper than this (degrees) are drops.
    flow_thickness : array_like, optional
        At-node thickness of a continuum run (e.g. ``flow__thickness_max``): where its
        footprint (> 1 % of its largest value) is narrower than ``constriction_width``.
    constriction_width : float, optional
        Width (m) below which a footprint is a constriction; default three cells.
    grain_diameter : float
        The suggested zones' grain diameter (m).
    padding_cells : int
        Cells added around each finding.
    min_cells : int
        Smallest finding (cells) reported for drops and constrictions.

    Returns
    -------
    list of ZoneSuggestion
        Sorted as found: structures, drops, constrictions; overlapping findings are
        merged into one zone with both reasons.
    """
    if not (0.0 < steep_angle < 90.0):
        raise ValueError(f"steep_angle must be in (0, 90) degrees, got {steep_angle!r}")
    nr, nc = grid.shape
    dx, dy = float(grid.dx), float(grid.dy)
    xs = np.asarray(grid.x_of_node, dtype=float).reshape(nr, nc)[0]
    ys = np.asarray(grid.y_of_node, dtype=float).reshape(nr, nc)[:, 0]
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=float).reshape(nr, nc)
    core = (np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE).reshape(nr, nc)
    found: list[tuple[np.ndarray, str, tuple]] = []  # (mask, reason, structures)

    def grow(mask: np.ndarray) -> np.ndarray:
        return ndimage.binary_dilation(mask, iterations=padding_cells) & core

    for k, s in enumerate(structures):
        fp = footprint(s)
        if fp is None:
            raise ValueError(f"structure {k}: a Box or Cylinder (a plane has no footprint)")
        cx, cy, hx, hy = fp
        mask = (np.abs(xs[None, :] - cx) <= hx + 0.5 * dx) & (
            np.abs(ys[:, None] - cy) <= hy + 0.5 * dy
        )
        if not np.any(mask & core):
            raise ValueError(f"structure {k} at x = {cx:g}, y = {cy:g} lies off the grid's core")
        found.append(
            (grow(mask), f"structure {k} ({type(s).__name__} at x = {cx:g}, y = {cy:g})", (s,))
        )

    gy, gx = np.gradient(z, dy, dx)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    steep = (slope > steep_angle) & core
    labels, n = ndimage.label(steep)
    for lab in range(1, n + 1):
        cells = labels == lab
        if cells.sum() < min_cells:
            continue
        drop = float(z[cells].max() - z[cells].min())
        reason = (
            f"drop steeper than {steep_angle:g}° (up to {slope[cells].max():.0f}°, "
            f"{int(cells.sum())} cells, {drop:.0f} m high)"
        )
        found.append((grow(cells), reason, ()))

    if flow_thickness is not None:
        h = np.asarray(flow_thickness, dtype=float).reshape(nr, nc)
        h = np.where(np.isfinite(h), h, 0.0)
        wet = (h > 0.01 * h.max()) & core if h.max() > 0 else np.zeros_like(core)
        width = 3.0 * min(dx, dy) if constriction_width is None else float(constriction_width)
        # the footprint's local width: twice the distance to the nearest dry node less
        # one cell (the dry node's half and the node's own half)
        across = 2.0 * ndimage.distance_transform_edt(wet, sampling=(dy, dx)) - min(dx, dy)
        # a constriction: the footprint's medial cells narrower than `width`
        ridge = wet & (across >= ndimage.maximum_filter(across, size=3))
        narrow = ridge & (across < width)
        labels, n = ndimage.label(narrow, structure=np.ones((3, 3)))
        for lab in range(1, n + 1):
            cells = labels == lab
            if cells.sum() < min_cells:
                continue
            w = float(across[cells].min())
            reason = (
                f"constriction {w:.1f} m wide (under {width:g} m; "
                f"{w / grain_diameter:.0f} grains of {grain_diameter:g} m)"
            )
            found.append((grow(cells), reason, ()))

    # merge overlapping findings
    merged: list[list] = []
    for mask, reason, structs in found:
        for m in merged:
            if np.any(m[0] & mask):
                m[0] |= mask
                m[1].append(reason)
                m[2] += structs
                break
        else:
            merged.append([mask.copy(), [reason], tuple(structs)])
    out = []
    for mask, reasons, structs in merged:
        rows, cols = np.nonzero(mask)
        polygon = _box_polygon(
            xs[cols.min()] - 0.5 * dx, xs[cols.max()] + 0.5 * dx,
            ys[rows.min()] - 0.5 * dy, ys[rows.max()] + 0.5 * dy,
        )  # fmt: skip
        zone = Zone(
            polygon=polygon,
            grain_diameter=min(grain_diameter, 0.5 * min(dx, dy)),
            structures=structs,
        )
        out.append(ZoneSuggestion(zone=zone, reason="; ".join(reasons)))
    return out
