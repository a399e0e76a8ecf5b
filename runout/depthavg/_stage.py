"""One explicit stage of the finite-volume update, as four race-free passes.

Passes 1 and 2 (and the momentum of a cell) are here; the faces are in
:mod:`runout.depthavg._faces`, passes 3 and 4 in :mod:`runout.depthavg._mass`, the
measures of the new state in :mod:`runout.depthavg._measures`.

1. :func:`prepare` — over the active window widened by two cells: copies the source
   state into the destination, stores each cell's velocities (zero for films) and
   its hydrostatic weights along x and y, so that the faces do not recompute them,
   and (first stage) records the peak fields of the accepted state the step starts
   from.
2. :func:`sweep` — rows in chunks (one per thread); every face touching an active
   cell is computed once, a row of faces at a time into buffers (the y faces above
   the row, then its x faces; at second order each cell's limited slopes once per
   axis first), and each active cell gathers its momentum fluxes from the buffers,
   applies the basal resistance and marks itself *held* when it was and stays
   exactly at rest. Only the mass fluxes are stored.
3. :func:`~runout.depthavg._mass.outflow_factors` — the share of its outflow each
   cell can actually deliver (< 1 only if it would otherwise go negative).
4. :func:`~runout.depthavg._mass.mass_update` — every cell gathers its mass fluxes,
   scaled by the donor's factor; a face between two held cells carries no mass, so a deposit at rest
   stays at rest (no creep from numerical diffusion). The final stage of a step also
   forms Heun's average and measures the new state (CFL rate, kinetic energy, speed,
   non-finite values, occupied columns) in the same pass.

The loops over the cells or faces of a row are branch-free (every case computed, the
right value selected, so the results are those of case-by-case code) and run over
unsigned column indices: Numba then drops its wraparound of negative indices, a row's
loads are contiguous, and LLVM vectorises the loops. Faces next to a wall, a ghost or
an open boundary, rare, are recomputed out of line
(:func:`~runout.depthavg._faces.face_values`). Helpers called per cell take and
return scalars, never arrays (see :func:`_momentum`).

Arrays are the internal (padded) rasters ``(NY, NX)``; ``lo[j]:hi[j]`` is the range
of active columns of row ``j``. X faces ``[j, i]`` lie between ``(j, i)`` and
``(j, i + 1)``; Y faces ``[j, i]`` between ``(j, i)`` and ``(j + 1, i)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from runout.depthavg._faces import _row_faces, _row_slopes, static_coefficients
from runout.depthavg._friction import apply_friction
from runout.depthavg._measures import record_peak
from runout.depthavg._reconstruct import (
    CORE,
    cell_velocity,
    hydrostatic_weight,
)
from runout.depthavg._twin import parallel_and_serial
from runout.rheology.kernels import (
    FRICTIONLESS,
)

PARAMETER_SLOTS = 8
"""Length of the rheology parameter vector the kernels take (padded; held as a tuple)."""


@njit(cache=True, forceinline=True)
def parameter_tuple(params):
    """The first :data:`PARAMETER_SLOTS` rheology parameters as a tuple of scalars.

    A Numba tuple has a length fixed when the function is compiled, so it is written
    out here; the check below refuses to import a module whose ``PARAMETER_SLOTS``
    differs from it (raising the slots means adding entries here).
    """
    return (params[0], params[1], params[2], params[3], params[4], params[5], params[6],
            params[7])  # fmt: skip


_built = len(parameter_tuple.py_func(np.zeros(PARAMETER_SLOTS + 64)))
if _built != PARAMETER_SLOTS:
    raise ImportError(
        f"runout.depthavg._stage: PARAMETER_SLOTS = {PARAMETER_SLOTS} but parameter_tuple "
        f"builds {_built} entries; "
        "write out one entry per slot in parameter_tuple"
    )


# -- pass 1: primitives ----------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def window(lo, hi, j, pad, NX):
    """Columns ``[a, b)`` of row ``j`` within ``pad`` cells of an active cell."""
    NY = lo.size
    a, b = NX, 0
    for k in range(max(0, j - pad), min(NY, j + pad + 1)):
        if lo[k] < hi[k]:
            a = min(a, lo[k])
            b = max(b, hi[k])
    return max(0, a - pad), min(NX, b + pad)


def _prepare(
    V, PX, PY, z, c2, cth, gx, gy, st, lo, hi, j0, j1, g, thr, copy, V1, PX1, PY1,
    UX, UY, BX, BY, record, t, rho, arrival, hmax, smax, pmax, tarr,
):  # fmt: skip
    """Pass 1: ``dst = src`` (if ``copy``), velocities and weights.

    Over the active window widened by two cells (the second-order stencil; rows
    ``j0 <= j < j1`` contain it). The copy covers the whole window (the mass pass
    then overwrites the core cells of the active columns). With ``record`` the
    source state (the accepted state at time ``t``) also updates the peak fields:
    peak thickness everywhere; peak speed, pressure ``ρv²`` and first arrival where
    ``h >= arrival``. The loops are branch-free over unsigned columns (vectorised).
    """
    NY, NX = V.shape
    for j in prange(j0, j1):
        a, b = window(lo, hi, j, 2, NX)
        if a >= b:
            continue
        first, last = np.uint64(a), np.uint64(b)
        for i in range(first, last):
            v = V[j, i]
            UX[j, i] = cell_velocity(v, PX[j, i], cth[j, i], thr)
            UY[j, i] = cell_velocity(v, PY[j, i], cth[j, i], thr)
        if copy:
            for i in range(first, last):
                V1[j, i] = V[j, i]
                PX1[j, i] = PX[j, i]
                PY1[j, i] = PY[j, i]
        if record:
            # films carry no momentum, so their zero velocity is also their speed
            for i in range(first, last):
                v = V[j, i]
                old = (hmax[j, i], smax[j, i], pmax[j, i], tarr[j, i])
                new = record_peak(
                    v, UX[j, i], UY[j, i], cth[j, i], gx[j, i], gy[j, i], t, rho, arrival, old
                )
                keep = not (v > 0.0 and st[j, i] == CORE)
                hmax[j, i] = old[0] if keep else new[0]
                smax[j, i] = old[1] if keep else new[1]
                pmax[j, i] = old[2] if keep else new[2]
                tarr[j, i] = old[3] if keep else new[3]
        if j < 1 or j > NY - 2:
            continue
        one = np.uint64(1)
        for i in range(np.uint64(max(a, 1)), np.uint64(min(b, NX - 1))):
            v = V[j, i]
            ux = UX[j, i]
            uy = UY[j, i]
            speed2 = ux * ux + uy * uy
            zc, cc, sc = z[j, i], c2[j, i], st[j, i]
            # (a neighbour at rest: no momentum in the source state, which no thread writes)
            bx = hydrostatic_weight(
                v, zc, cc, sc, speed2, ux,
                V[j, i - one], z[j, i - one], c2[j, i - one], cth[j, i - one], st[j, i - one],
                PX[j, i - one] == 0.0 and PY[j, i - one] == 0.0,
                V[j, i + one], z[j, i + one], c2[j, i + one], cth[j, i + one], st[j, i + one],
                PX[j, i + one] == 0.0 and PY[j, i + one] == 0.0,
                g, thr,
            )  # fmt: skip
            by = hydrostatic_weight(
                v, zc, cc, sc, speed2, uy,
                V[j - 1, i], z[j - 1, i], c2[j - 1, i], cth[j - 1, i], st[j - 1, i],
                PX[j - 1, i] == 0.0 and PY[j - 1, i] == 0.0,
                V[j + 1, i], z[j + 1, i], c2[j + 1, i], cth[j + 1, i], st[j + 1, i],
                PX[j + 1, i] == 0.0 and PY[j + 1, i] == 0.0,
                g, thr,
            )  # fmt: skip
            BX[j, i] = 1.0 if v <= 0.0 else bx
            BY[j, i] = 1.0 if v <= 0.0 else by


# -- pass 2: faces and momentum --------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _row_union(lo, hi, j0, j1):
    if lo[j0] >= hi[j0]:
        return lo[j1], hi[j1]
    if lo[j1] >= hi[j1]:
        return lo[j0], hi[j0]
    return min(lo[j0], lo[j1]), max(hi[j0], hi[j1])


@njit(cache=True, error_model="numpy")
def split_rows(lo, hi, j0, j1, parts, chunks):
    """Row boundaries of ``parts`` chunks of ``j0 <= j < j1`` with equal active cells.

    ``chunks`` (length ``parts + 1``) receives them; empty chunks are allowed.
    """
    total = 0
    for j in range(j0, j1):
        total += max(0, hi[j] - lo[j])
    chunks[0] = j0
    c = 1
    seen = 0
    for j in range(j0, j1):
        seen += max(0, hi[j] - lo[j])
        while c < parts and seen * parts >= c * total:
            chunks[c] = j + 1
            c += 1
    while c <= parts:
        chunks[c] = j1
        c += 1


BUFFER_ROWS = 24
"""Rows (of the raster's width) of the per-chunk buffer of :func:`sweep_rows`."""


def _sweep(
    V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
    lo, hi, chunks, buffers, order, g, thr, theta, dt, dx, dy, kind, params,
    XM, YM, PX1, PY1, held, heun_final, Vb, PXb, PYb, DPX, DPY, hxx, hxy, hyy, curvature,
    ADX, ADY, bent,
):  # fmt: skip
    """Pass 2: faces and momentum, rows ``chunks[c] <= j < chunks[c + 1]`` per chunk.

    ``buffers[c]`` (:data:`BUFFER_ROWS` rows of the raster's width, zeros at the
    start of the stage) is chunk ``c``'s: see :func:`sweep_rows`.
    """
    # the parameters as scalars (a tuple): no reference counting of an array per call
    pt = parameter_tuple(params)
    for c in prange(chunks.size - 1):
        sweep_rows(
            V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
            lo, hi, chunks[c], chunks[c + 1], buffers[c], order, g, thr, theta, dt, dx, dy,
            kind, pt, XM, YM, PX1, PY1, held, heun_final, Vb, PXb, PYb, DPX, DPY,
            hxx, hxy, hyy, curvature, ADX, ADY, bent, chunks[c] == chunks[0],
        )  # fmt: skip


@njit(cache=True, error_model="numpy")
def sweep_rows(
    V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
    lo, hi, j0, j1, buffer, order, g, thr, theta, dt, dx, dy, kind, pt,
    XM, YM, PX1, PY1, held, heun_final, Vb, PXb, PYb, DPX, DPY, hxx, hxy, hyy, curvature,
    ADX, ADY, bent, first,
):  # fmt: skip
    """Faces and momentum of rows ``j0 <= j < j1`` (one chunk of :func:`sweep`).

    Per row: the y faces above it (the ones below were computed for the row before),
    the x faces, then the momentum of its active core cells from the face buffers.
    A single stage (first order, or the first Heun stage) stores its explicit
    increment in ``DPX, DPY`` and integrates the friction from the stage's start.
    The final Heun stage (``heun_final``) builds the Heun explicit update
    ``P_n + (ΔP₁ + ΔP₂)/2`` from the step's start ``(Vb, PXb, PYb)`` and integrates the
    friction once over the whole step from ``P_n``, so that friction transients keep
    the accuracy of the first-order update instead of being averaged twice.
    ``buffer`` rows: 0–3 the y faces below the current row (mass flux, normal momentum
    flux seen by the lower and by the upper cell, tangential momentum flux), 4–7 those
    above, 8–11 the row's x faces, and at second order 12–15 and 16–19 the y slopes of
    the current and the next row of cells, 20–23 the x slopes of the current row (left
    zero at first order); ``pt`` is the rheology's parameter tuple.
    """
    if j0 >= j1:
        return
    store = j0 < j1  # (True, as a run-time boolean like ``first``: see ``advance``)
    rdx, rdy = 1.0 / dx, 1.0 / dy
    second = order == 2
    bm, bl, br, bt = buffer[0], buffer[1], buffer[2], buffer[3]
    am, al, ar, at = buffer[4], buffer[5], buffer[6], buffer[7]
    xm, xl, xr, xt = buffer[8], buffer[9], buffer[10], buffer[11]
    y_here, y_next, sx = buffer[12:16], buffer[16:20], buffer[20:24]
    static = static_coefficients(kind, pt)
    a, b = _row_union(lo, hi, j0 - 1, j0)
    # the faces below the chunk: their mass fluxes belong to the chunk below, or, below
    # the first active row (``first``), to none: stored here, since the mass pass reads
    # them (a row left empty keeps the fluxes of its last step)
    if second:
        _row_slopes(V, z, c2, cth, st, UY, UX, BY, j0 - 1, a, b, 1, 0, thr, theta, y_here)
        _row_slopes(V, z, c2, cth, st, UY, UX, BY, j0, a, b, 1, 0, thr, theta, y_next)
    _row_faces(V, z, c2, cth, st, UY, UX, BY, zfy, YM, j0 - 1, a, b, 1, 0, g, thr,
               y_here, y_next, bm, bl, br, bt, first, ADY, dy, static)  # fmt: skip
    y_here, y_next = y_next, y_here
    pa, pb = a, b  # the columns of the current row whose y slopes are in y_here
    for j in range(j0, j1):
        a, b = _row_union(lo, hi, j, j + 1)
        if second:
            _row_slopes(V, z, c2, cth, st, UY, UX, BY, j, a, min(b, pa), 1, 0, thr, theta,
                        y_here)  # fmt: skip
            _row_slopes(V, z, c2, cth, st, UY, UX, BY, j, max(a, pb), b, 1, 0, thr, theta,
                        y_here)  # fmt: skip
            _row_slopes(V, z, c2, cth, st, UY, UX, BY, j + 1, a, b, 1, 0, thr, theta, y_next)
        _row_faces(V, z, c2, cth, st, UY, UX, BY, zfy, YM, j, a, b, 1, 0, g, thr,
                   y_here, y_next, am, al, ar, at, store, ADY, dy, static)  # fmt: skip
        pa, pb = a, b
        la, lb = lo[j], hi[j]
        if la < lb:
            # x faces la - 1|la to lb - 1|lb, and the slopes of their cells
            if second:
                _row_slopes(V, z, c2, cth, st, UX, UY, BX, j, la - 1, lb + 1, 0, 1, thr,
                            theta, sx)  # fmt: skip
            _row_faces(V, z, c2, cth, st, UX, UY, BX, zfx, XM, j, la - 1, lb, 0, 1, g, thr,
                       sx, sx, xm, xl, xr, xt, store, ADX, dx, static)  # fmt: skip
            for i in range(la, lb):
                if st[j, i] != CORE:
                    continue
                if heun_final:
                    base = (Vb[j, i], PXb[j, i], PYb[j, i], DPX[j, i], DPY[j, i])
                else:
                    base = (0.0, 0.0, 0.0, 0.0, 0.0)
                px0, py0 = PX[j, i], PY[j, i]
                gxc, gyc = gx[j, i], gy[j, i]
                # the momentum flowing in from each neighbour, re-projected onto this
                # cell's tangent plane (see :func:`bend_rate`)
                bend = 0.0
                if bent[j, i]:  # (on a plane every neighbour has the same gradient)
                    bend = c2[j, i] * (
                        rdx * bend_rate(xm[i - 1], UX[j, i - 1], UY[j, i - 1], gx[j, i - 1],
                                        gy[j, i - 1], gxc, gyc)
                        + rdx * bend_rate(-xm[i], UX[j, i + 1], UY[j, i + 1], gx[j, i + 1],
                                          gy[j, i + 1], gxc, gyc)
                        + rdy * bend_rate(bm[i], UX[j - 1, i], UY[j - 1, i], gx[j - 1, i],
                                          gy[j - 1, i], gxc, gyc)
                        + rdy * bend_rate(-am[i], UX[j + 1, i], UY[j + 1, i], gx[j + 1, i],
                                          gy[j + 1, i], gxc, gyc)
                    )  # fmt: skip
                # bed-normal stress over ρ g h, at the velocity the stage (the step, for
                # the final Heun stage) starts from
                normal = cth[j, i]
                if curvature and kind != FRICTIONLESS and bent[j, i]:  # (plane: no curvature)
                    v0 = base[0] if heun_final else V[j, i]
                    inv = 1.0 / v0 if v0 > 0.0 else 0.0
                    p0x = base[1] if heun_final else px0
                    p0y = base[2] if heun_final else py0
                    normal = normal_stress_factor(
                        p0x * inv, p0y * inv, normal, hxx[j, i], hxy[j, i], hyy[j, i], g
                    )
                bed = (c2[j, i], cth[j, i], gxc, gyc, normal)
                px, py, dpx, dpy = _momentum(
                    V[j, i], px0, py0, base, bed, dt, rdx, rdy, thr, kind, pt, heun_final,
                    xm[i] - xm[i - 1], am[i] - bm[i], xl[i] - xr[i - 1], at[i] - bt[i],
                    al[i] - br[i], xt[i] - xt[i - 1], bend, g,
                )  # fmt: skip
                PX1[j, i] = px
                PY1[j, i] = py
                if second and not heun_final:  # the final Heun stage needs it
                    DPX[j, i] = dpx
                    DPY[j, i] = dpy
                resting = px0 == 0.0 and py0 == 0.0 and px == 0.0 and py == 0.0
                held[j, i] = 1 if resting else 0
        bm, am = am, bm
        bl, al = al, bl
        br, ar = ar, br
        bt, at = at, bt
        y_here, y_next = y_next, y_here


@njit(cache=True, forceinline=True, error_model="numpy")
def bend_rate(m, ux, uy, gxn, gyn, gxc, gyc):
    """Rate at which the inflow through one face changes slope, for its re-projection.

    ``m`` is the mass flux into the cell (m²/s; <= 0: nothing flows in), ``ux, uy``
    the velocity (map components) of the neighbour it comes from, ``gxn, gyn`` and
    ``gxc, gyc`` the bed gradients of the neighbour and of the cell. The inflow carries
    the neighbour's bed-tangent velocity ``w = (u, ∇z_n·u)``; projected onto the
    cell's tangent plane (normal ``n ∝ (−∇z_c, 1)``) its map components become
    ``u + cos²θ_c ((∇z_n − ∇z_c)·u) ∇z_c``. This returns ``m (∇z_n − ∇z_c)·u``; the
    caller multiplies by ``cos²θ_c`` and ``∇z_c``. Branch-free.
    """
    rate = m * ((gxn - gxc) * ux + (gyn - gyc) * uy)
    return rate if m > 0.0 else 0.0


@njit(cache=True, forceinline=True, error_model="numpy")
def normal_stress_factor(ux, uy, cth, hxx, hxy, hyy, g):
    """Bed-normal stress over ``ρ g h``: ``cosθ (1 + u_hᵀ (∇∇z) u_h / g)``.

    ``ux, uy`` are the map components of the velocity and ``hxx, hxy, hyy`` the bed's
    second derivatives. The centripetal part is ``cosθ u_hᵀ (∇∇z) u_h``, the bed's
    normal curvature along the velocity times the squared speed along the bed (to first
    order in h/R; positive on concave beds).
    """
    k = ux * ux * hxx + 2.0 * ux * uy * hxy + uy * uy * hyy
    return cth * (1.0 + k / g)


@njit(cache=True, forceinline=True, error_model="numpy")
def _momentum(
    v, px0, py0, base, bed, dt, rdx, rdy, thr, kind, pt, heun_final,
    dmx, dmy, dnx, dty, dny, dtx, bend, g,
):  # fmt: skip
    """Momentum of a core cell from its flux differences, with basal resistance.

    ``v, px0, py0`` are the stage's source state of the cell; ``base`` (used by the
    final Heun stage) the step's start ``(V, PX, PY)`` and the first stage's explicit
    increments ``(ΔPx, ΔPy)``. ``dmx, dmy`` are the differences (right minus left
    face) of the mass fluxes along x and y, ``dnx, dty`` those of the x momentum
    through x and y faces, ``dny, dtx`` those of the y momentum through y and x faces.
    ``bed`` is ``(cos²θ, cosθ, ∂z/∂x, ∂z/∂y, σ / (ρ g h))`` of the cell (the last from
    :func:`normal_stress_factor` at the velocity the stage, or the step for the final
    Heun stage, starts from; where it is not positive the material is airborne and
    feels no basal resistance) and ``bend`` the re-projection of the inflow (the sum of
    :func:`bend_rate` over the faces, times ``cos²θ``), added along ``∇z`` to the
    explicit increments.
    Returns the new momentum and the explicit increments of this stage. Scalars only:
    for a helper that takes arrays and has branches, Numba keeps a reference-count
    increment and decrement per array argument and call, which in the face loop cost
    more than the whole momentum update.
    """
    c2, cth, gx, gy, normal = bed
    vs = v - dt * (dmx * rdx + dmy * rdy)
    # The bed-slope force of the fluxes acts on the stage's volume v; the material the
    # step brings in (or takes away), vs − v, feels it too: without this the thin rear
    # of a fast layer, which loses mass every step, gains speed on every step (the
    # force of v on the mass vs < v) and the front loses it, by O(1) on steep slopes.
    gravity = dt * g * c2 * (vs - v)
    dpx = -dt * (dnx * rdx + dty * rdy) + dt * bend * gx - gravity * gx
    dpy = -dt * (dny * rdy + dtx * rdx) + dt * bend * gy - gravity * gy
    # Depth for friction and the film rule: the tentative new volume, except for a
    # cell at rest, which keeps its volume if it stays held, so that the decision to
    # hold it cannot depend on dt through fluxes the lock will cancel.
    if heun_final:
        vb, pxb, pyb, dpx1, dpy1 = base
        px0, py0 = pxb, pyb
        resting = px0 == 0.0 and py0 == 0.0 and vb > 0.0
        v_est = vb if resting else 0.5 * (vb + vs)
        px = px0 + 0.5 * (dpx1 + dpx)
        py = py0 + 0.5 * (dpy1 + dpy)
    else:
        resting = px0 == 0.0 and py0 == 0.0 and v > 0.0
        v_est = v if resting else vs
        px = px0 + dpx
        py = py0 + dpy
    if v_est * cth < thr:
        px = 0.0
        py = 0.0
    elif kind != FRICTIONLESS:
        px, py = apply_friction(v_est, px0, py0, px, py, cth, normal, gx, gy, dt, kind, pt)
    return px, py, dpx, dpy


prepare, prepare_serial = parallel_and_serial(_prepare)
sweep, sweep_serial = parallel_and_serial(_sweep)
