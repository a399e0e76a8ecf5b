"""Internal padded rasters of a landlab grid: status, ghosts, geometry.

The solver works on rasters of shape ``(nrows + 4, ncols + 4)``: landlab node
``(r, c)`` (rows south-first) sits at ``(r + 2, c + 2)``; the two outer rings are a
halo that only looped boundaries fill. Perimeter and other non-core nodes act as
ghosts: closed nodes are walls, fixed-value/fixed-gradient nodes are open outflow
boundaries (zero-gradient, outflow only), looped nodes copy their periodic image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from landlab import NodeStatus, RasterModelGrid

from runout.depthavg._geometry import (
    bed_curvature,
    bend_flags,
    cell_geometry,
    copy_ghost_geometry,
    face_beds,
)
from runout.depthavg._reconstruct import CLOSED, CORE, LOOPED, OPEN

PAD = 2


@dataclass
class Layout:
    """Padded rasters describing a grid for the kernels."""

    nrows: int
    ncols: int
    status: np.ndarray  # int8 (NY, NX)
    ghosts: tuple  # (gj, gi, sj, si, gtype, nj, ni) int64 arrays
    periodic_x: bool
    periodic_y: bool

    @property
    def shape(self) -> tuple[int, int]:
        return self.nrows + 2 * PAD, self.ncols + 2 * PAD

    def to_internal(self, node_values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Padded raster of a node field (halo filled with ``fill``)."""
        out = np.full(self.shape, fill, dtype=np.float64)
        out[PAD:-PAD, PAD:-PAD] = np.asarray(node_values, dtype=np.float64).reshape(
            self.nrows, self.ncols
        )
        return out

    def to_nodes(self, raster: np.ndarray) -> np.ndarray:
        """Node-ordered copy of the interior of a padded raster."""
        return raster[PAD:-PAD, PAD:-PAD].reshape(-1).copy()

    def fill_halo(self, raster: np.ndarray) -> None:
        """Copy looped images into ghost and halo cells of a static raster (e.g. z)."""
        gj, gi, sj, si, gtype, _, _ = self.ghosts
        looped = gtype == LOOPED
        raster[gj[looped], gi[looped]] = raster[sj[looped], si[looped]]


def _status_codes(grid: RasterModelGrid) -> np.ndarray:
    s = np.asarray(grid.status_at_node).reshape(grid.shape)
    codes = np.full(s.shape, CLOSED, dtype=np.int8)
    codes[s == NodeStatus.CORE] = CORE
    codes[(s == NodeStatus.FIXED_VALUE) | (s == NodeStatus.FIXED_GRADIENT)] = OPEN
    codes[s == NodeStatus.LOOPED] = LOOPED
    return codes


def build_layout(grid: RasterModelGrid) -> Layout:
    """Status raster and ghost table of a landlab raster grid."""
    nrows, ncols = grid.shape
    codes = _status_codes(grid)
    NY, NX = nrows + 2 * PAD, ncols + 2 * PAD
    st = np.full((NY, NX), CLOSED, dtype=np.int8)
    st[PAD:-PAD, PAD:-PAD] = codes
    periodic_x = bool(np.any(codes[:, 0] == LOOPED) or np.any(codes[:, -1] == LOOPED))
    periodic_y = bool(np.any(codes[0, :] == LOOPED) or np.any(codes[-1, :] == LOOPED))

    ghosts: list[tuple[int, int, int, int, int, int, int]] = []
    core = st == CORE
    # open (and looped) ghosts adjacent to core nodes
    for jg, ig in zip(*np.nonzero((st == OPEN) | (st == LOOPED)), strict=True):
        for dj, di in ((0, -1), (0, 1), (-1, 0), (1, 0)):
            sj, si = jg + dj, ig + di
            if core[sj, si]:
                if st[jg, ig] == OPEN:
                    ghosts.append((jg, ig, sj, si, OPEN, -dj, -di))
                break
    if periodic_x or periodic_y:
        period_c, period_r = ncols - 2, nrows - 2
        for jg in range(NY):
            for ig in range(NX):
                r, c = jg - PAD, ig - PAD
                rr, cc = r, c
                if periodic_x:
                    cc = 1 + (c - 1) % period_c
                if periodic_y:
                    rr = 1 + (r - 1) % period_r
                if (rr, cc) == (r, c) or not (0 <= rr < nrows and 0 <= cc < ncols):
                    continue
                if codes[rr, cc] != CORE:
                    continue
                inside = 0 <= r < nrows and 0 <= c < ncols
                if inside and codes[r, c] not in (LOOPED,):
                    continue
                st[jg, ig] = LOOPED
                ghosts.append((jg, ig, rr + PAD, cc + PAD, LOOPED, 0, 0))
    table = np.array(ghosts, dtype=np.int64).reshape(-1, 7)
    return Layout(
        nrows=nrows,
        ncols=ncols,
        status=st,
        ghosts=tuple(np.ascontiguousarray(table[:, k]) for k in range(7)),
        periodic_x=periodic_x,
        periodic_y=periodic_y,
    )


@dataclass
class Geometry:
    """Bed rasters of the kernels.

    ``zfx`` and ``zfy`` hold per X and Y face the continuous and the hydrostatic face
    bed (first axis: two planes, so that the face loops read them contiguously; see
    :func:`~runout.depthavg._geometry.face_beds`). ``hxx, hxy, hyy`` are the second
    derivatives of the bed (1/m; :func:`~runout.depthavg._geometry.bed_curvature`),
    ``bent`` flags the cells whose gradient differs from a neighbour's
    (:func:`~runout.depthavg._geometry.bend_flags`).
    """

    z: np.ndarray
    c2: np.ndarray
    cth: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    zfx: np.ndarray
    zfy: np.ndarray
    hxx: np.ndarray
    hxy: np.ndarray
    hyy: np.ndarray
    bent: np.ndarray

    def as_tuple(self, status: np.ndarray) -> tuple:
        return (
            self.z, self.c2, self.cth, self.gx, self.gy, self.zfx, self.zfy, status,
            self.hxx, self.hxy, self.hyy, self.bent,
        )  # fmt: skip


def build_geometry(layout: Layout, elevation: np.ndarray, dx: float, dy: float) -> Geometry:
    """Face beds, bed gradients and cos²θ from node elevations."""
    st = layout.status
    z = layout.to_internal(
        np.where(
            st[PAD:-PAD, PAD:-PAD] == CLOSED,
            0.0,
            np.asarray(elevation).reshape(layout.nrows, layout.ncols),
        )
    )
    layout.fill_halo(z)
    gj, gi, sj, si, gtype, _, _ = layout.ghosts
    open_ghost = gtype == OPEN
    # an open ghost extends its neighbour flat: with the same bed, depth and surface it
    # can only take what flows out, never push material in
    z[gj[open_ghost], gi[open_ghost]] = z[sj[open_ghost], si[open_ghost]]
    NY, NX = z.shape
    c2 = np.ones((NY, NX))
    cth = np.ones((NY, NX))
    gx = np.zeros((NY, NX))
    gy = np.zeros((NY, NX))
    zfx = np.zeros((2, NY, NX - 1))
    zfy = np.zeros((2, NY - 1, NX))
    face_beds(z, st, zfx, zfy, 0, NY)
    cell_geometry(z, st, float(dx), float(dy), c2, cth, gx, gy, 0, NY)
    # every ghost (open or looped) takes its image's geometry: a ghost's own
    # neighbours differ from its image's where an edge meets a wall, and the two faces
    # of a looped pair must see the same cells
    copy_ghost_geometry((c2, cth, gx, gy), layout.ghosts, 0, NY)
    hxx, hxy, hyy = (np.zeros((NY, NX)) for _ in range(3))
    bed_curvature(gx, gy, st, float(dx), float(dy), hxx, hxy, hyy, 0, NY)
    copy_ghost_geometry((hxx, hxy, hyy), layout.ghosts, 0, NY)
    bent = np.zeros((NY, NX), dtype=np.uint8)
    bend_flags(gx, gy, bent, 0, NY)
    return Geometry(
        z=z, c2=c2, cth=cth, gx=gx, gy=gy, zfx=zfx, zfy=zfy, hxx=hxx, hxy=hxy, hyy=hyy,
        bent=bent,
    )  # fmt: skip


def bed_surface_area(grid: RasterModelGrid) -> np.ndarray:
    """Bed (surface) area of each node's cell, ``dx·dy·sqrt(1 + |∇z|²)`` (m²).

    The gradient is the one the solver uses (central differences, one-sided next to
    closed nodes), so that ``flow__thickness × bed_surface_area`` summed over core
    nodes equals :meth:`DepthAveragedFlow.total_volume`. Closed nodes get 0.
    """
    layout = build_layout(grid)
    geometry = build_geometry(layout, grid.at_node["topographic__elevation"], grid.dx, grid.dy)
    area = grid.dx * grid.dy / layout.to_nodes(geometry.cth)
    area[layout.to_nodes(layout.status.astype(np.float64)) == CLOSED] = 0.0
    return area
