"""Sphere contacts with a triangulated raster heightfield (Numba).

Each raster cell with lower-left node ``(r, c)`` is split along its SW–NE diagonal into
``T0 = (v00, v10, v11)`` and ``T1 = (v00, v11, v01)`` (``v_ab`` = node ``(r + b, c + a)``).
For every triangle near the sphere the closest point is found with Ericson's
Voronoi-region method (Real-Time Collision Detection, §5.1.5), which also says on which
*feature* it lies: the face interior, one of the three edges or one of the three vertices.

A contact is kept when the closest point is a **local minimum of the distance over the whole
surface**. Because the squared distance is convex on each triangle, a point on an edge or a
vertex is a local minimum exactly when every triangle containing that feature has its own
closest point on the same feature; face points always are. Among the triangles sharing a
feature the one with the lowest index reports it, so a contact on a shared edge or vertex
is counted once. This gives one contact on a flat or convex surface wherever the sphere
is (face, edge or vertex — no double forces across triangle boundaries, no missed
contacts at vertices) and one contact per side in a trough narrower than the sphere.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["closest_point_triangle", "heightfield_contacts"]

# feature codes returned with the closest point
F_FACE = 0
F_VA = 1
F_VB = 2
F_VC = 3
F_AB = 4
F_BC = 5
F_CA = 6


@njit(cache=True, error_model="numpy")
def closest_point_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle ABC to P and the feature it lies on.

    Returns ``(qx, qy, qz, feature)`` with feature one of F_FACE, F_VA, F_VB, F_VC, F_AB,
    F_BC, F_CA.
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, F_VA
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, F_VB
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz, F_AB
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, F_VC
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz, F_CA
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz), F_BC
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return (
        ax + abx * v + acx * w,
        ay + aby * v + acy * w,
        az + abz * v + acz * w,
        F_FACE,
    )


@njit(cache=True, error_model="numpy")
def _tri_nodes(r, c, t, ncols):
    n00 = r * ncols + c
    n10 = n00 + 1
    n11 = n00 + ncols + 1
    n01 = n00 + ncols
    if t == 0:
        return n00, n10, n11
    return n00, n11, n01


@njit(cache=True, error_model="numpy")
def _tri_feature(ip, fp, z, r, c, t, px, py, pz):
    """Closest point, squared distance and global feature code for triangle (r, c, t).

    Codes: face ``-1 - tri``; vertex ``node``; edge ``nv + lo * nv + hi``.
    """
    ncols = ip[1]
    nv = ip[0] * ncols
    na, nb, nc = _tri_nodes(r, c, t, ncols)
    x0 = fp[0]
    y0 = fp[1]
    dx = fp[2]
    dy = fp[3]
    ax = x0 + (na % ncols) * dx
    ay = y0 + (na // ncols) * dy
    bx = x0 + (nb % ncols) * dx
    by = y0 + (nb // ncols) * dy
    cx = x0 + (nc % ncols) * dx
    cy = y0 + (nc // ncols) * dy
    qx, qy, qz, f = closest_point_triangle(px, py, pz, ax, ay, z[na], bx, by, z[nb], cx, cy, z[nc])
    d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
    tri = 2 * (r * (ncols - 1) + c) + t
    if f == F_FACE:
        code = -1 - tri
    elif f == F_VA:
        code = na
    elif f == F_VB:
        code = nb
    elif f == F_VC:
        code = nc
    else:
        if f == F_AB:
            u, w = na, nb
        elif f == F_BC:
            u, w = nb, nc
        else:
            u, w = nc, na
        lo = min(u, w)
        hi = max(u, w)
        code = nv + lo * nv + hi
    return qx, qy, qz, d2, code, tri


@njit(cache=True, error_model="numpy")
def heightfield_contacts(ip, fp, z, px, py, pz, rad, out):
    """Contacts of a sphere with the heightfield; rows ``(n, δ)`` into ``out``, count returned."""
    nrows = ip[0]
    ncols = ip[1]
    nv = nrows * ncols
    x0 = fp[0]
    y0 = fp[1]
    dx = fp[2]
    dy = fp[3]
    c_lo = max(math.floor((px - rad - x0) / dx), 0)
    c_hi = min(math.floor((px + rad - x0) / dx), ncols - 2)
    r_lo = max(math.floor((py - rad - y0) / dy), 0)
    r_hi = min(math.floor((py + rad - y0) / dy), nrows - 2)
    cnt = 0
    r2 = rad * rad
    # a sphere whose bottom is clearly above every node of the cells it covers touches
    # none of their triangles (its distance to any of their points is at least
    # pz − z_max > rad): most grains of a deposit, culled before the closest-point
    # searches. The margin keeps contacts at the onset, decided by rounding in d², exactly
    # as the full search decides them.
    z_top = -math.inf
    for r in range(r_lo, r_hi + 2):
        for c in range(c_lo, c_hi + 2):
            z_top = max(z_top, z[r * ncols + c])
    if pz - z_top > rad * (1.0 + 1e-9) + 1e-12 * abs(z_top):
        return 0
    for r in range(r_lo, r_hi + 1):
        for c in range(c_lo, c_hi + 1):
            for t in range(2):
                qx, qy, qz, d2, code, tri = _tri_feature(ip, fp, z, r, c, t, px, py, pz)
                if d2 >= r2:
                    continue
                if code >= 0:
                    # vertex or edge: keep only if every triangle containing it agrees
                    if code < nv:
                        node = code
                        other = -1
                    else:
                        e = code - nv
                        node = e // nv
                        other = e % nv
                    nr_ = node // ncols
                    nc_ = node % ncols
                    keep = True
                    for rr in range(nr_ - 1, nr_ + 1):
                        if not keep:
                            break
                        if rr < 0 or rr > nrows - 2:
                            continue
                        for cc in range(nc_ - 1, nc_ + 1):
                            if not keep:
                                break
                            if cc < 0 or cc > ncols - 2:
                                continue
                            for tt in range(2):
                                a, b, d = _tri_nodes(rr, cc, tt, ncols)
                                has = a == node or b == node or d == node
                                if other >= 0:
                                    has = has and (a == other or b == other or d == other)
                                if not has:
                                    continue
                                tri2 = 2 * (rr * (ncols - 1) + cc) + tt
                                if tri2 == tri:
                                    continue
                                _, _, _, _, code2, _ = _tri_feature(
                                    ip, fp, z, rr, cc, tt, px, py, pz
                                )
                                if code2 != code or tri2 < tri:
                                    keep = False
                                    break
                    if not keep:
                        continue
                if cnt >= out.shape[0]:
                    return cnt
                d = math.sqrt(d2)
                # upward normal of this triangle, to tell a centre below the surface
                na, nb, nc = _tri_nodes(r, c, t, ncols)
                ux = (nb % ncols - na % ncols) * dx
                uy = (nb // ncols - na // ncols) * dy
                uz = z[nb] - z[na]
                wx = (nc % ncols - na % ncols) * dx
                wy = (nc // ncols - na // ncols) * dy
                wz = z[nc] - z[na]
                tnx = uy * wz - uz * wy
                tny = uz * wx - ux * wz
                tnz = ux * wy - uy * wx
                if tnz < 0.0:
                    tnx, tny, tnz = -tnx, -tny, -tnz
                if d > 1e-14 * (1.0 + rad):
                    nx = (px - qx) / d
                    ny = (py - qy) / d
                    nz = (pz - qz) / d
                    below = nx * tnx + ny * tny + nz * tnz < 0.0
                else:
                    tl = math.sqrt(tnx * tnx + tny * tny + tnz * tnz)
                    nx, ny, nz = tnx / tl, tny / tl, tnz / tl
                    below = False
                if below:
                    nx, ny, nz = -nx, -ny, -nz
                    d = -d
                out[cnt, 0] = nx
                out[cnt, 1] = ny
                out[cnt, 2] = nz
                out[cnt, 3] = rad - d
                cnt += 1
    return cnt
