"""Bed geometry of the depth-averaged solver: face beds, gradients, cos²θ, curvature.

Computed once from the elevation (and again where entrainment lowers the bed), on the
internal padded raster; every ghost takes its image's values
(:func:`copy_ghost_geometry`).
"""

from __future__ import annotations

import math

from numba import njit

from runout.depthavg._reconstruct import CLOSED, bed_at_face


@njit(cache=True)
def face_beds(z, st, zfx, zfy, j0, j1):
    """Beds at the X and Y faces of rows ``j0 <= j < j1``.

    ``[0]``: the continuous bed at the face (a wall takes the open side's);
    ``[1]``: the hydrostatic face bed, the higher of the two cells' limited linear
    beds at the face (:func:`~runout.depthavg._reconstruct.bed_at_face`). Both are
    static (rebuilt where entrainment lowers the bed), so the face loops only read them.
    """
    NY, NX = z.shape
    for j in range(j0, j1):
        for i in range(NX - 1):
            im, ip = max(i - 1, 0), min(i + 2, NX - 1)
            za, zb, zm, zp = z[j, i], z[j, i + 1], z[j, im], z[j, ip]
            sa, sb, sm, sp = st[j, i], st[j, i + 1], st[j, im], st[j, ip]
            zfx[0, j, i] = _continuous_face_bed(za, sa, zb, sb)
            zfx[1, j, i] = max(
                bed_at_face(za, sa, zm, sm, zb, sb, 1), bed_at_face(zb, sb, za, sa, zp, sp, -1)
            )
        if j + 1 < NY:
            jm, jp = max(j - 1, 0), min(j + 2, NY - 1)
            for i in range(NX):
                za, zb, zm, zp = z[j, i], z[j + 1, i], z[jm, i], z[jp, i]
                sa, sb, sm, sp = st[j, i], st[j + 1, i], st[jm, i], st[jp, i]
                zfy[0, j, i] = _continuous_face_bed(za, sa, zb, sb)
                zfy[1, j, i] = max(
                    bed_at_face(za, sa, zm, sm, zb, sb, 1), bed_at_face(zb, sb, za, sa, zp, sp, -1)
                )


@njit(cache=True)
def _continuous_face_bed(z0, s0, z1, s1):
    """Mean bed of two cells; next to a wall, the open side's bed."""
    a, b = s0 == CLOSED, s1 == CLOSED
    if a and not b:
        return z1
    if b and not a:
        return z0
    return 0.5 * (z0 + z1)


@njit(cache=True)
def cell_geometry(z, st, dx, dy, c2, cth, gx, gy, j0, j1):
    """Bed gradient and cos²θ of the cells of rows ``j0 <= j < j1``.

    Central differences, one-sided next to closed nodes.
    """
    NY, NX = z.shape
    for j in range(max(j0, 1), min(j1, NY - 1)):
        for i in range(1, NX - 1):
            if st[j, i] == CLOSED:
                continue
            w, e = st[j, i - 1] != CLOSED, st[j, i + 1] != CLOSED
            if w and e:
                sx = (z[j, i + 1] - z[j, i - 1]) / (2.0 * dx)
            elif e:
                sx = (z[j, i + 1] - z[j, i]) / dx
            elif w:
                sx = (z[j, i] - z[j, i - 1]) / dx
            else:
                sx = 0.0
            s, n = st[j - 1, i] != CLOSED, st[j + 1, i] != CLOSED
            if s and n:
                sy = (z[j + 1, i] - z[j - 1, i]) / (2.0 * dy)
            elif n:
                sy = (z[j + 1, i] - z[j, i]) / dy
            elif s:
                sy = (z[j, i] - z[j - 1, i]) / dy
            else:
                sy = 0.0
            gx[j, i] = sx
            gy[j, i] = sy
            c2[j, i] = 1.0 / (1.0 + sx * sx + sy * sy)
            cth[j, i] = math.sqrt(c2[j, i])


@njit(cache=True)
def copy_ghost_geometry(arrays, ghosts, j0, j1):
    """Every ghost of rows ``j0 <= j < j1`` takes its image's values of ``arrays``
    (a tuple of float rasters: cos²θ, cosθ and the bed gradient, or the curvature)."""
    gj, gi, sj, si = ghosts[0], ghosts[1], ghosts[2], ghosts[3]
    for k in range(gj.size):
        if gj[k] < j0 or gj[k] >= j1:
            continue
        for a in arrays:
            a[gj[k], gi[k]] = a[sj[k], si[k]]


@njit(cache=True)
def _difference(a, b, sa, sb, spacing):
    """Centred difference of a cell's neighbours ``a`` (behind) and ``b`` (ahead) of
    status ``sa, sb``, divided by the distance between them; one-sided (from the cell's
    own value, passed as the closed side) next to a closed node."""
    if sa != CLOSED and sb != CLOSED:
        return (b - a) / (2.0 * spacing)
    return (b - a) / spacing


@njit(cache=True)
def bed_curvature(gx, gy, st, dx, dy, hxx, hxy, hyy, j0, j1):
    """Second derivatives of the bed, rows ``j0 <= j < j1``, from the bed gradient.

    Centred differences of the cell gradients of :func:`cell_geometry` (one-sided
    next to closed nodes, zero between two closed ones): the stencil spans two cells
    on each side, ``z_xx ≈ (z[i+2] − 2 z[i] + z[i−2]) / (2 dx)²``, which smooths the
    noise of a DEM over 4 cells (20 m at 5 m) while resolving bends of larger radius.
    ``hxy`` is the mean of the two mixed differences.
    """
    NY, NX = gx.shape
    for j in range(max(j0, 1), min(j1, NY - 1)):
        for i in range(1, NX - 1):
            if st[j, i] == CLOSED:
                continue
            sw, se, ss, sn = st[j, i - 1], st[j, i + 1], st[j - 1, i], st[j + 1, i]
            if sw == CLOSED and se == CLOSED:
                xx, yx = 0.0, 0.0
            else:
                w = gx[j, i] if sw == CLOSED else gx[j, i - 1]
                e = gx[j, i] if se == CLOSED else gx[j, i + 1]
                xx = _difference(w, e, sw, se, dx)
                w = gy[j, i] if sw == CLOSED else gy[j, i - 1]
                e = gy[j, i] if se == CLOSED else gy[j, i + 1]
                yx = _difference(w, e, sw, se, dx)
            if ss == CLOSED and sn == CLOSED:
                yy, xy = 0.0, 0.0
            else:
                s = gy[j, i] if ss == CLOSED else gy[j - 1, i]
                n = gy[j, i] if sn == CLOSED else gy[j + 1, i]
                yy = _difference(s, n, ss, sn, dy)
                s = gx[j, i] if ss == CLOSED else gx[j - 1, i]
                n = gx[j, i] if sn == CLOSED else gx[j + 1, i]
                xy = _difference(s, n, ss, sn, dy)
            hxx[j, i] = xx
            hyy[j, i] = yy
            hxy[j, i] = 0.5 * (xy + yx)


@njit(cache=True)
def bend_flags(gx, gy, bent, j0, j1):
    """1 where a cell's bed gradient differs from one of its four neighbours' (0 on a
    plane), rows ``j0 <= j < j1``: the re-projection of the inflow only runs there."""
    NY, NX = gx.shape
    for j in range(max(j0, 1), min(j1, NY - 1)):
        for i in range(1, NX - 1):
            a, b = gx[j, i], gy[j, i]
            same = (
                gx[j, i - 1] == a and gy[j, i - 1] == b
                and gx[j, i + 1] == a and gy[j, i + 1] == b
                and gx[j - 1, i] == a and gy[j - 1, i] == b
                and gx[j + 1, i] == a and gy[j + 1, i] == b
            )  # fmt: skip
            bent[j, i] = 0 if same else 1
