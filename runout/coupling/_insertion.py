"""Where a grain is born: dropped onto the pile in a column of its cell.

The columns of a cell are a square lattice of spacing ``s`` (the largest grain diameter
times ``1 + GAP``) in the cell's footprint. A grain comes down a column until it would
touch the bed's triangulated surface (the same triangles as
:class:`runout.dem.Heightfield`) or a grain already there (:func:`drop_slots`), so it is
born on the surface of what the zone holds, touching nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["GAP", "MAX_LAYERS", "bed_height", "drop_slots", "largest_overlap"]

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


def drop_slots(
    count: int,
    centre: tuple[float, float],
    cell: tuple[float, float],
    spacing: float,
    radius: float,
    clearance: float,
    bed: tuple[NDArray, float, float, float, float],
    grains: tuple[cKDTree, NDArray, NDArray] | None,
    reach: float,
    rng: np.random.Generator,
    obstacles: Sequence[tuple[float, float, float, float, float]] = (),
) -> NDArray[np.float64]:
    """Up to ``count`` centres (k, 3) in a cell's column, each dropped onto what is there.

    The cell's columns are a square lattice of ``spacing`` (at least the largest
    diameter times ``1 + GAP``; its origin jittered by ``rng``). In each column a grain of
    ``radius`` comes down until it would touch the bed (its centre ``clearance`` above
    it) or a grain already there (its centre ``(r + r_i)(1 + GAP)`` from that grain's);
    grains go to the lowest columns first, one on top of another in the same column, and
    no higher than ``MAX_LAYERS`` spacings above the bed (a fuller column waits). So a
    grain is born touching the surface of the pile, never above it with energy it did not
    have, and overlapping nothing.

    Parameters
    ----------
    grains
        ``(tree, positions, radii)`` of the existing grains, the tree over their map
        positions ``(x, y)``; or None.
    reach
        Horizontal distance within which an existing grain can be under a column: the
        new radius plus the largest existing one.
    obstacles
        Structures as ``(cx, cy, hx, hy, z_top)`` boxes: a column within a radius of one's
        footprint drops onto its top (a grain is never born inside a check dam or a pier).
    """
    if count <= 0:
        return np.zeros((0, 3))
    n_x = max(math.floor(cell[0] / spacing), 1)
    n_y = max(math.floor(cell[1] / spacing), 1)
    free_x = max(cell[0] - n_x * spacing, 0.0)
    free_y = max(cell[1] - n_y * spacing, 0.0)
    ox = centre[0] - 0.5 * cell[0] + 0.5 * spacing + rng.uniform(0.0, free_x)
    oy = centre[1] - 0.5 * cell[1] + 0.5 * spacing + rng.uniform(0.0, free_y)
    gx, gy = np.meshgrid(ox + spacing * np.arange(n_x), oy + spacing * np.arange(n_y))
    gx, gy = gx.ravel(), gy.ravel()
    floor = bed_height(*bed, gx, gy) + clearance
    for cx, cy, hx, hy, z_top in obstacles:
        over = (np.abs(gx - cx) < hx + radius) & (np.abs(gy - cy) < hy + radius)
        floor[over] = np.maximum(floor[over], z_top + radius * (1.0 + 2.0 * GAP))
    top = floor.copy()
    if grains is not None:
        tree, pos, rad = grains
        near = tree.query_ball_point(np.column_stack((gx, gy)), reach, return_sorted=False)
        counts = np.fromiter((len(a) for a in near), dtype=np.int64, count=len(near))
        if counts.sum():
            col = np.repeat(np.arange(gx.size), counts)
            other = np.fromiter(
                (i for a in near for i in a), dtype=np.int64, count=int(counts.sum())
            )
            dh2 = (pos[other, 0] - gx[col]) ** 2 + (pos[other, 1] - gy[col]) ** 2
            s = (radius + rad[other]) * (1.0 + GAP)
            under = dh2 < s * s
            rest = pos[other[under], 2] + np.sqrt(s[under] ** 2 - dh2[under])
            np.maximum.at(top, col[under], rest)
    ceiling = floor + MAX_LAYERS * spacing
    step = 2.0 * radius * (1.0 + GAP)
    out = np.empty((count, 3))
    k = 0
    while k < count:
        j = int(np.argmin(top))
        if top[j] > ceiling[j]:
            break
        out[k] = (gx[j], gy[j], top[j])
        top[j] += step
        k += 1
    return out[:k]


def largest_overlap(positions: NDArray, radii: NDArray, rows: NDArray) -> float:
    """The largest overlap of the grains at ``rows`` with any other grain, as a fraction
    of the smaller radius (0 when none touches): the check of a birth."""
    if len(rows) == 0 or positions.shape[0] < 2:
        return 0.0
    tree = cKDTree(positions)
    worst = 0.0
    near = tree.query_ball_point(positions[rows], 2.0 * float(radii.max()))
    for row, others in zip(rows, near, strict=True):
        others = np.asarray([o for o in others if o != row], dtype=np.int64)
        if others.size == 0:
            continue
        d = np.linalg.norm(positions[others] - positions[row], axis=1)
        gap = (radii[row] + radii[others] - d) / np.minimum(radii[row], radii[others])
        worst = max(worst, float(gap.max()))
    return worst
