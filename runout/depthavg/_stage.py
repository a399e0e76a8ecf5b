"""One explicit stage of the finite-volume update, as four race-free passes.

1. :func:`face_fluxes` — every face touching an active cell, once: mass, normal momentum
   split into the values seen by the left and the right cell (they differ by the
   half-cell bed source), tangential momentum.
2. :func:`momentum_update` — every active cell gathers its faces, applies the basal
   resistance and marks itself *held* when it was and stays exactly at rest.
3. :func:`outflow_factors` — the share of its outflow each cell can actually deliver
   (< 1 only if it would otherwise go negative).
4. :func:`mass_update` — every cell gathers its mass fluxes, scaled by the donor's
   factor; a face between two held cells carries no mass, so a deposit at rest
   stays at rest (no creep from numerical diffusion).

Arrays are the internal (padded) rasters ``(NY, NX)``; ``lo[j]:hi[j]`` is the range
of active columns of row ``j``. X faces ``[j, i]`` lie between ``(j, i)`` and
``(j, i + 1)``; Y faces ``[j, i]`` between ``(j, i)`` and ``(j + 1, i)``.
"""

from __future__ import annotations

from numba import njit, prange

from runout.depthavg._friction import apply_friction
from runout.depthavg._reconstruct import CLOSED, CORE, OPEN, bed_at_face, reconstruct
from runout.depthavg._riemann import hll_flux, wall_flux
from runout.depthavg._twin import parallel_and_serial

PARAMETER_SLOTS = 8
"""Length of the rheology parameter vector the kernels take (padded; held as a tuple)."""


@njit(cache=True, inline="always")
def _face(V, Pn, Pt, z, c2, cth, st, zf, j0, i0, j1, i1, dj, di, order, g, thr, theta):
    """Fluxes of the face between cells ``(j0, i0)`` (left) and ``(j1, i1)`` (right).

    Loads the four cells of the stencil along the face direction and hands scalars to
    :func:`_face_values` (inlined here so that the loops read the arrays directly).
    """
    ja, ia, jb, ib = j0 - dj, i0 - di, j1 + dj, i1 + di
    return _face_values(
        V[ja, ia], Pn[ja, ia], Pt[ja, ia], z[ja, ia], c2[ja, ia], cth[ja, ia], st[ja, ia],
        V[j0, i0], Pn[j0, i0], Pt[j0, i0], z[j0, i0], c2[j0, i0], cth[j0, i0], st[j0, i0],
        V[j1, i1], Pn[j1, i1], Pt[j1, i1], z[j1, i1], c2[j1, i1], cth[j1, i1], st[j1, i1],
        V[jb, ib], Pn[jb, ib], Pt[jb, ib], z[jb, ib], c2[jb, ib], cth[jb, ib], st[jb, ib],
        zf, order, g, thr, theta,
    )  # fmt: skip


@njit(cache=True)
def _face_values(
    Va, Pna, Pta, za, c2a, ctha, sa,
    V0, Pn0, Pt0, z0, c20, cth0, s0,
    V1, Pn1, Pt1, z1, c21, cth1, s1,
    Vb, Pnb, Ptb, zb, c2b, cthb, sb,
    zf, order, g, thr, theta,
):  # fmt: skip
    """Fluxes of the face between cells 0 (left) and 1 (right), from scalars.

    Cell ``a`` is the left cell's other neighbour, ``b`` the right cell's. Returns the
    mass flux, the normal momentum flux seen by the left and by the right cell (with
    their half-cell bed sources) and the tangential momentum flux.
    """
    if s0 != CORE and s1 != CORE:
        return 0.0, 0.0, 0.0, 0.0
    # two films (or dry cells) exchange nothing: otherwise round-off films diffuse a
    # cell per step across the map, far ahead of any front, and keep it active
    if V0 * cth0 < thr and V1 * cth1 < thr:
        return 0.0, 0.0, 0.0, 0.0
    if s1 == CLOSED:
        W, ze, un, _ = reconstruct(
            V0, Pn0, Pt0, z0, c20, cth0, s0,
            Va, Pna, Pta, za, c2a, ctha, sa,
            V1, Pn1, Pt1, z1, c21, cth1, s1,
            zf, zf, 1, order, g, thr, theta,
        )  # fmt: skip
        _, p, _ = wall_flux(W, un, c20, g, True)
        left = p + 0.5 * g * (W + c20 * V0) * (ze - z0)
        return 0.0, left, 0.0, 0.0
    if s0 == CLOSED:
        W, ze, un, _ = reconstruct(
            V1, Pn1, Pt1, z1, c21, cth1, s1,
            V0, Pn0, Pt0, z0, c20, cth0, s0,
            Vb, Pnb, Ptb, zb, c2b, cthb, sb,
            zf, zf, -1, order, g, thr, theta,
        )  # fmt: skip
        _, p, _ = wall_flux(W, un, c21, g, False)
        right = p + 0.5 * g * (W + c21 * V1) * (ze - z1)
        return 0.0, 0.0, right, 0.0
    zs = max(bed_at_face(z0, s0, za, sa, z1, s1, 1), bed_at_face(z1, s1, z0, s0, zb, sb, -1))
    # A shoreline: a dry cell whose bed is above the wet cell's surface. The face bed is
    # raised to that surface, so that the wet side shows no depth there and a lake at
    # rest does not leak into the dry cell (the linear bed at the face may be lower).
    if V1 <= 0.0 and V0 > 0.0:
        eta = z0 + c20 * V0
        if z1 >= eta:
            zs = max(zs, eta)
    elif V0 <= 0.0 and V1 > 0.0:
        eta = z1 + c21 * V1
        if z0 >= eta:
            zs = max(zs, eta)
    WL, zL, uL, vL = reconstruct(
        V0, Pn0, Pt0, z0, c20, cth0, s0,
        Va, Pna, Pta, za, c2a, ctha, sa,
        V1, Pn1, Pt1, z1, c21, cth1, s1,
        zf, zs, 1, order, g, thr, theta,
    )  # fmt: skip
    WR, zR, uR, vR = reconstruct(
        V1, Pn1, Pt1, z1, c21, cth1, s1,
        V0, Pn0, Pt0, z0, c20, cth0, s0,
        Vb, Pnb, Ptb, zb, c2b, cthb, sb,
        zf, zs, -1, order, g, thr, theta,
    )  # fmt: skip
    m, p, t = hll_flux(WL, uL, vL, WR, uR, vR, max(c20, c21), g)
    # an open boundary lets material out but never in: where the Riemann solution
    # would draw mass from the ghost, the face acts as a wall
    if s1 == OPEN and m < 0.0:
        m, t = 0.0, 0.0
        _, p, _ = wall_flux(WL, uL, c20, g, True)
    elif s0 == OPEN and m > 0.0:
        m, t = 0.0, 0.0
        _, p, _ = wall_flux(WR, uR, c21, g, False)
    left = p + 0.5 * g * (WL + c20 * V0) * (zL - z0)
    right = p + 0.5 * g * (WR + c21 * V1) * (zR - z1)
    return m, left, right, t


def _face_fluxes(
    V,
    PX,
    PY,
    z,
    c2,
    cth,
    st,
    zfx,
    zfy,
    lo,
    hi,
    order,
    g,
    thr,
    theta,
    XM,
    XPL,
    XPR,
    XT,
    YM,
    YPL,
    YPR,
    YT,
):
    """Pass 1: fluxes of all faces of the active cells."""
    NY = V.shape[0]
    for j in prange(1, NY - 1):
        if lo[j] >= hi[j]:
            continue
        for i in range(lo[j] - 1, hi[j]):
            m, pl, pr, t = _face(
                V, PX, PY, z, c2, cth, st, zfx[j, i], j, i, j, i + 1, 0, 1, order, g, thr, theta
            )
            XM[j, i] = m
            XPL[j, i] = pl
            XPR[j, i] = pr
            XT[j, i] = t
    for j in prange(1, NY - 2):
        a, b = _row_union(lo, hi, j, j + 1)
        for i in range(a, b):
            m, pl, pr, t = _face(
                V, PY, PX, z, c2, cth, st, zfy[j, i], j, i, j + 1, i, 1, 0, order, g, thr, theta
            )
            YM[j, i] = m
            YPL[j, i] = pl
            YPR[j, i] = pr
            YT[j, i] = t


@njit(cache=True)
def _row_union(lo, hi, j0, j1):
    if lo[j0] >= hi[j0]:
        return lo[j1], hi[j1]
    if lo[j1] >= hi[j1]:
        return lo[j0], hi[j0]
    return min(lo[j0], lo[j1]), max(hi[j0], hi[j1])


def _momentum_update(
    V,
    PX,
    PY,
    cth,
    gx,
    gy,
    st,
    lo,
    hi,
    dt,
    dx,
    dy,
    thr,
    kind,
    params,
    XM,
    XPL,
    XPR,
    XT,
    YM,
    YPL,
    YPR,
    YT,
    PX1,
    PY1,
    held,
    heun_final,
    Vb,
    PXb,
    PYb,
    DPX,
    DPY,
):
    """Pass 2: momentum from the fluxes, basal resistance, and the held flags.

    A single stage (first order, or the first Heun stage) stores its explicit
    increment in ``DPX, DPY`` and integrates the friction from the stage's start.
    The final Heun stage (``heun_final``) builds the Heun explicit update
    ``P_n + (ΔP₁ + ΔP₂)/2`` from the step's start ``(Vb, PXb, PYb)`` and integrates the
    friction once over the whole step from ``P_n``, so that friction transients keep
    the accuracy of the first-order update instead of being averaged twice.
    """
    NY = V.shape[0]
    # the parameters as scalars (a tuple): no reference counting of an array per call
    pt = (params[0], params[1], params[2], params[3], params[4], params[5], params[6], params[7])
    for j in prange(1, NY - 1):
        for i in range(lo[j], hi[j]):
            if st[j, i] != CORE:
                continue
            vs = V[j, i] - dt * ((XM[j, i] - XM[j, i - 1]) / dx + (YM[j, i] - YM[j - 1, i]) / dy)
            dpx = -dt * ((XPL[j, i] - XPR[j, i - 1]) / dx + (YT[j, i] - YT[j - 1, i]) / dy)
            dpy = -dt * ((YPL[j, i] - YPR[j - 1, i]) / dy + (XT[j, i] - XT[j, i - 1]) / dx)
            # Depth for friction and the film rule: the tentative new volume, except for a
            # cell at rest, which keeps its volume if it stays held, so that the decision to
            # hold it cannot depend on dt through fluxes the lock will cancel.
            if heun_final:
                px0, py0 = PXb[j, i], PYb[j, i]
                resting = px0 == 0.0 and py0 == 0.0 and Vb[j, i] > 0.0
                v_est = Vb[j, i] if resting else 0.5 * (Vb[j, i] + vs)
                px = px0 + 0.5 * (DPX[j, i] + dpx)
                py = py0 + 0.5 * (DPY[j, i] + dpy)
            else:
                px0, py0 = PX[j, i], PY[j, i]
                resting = px0 == 0.0 and py0 == 0.0 and V[j, i] > 0.0
                v_est = V[j, i] if resting else vs
                px = px0 + dpx
                py = py0 + dpy
                DPX[j, i] = dpx
                DPY[j, i] = dpy
            if v_est * cth[j, i] < thr:
                px = 0.0
                py = 0.0
            else:
                px, py = apply_friction(
                    v_est, px0, py0, px, py, cth[j, i], gx[j, i], gy[j, i], dt, kind, pt
                )
            PX1[j, i] = px
            PY1[j, i] = py
            at_rest = PX[j, i] == 0.0 and PY[j, i] == 0.0 and px == 0.0 and py == 0.0
            held[j, i] = 1 if at_rest else 0


@njit(cache=True)
def _open(held, a, j, i):
    """Whether the face to neighbour ``(j, i)`` carries mass (not both sides held)."""
    return not (a == 1 and held[j, i] == 1)


def _outflow_factors(V, st, lo, hi, dt, dx, dy, XM, YM, held, fac):
    """Pass 3: fraction of its outgoing mass flux each cell can deliver."""
    NY = V.shape[0]
    for j in prange(1, NY - 1):
        for i in range(lo[j], hi[j]):
            if st[j, i] != CORE:
                continue
            a = held[j, i]
            out = 0.0
            f = XM[j, i]
            if f > 0.0 and _open(held, a, j, i + 1):
                out += f / dx
            f = XM[j, i - 1]
            if f < 0.0 and _open(held, a, j, i - 1):
                out -= f / dx
            f = YM[j, i]
            if f > 0.0 and _open(held, a, j + 1, i):
                out += f / dy
            f = YM[j - 1, i]
            if f < 0.0 and _open(held, a, j - 1, i):
                out -= f / dy
            out *= dt
            fac[j, i] = 1.0 if out <= V[j, i] else V[j, i] / out


def _mass_update(V, st, lo, hi, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1, PY1, outflow):
    """Pass 4: new volumes; films below the threshold keep their mass but no momentum.

    Where the outflow limiter cut a face of the cell (``fac < 1`` on its donor side),
    the momentum of pass 2 was built for the uncut fluxes; it is rescaled to the
    volume that actually arrived, keeping the velocity of pass 2, so that a cell next
    to a draining one does not receive momentum without the mass that carries it.
    ``outflow[j]`` receives the volume (m³) that left row ``j`` through open boundaries.
    """
    NY = V.shape[0]
    for j in prange(1, NY - 1):
        leaving = 0.0
        for i in range(lo[j], hi[j]):
            if st[j, i] != CORE:
                continue
            a = held[j, i]
            net = 0.0
            full = 0.0
            cut = False
            f = XM[j, i]
            full -= f / dx
            if f != 0.0 and _open(held, a, j, i + 1):
                k = fac[j, i] if f > 0.0 else fac[j, i + 1]
                cut = cut or k < 1.0
                f *= k
                net -= f / dx
                if st[j, i + 1] == OPEN:
                    leaving += f * dt * dy
            f = XM[j, i - 1]
            full += f / dx
            if f != 0.0 and _open(held, a, j, i - 1):
                k = fac[j, i - 1] if f > 0.0 else fac[j, i]
                cut = cut or k < 1.0
                f *= k
                net += f / dx
                if st[j, i - 1] == OPEN:
                    leaving -= f * dt * dy
            f = YM[j, i]
            full -= f / dy
            if f != 0.0 and _open(held, a, j + 1, i):
                k = fac[j, i] if f > 0.0 else fac[j + 1, i]
                cut = cut or k < 1.0
                f *= k
                net -= f / dy
                if st[j + 1, i] == OPEN:
                    leaving += f * dt * dx
            f = YM[j - 1, i]
            full += f / dy
            if f != 0.0 and _open(held, a, j - 1, i):
                k = fac[j - 1, i] if f > 0.0 else fac[j, i]
                cut = cut or k < 1.0
                f *= k
                net += f / dy
                if st[j - 1, i] == OPEN:
                    leaving -= f * dt * dx
            v = V[j, i] + dt * net
            if v < 0.0:
                v = 0.0
            V1[j, i] = v
            if v * cth[j, i] < thr:
                PX1[j, i] = 0.0
                PY1[j, i] = 0.0
            elif cut:
                tentative = V[j, i] + dt * full
                scale = v / tentative if tentative > v else 1.0
                if tentative <= 0.0:
                    scale = 0.0
                PX1[j, i] *= scale
                PY1[j, i] *= scale
        outflow[j] = leaving


face_fluxes, face_fluxes_serial = parallel_and_serial(_face_fluxes)
momentum_update, momentum_update_serial = parallel_and_serial(_momentum_update)
outflow_factors, outflow_factors_serial = parallel_and_serial(_outflow_factors)
mass_update, mass_update_serial = parallel_and_serial(_mass_update)
