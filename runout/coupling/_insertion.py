"""Where a grain is born: free slots in a cell's column above the terrain.

The slots of a cell are a square lattice of spacing ``s`` (the largest grain diameter
times ``1 + GAP``) in the cell's footprint, in layers from the bed up; a slot's centre is
its clearance above the bed's triangulated surface (the same triangles as
:class:`runout.dem.Heightfield`), so that a grain born there touches neither the bed nor
another grain. Slots are taken lowest layer first; a slot is free when no existing
grain's centre is nearer than the two radii.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["GAP", "MAX_LAYERS", "bed_height", "free_slots"]

GAP = 0.02
"""Clearance between born grains, and between a grain and the bed, as a fraction of the
diameter."""

MAX_LAYERS = 12
"""Layers of slots per cell: a cell whose column is full defers its births."""


def bed_height(z: NDArray, x0: float, y0: float, dx: float, dy: float, x, y) -> NDArray:
    """Height of the triangulated bed at map points (SW–NE diagonals, as the heightfield).

    ``z`` is (nrows, ncols) of nodes at ``x0 + i dx``, ``y0 + j dy``.
    """
    nr, nc = z.shape
    fx = (np.asarray(x, dtype=float) - x0) / dx
    fy = (np.asarray(y, dtype=float) - y0) / dy
    i = np.clip(np.floor(fx).astype(np.int64), 0, nc - 2)
    j = np.clip(np.floor(fy).astype(np.int64), 0, nr - 2)
    u = fx - i
    v = fy - j
    z00 = z[j, i]
    z10 = z[j, i + 1]
    z01 = z[j + 1, i]
    z11 = z[j + 1, i + 1]
    lower = u >= v  # the triangle (00, 10, 11)
    return np.where(
        lower,
        z00 + u * (z10 - z00) + v * (z11 - z10),
        z00 + v * (z01 - z00) + u * (z11 - z01),
    )


def free_slots(
    count: int,
    centre: tuple[float, float],
    cell: tuple[float, float],
    spacing: float,
    clearance: float,
    bed: tuple[NDArray, float, float, float, float],
    tree: cKDTree | None,
    reach: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Up to ``count`` free slot centres (k, 3) in a cell's column, lowest first.

    Parameters
    ----------
    centre, cell
        The cell's centre and size (m).
    spacing
        Lattice spacing (m), at least the largest diameter.
    clearance
        Height of a slot's centre above the bed (m): the radius over the cosine of the
        steepest slope near the cell, plus the gap.
    bed
        ``(z, x0, y0, dx, dy)`` of the terrain window.
    tree
        Existing grains' centres, or None.
    reach
        A slot is taken when no existing centre is nearer than this (m).
    rng
        Jitters the lattice's origin in the cell (so that columns do not stack grains on
        a crystal).
    """
    if count <= 0:
        return np.zeros((0, 3))
    n_x = max(math.floor(cell[0] / spacing), 1)
    n_y = max(math.floor(cell[1] / spacing), 1)
    free_x = cell[0] - n_x * spacing
    free_y = cell[1] - n_y * spacing
    ox = centre[0] - 0.5 * cell[0] + 0.5 * spacing + rng.uniform(0.0, free_x)
    oy = centre[1] - 0.5 * cell[1] + 0.5 * spacing + rng.uniform(0.0, free_y)
    gx, gy = np.meshgrid(ox + spacing * np.arange(n_x), oy + spacing * np.arange(n_y))
    gx, gy = gx.ravel(), gy.ravel()
    base = bed_height(*bed, gx, gy) + clearance
    taken: list[NDArray] = []
    found = 0
    for layer in range(MAX_LAYERS):
        pts = np.column_stack((gx, gy, base + layer * spacing))
        if tree is not None and tree.n > 0:
            dist, _ = tree.query(pts, k=1, distance_upper_bound=reach)
            pts = pts[~(dist < reach)]
        if pts.shape[0]:
            take = pts[: count - found]
            taken.append(take)
            found += take.shape[0]
        if found >= count:
            break
    return np.concatenate(taken) if taken else np.zeros((0, 3))
