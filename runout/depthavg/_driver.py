"""The time loop of the depth-averaged solver, compiled as a whole.

:func:`advance` runs steps until a target time, a step budget, rest, or a blow-up,
without returning to Python: ghost fill, one or two stages (first order, or MUSCL
with Heun's SSP-RK2), inflow hydrographs, entrainment, stability checks, peak
fields and the active set. Only rows and columns of the active set (wet cells and a
halo) are touched, so a step costs what the flow covers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from runout.depthavg import _bounds as B
from runout.depthavg._mass import (
    mass_update,
    mass_update_serial,
    outflow_factors,
    outflow_factors_serial,
)
from runout.depthavg._measures import bed_speed, measure_row, record_peak
from runout.depthavg._reconstruct import CLOSED, CORE, LOOPED, OPEN, bed_at_face
from runout.depthavg._stage import (
    BUFFER_ROWS,
    prepare,
    prepare_serial,
    split_rows,
    sweep,
    sweep_serial,
    window,
)
from runout.depthavg._twin import parallel_and_serial

PARALLEL_MIN_CELLS = 3000
"""On two or more threads, below this many active cells a step runs the serial twins.

Waking the other threads costs tens of microseconds per kernel. On one thread the
serial twins run at every size (they are as fast as the parallel kernels there)."""


# status codes returned by advance
REACHED = 0
NON_FINITE = 1
ENERGY_GROWTH = 2
AT_REST = 3
BUDGET = 4

# accumulator slots
ACC_OUTFLOW = 0
ACC_INFLOW = 1
ACC_ENTRAINED = 2
ACC_ENERGY_IN = 3
ACC_PEAK_SPEED = 4
ACC_COURANT = 5
ACC_KINETIC = 6
ACC_LAMBDA = 7
ACC_MAX_SPEED = 8
ACC_STILL_STEPS = 9
ACC_PEAK_KINETIC = 10
ACC_THICK_SPEED = 11
ACC_SIZE = 12


class Settings(NamedTuple):
    """The scalar settings of :func:`advance`, in the order of its ``settings`` array.

    Built on the Python side by name and passed as ``np.array(settings)``; the
    compiled loop reads each slot through the ``S_*`` index of the same name.
    """

    dx: float  # x spacing (m)
    dy: float  # y spacing (m)
    g: float  # gravity (m/s²)
    cfl: float  # Courant number of the adaptive step
    thr: float  # wet threshold (m)
    theta: float  # limiter θ (order 2)
    fixed_dt: float  # forced time step (s), 0: adaptive
    rho: float  # density (kg/m³)
    arrival: float  # arrival threshold (m)
    rest_speed: float  # rest speed (m/s), < 0: never stop at rest
    entrainment: float  # entrainment coefficient (1/m)
    energy_budget: float  # energy bound of the blow-up guard
    max_dt: float  # upper bound of the step (s)
    inflow_end: float  # end of the last hydrograph (s)
    zmin: float  # lowest core bed (m)
    order: float  # 1 or 2
    halo: float  # cells of halo around wet cells (the order)
    stop_fraction: float  # kinetic-energy fraction that ends a run (0: off)
    threads: float  # row chunks of the parallel kernels
    curvature: float  # 1: the centripetal part in the basal normal stress
    track: float  # 1: count what crosses each face


S_DX = 0
S_DY = 1
S_G = 2
S_CFL = 3
S_THR = 4
S_THETA = 5
S_FIXED_DT = 6
S_RHO = 7
S_ARRIVAL = 8
S_REST_SPEED = 9
S_ENTRAINMENT = 10
S_ENERGY_BUDGET = 11
S_MAX_DT = 12
S_INFLOW_END = 13
S_ZMIN = 14
S_ORDER = 15
S_HALO = 16
S_STOP_FRACTION = 17
S_THREADS = 18
S_CURVATURE = 19
S_TRACK = 20


# -- geometry --------------------------------------------------------------------------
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


# -- ghosts ----------------------------------------------------------------------------
@njit(cache=True)
def fill_ghosts(V, PX, PY, ghosts, j0, j1):
    """Copy states into the open (outflow only) and looped ghost nodes of rows ``j0:j1``.

    Only ghosts that a stage can read need to be current: those within the stencil
    (two cells) of an active cell, so in the active rows widened by that much. A ghost
    farther away may hold an old copy; it is refreshed before it can be read.
    """
    gj, gi, sj, si, gtype, nj, ni = ghosts
    for k in range(gj.size):
        a, b, c, d = gj[k], gi[k], sj[k], si[k]
        if a < j0 or a >= j1:
            continue
        V[a, b] = V[c, d]
        PX[a, b] = PX[c, d]
        PY[a, b] = PY[c, d]
        if gtype[k] == OPEN:
            if PX[a, b] * ni[k] < 0.0:
                PX[a, b] = 0.0
            if PY[a, b] * nj[k] < 0.0:
                PY[a, b] = 0.0


@njit(cache=True)
def fill_looped_flags(held, fac, ghosts):
    """Looped ghosts carry the held flag and outflow factor of their image."""
    gj, gi, sj, si, gtype, _, _ = ghosts
    for k in range(gj.size):
        if gtype[k] == LOOPED:
            held[gj[k], gi[k]] = held[sj[k], si[k]]
            fac[gj[k], gi[k]] = fac[sj[k], si[k]]


@njit(cache=True)
def fill_looped_weights(BX, BY, ghosts):
    """Looped ghosts carry the hydrostatic weights of their image.

    A ghost's own neighbours differ from its image's where a looped edge meets a wall
    (a corner ghost is looped, its image's neighbour closed), so weights computed there
    would give the two faces of a looped pair different fluxes and lose mass.
    """
    gj, gi, sj, si, gtype, _, _ = ghosts
    for k in range(gj.size):
        if gtype[k] == LOOPED:
            BX[gj[k], gi[k]] = BX[sj[k], si[k]]
            BY[gj[k], gi[k]] = BY[sj[k], si[k]]


# -- whole-step helpers ----------------------------------------------------------------
def _copy3_kernel(a0, a1, a2, b0, b1, b2, lo, hi, j0, j1, pad):
    NX = a0.shape[1]
    for j in prange(j0, j1):
        a, b = window(lo, hi, j, pad, NX)
        for i in range(a, b):
            b0[j, i] = a0[j, i]
            b1[j, i] = a1[j, i]
            b2[j, i] = a2[j, i]


_copy3, _copy3_serial = parallel_and_serial(_copy3_kernel)


@njit(cache=True)
def copy_active(src, dst, lo, hi, j0, j1, pad, parallel=True):
    """``dst = src`` (tuples of three rasters) over the active cells widened by ``pad``.

    Rows ``j0 <= j < j1`` must contain them.

    (Parallel kernels take arrays, not tuples: writes through a tuple unpacked
    inside a Numba parfor are lost.)
    """
    if parallel:
        _copy3(src[0], src[1], src[2], dst[0], dst[1], dst[2], lo, hi, j0, j1, pad)
    else:
        _copy3_serial(src[0], src[1], src[2], dst[0], dst[1], dst[2], lo, hi, j0, j1, pad)


@njit(cache=True)
def measure(state, c2, cth, gx, gy, st, lo, hi, g, dx, dy, kacc, tarr, arrival, rows,
            parallel=True):  # fmt: skip
    """Per row: CFL rate, kinetic energy, max speed (and column), moving cells, first NaN,
    and for the rest test the top speed of thick cells and the cells newly reached
    (:func:`~runout.depthavg._measures.measure_row`)."""
    V, PX, PY = state
    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r, new_r, _ = rows
    if parallel:
        _measure(V, PX, PY, c2, cth, gx, gy, st, lo, hi, g, dx, dy, kacc, tarr, arrival,
                 lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r, new_r)  # fmt: skip
    else:
        _measure_serial(V, PX, PY, c2, cth, gx, gy, st, lo, hi, g, dx, dy, kacc, tarr,
                        arrival, lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r,
                        new_r)  # fmt: skip


def _measure_kernel(
    V, PX, PY, c2, cth, gx, gy, st, lo, hi, g, dx, dy, kacc, tarr, arrival,
    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r, new_r,
):  # fmt: skip
    NY, NX = V.shape
    rdx, rdy = 1.0 / dx, 1.0 / dy
    for j in prange(NY):
        scratch = np.empty((4, NX if lo[j] < hi[j] else 0))
        measure_row(V, PX, PY, st, c2, gx, gy, g, rdx, rdy, kacc, j, lo[j], hi[j], scratch,
                    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, cth, tarr, arrival, tk_r,
                    new_r, False)  # fmt: skip


_measure, _measure_serial = parallel_and_serial(_measure_kernel)


def _record_peaks_kernel(
    V, PX, PY, cth, gx, gy, st, lo, hi, t, rho, arrival, hmax, smax, pmax, tarr
):
    """Peak thickness; peak speed, pressure ρv² and first arrival where ``h >= arrival``."""
    NY = V.shape[0]
    for j in prange(NY):
        for i in range(lo[j], hi[j]):
            v = V[j, i]
            if st[j, i] == CORE and v > 0.0:
                hmax[j, i], smax[j, i], pmax[j, i], tarr[j, i] = record_peak(
                    v, PX[j, i] / v, PY[j, i] / v, cth[j, i], gx[j, i], gy[j, i], t, rho,
                    arrival,
                    (hmax[j, i], smax[j, i], pmax[j, i], tarr[j, i]),
                )  # fmt: skip


record_peaks, record_peaks_serial = parallel_and_serial(_record_peaks_kernel)


def _row_extents_kernel(V, lo, hi, ra, rb):
    NY = V.shape[0]
    for j in prange(NY):
        a, b = hi[j], lo[j]
        for i in range(lo[j], hi[j]):
            if V[j, i] > 0.0:
                a = min(a, i)
                b = i + 1
        ra[j] = a
        rb[j] = b


_row_extents, _row_extents_serial = parallel_and_serial(_row_extents_kernel)


@njit(cache=True)
def _occupy(ra, rb, j, i):
    """Widen row ``j``'s occupied columns ``ra[j]:rb[j]`` to hold column ``i``."""
    if ra[j] >= rb[j]:
        ra[j] = i
        rb[j] = i + 1
    else:
        ra[j] = min(ra[j], i)
        rb[j] = max(rb[j], i + 1)


@njit(cache=True)
def update_active(V, lo, hi, halo, ra, rb, bounds, inflow, ghosts, parallel=True, scan=True):
    """Active columns: cells holding material, widened by ``halo`` in x and y.

    Only the previous active columns can hold material, except inflow nodes, which
    are added explicitly, and the looped ghosts of occupied cells (``ghosts``: the
    layout's ghost table), so that the cells next to a ghost on the far side of a
    looped edge, which receive what crosses it, are active too. With ``scan=False``
    the occupied columns ``ra, rb`` were already measured (by the final stage of the
    step, in the active rows only: the others, where nothing can be, are cleared
    here). ``bounds`` = (first row, last row + 1, jmin, jmax, imin, imax, active cell
    count, then the window touched since the fields were last written: row from, row
    to, column from, column to).
    """
    NY = V.shape[0]
    if scan and parallel:
        _row_extents(V, lo, hi, ra, rb)
    elif scan:
        _row_extents_serial(V, lo, hi, ra, rb)
    else:
        for j in range(NY):
            if j < bounds[B.ROW_FIRST] or j >= bounds[B.ROW_END]:
                ra[j] = 0
                rb[j] = 0
    gj, gi, sj, si, gtype = ghosts[0], ghosts[1], ghosts[2], ghosts[3], ghosts[4]
    for m in range(gj.size):
        if gtype[m] == LOOPED and V[sj[m], si[m]] > 0.0:
            _occupy(ra, rb, gj[m], gi[m])
    nj, ni = inflow[0], inflow[1]
    for m in range(nj.size):
        if V[nj[m], ni[m]] > 0.0:
            _occupy(ra, rb, nj[m], ni[m])
    jmin, jmax, imin, imax = bounds[B.JMIN], bounds[B.JMAX], bounds[B.IMIN], bounds[B.IMAX]
    for j in range(NY):
        a, b = 1 << 60, -1
        for k in range(max(0, j - halo), min(NY, j + halo + 1)):
            if ra[k] < rb[k]:
                a = min(a, ra[k])
                b = max(b, rb[k])
        if b < 0 or j < jmin or j >= jmax:
            lo[j] = 0
            hi[j] = 0
        else:
            lo[j] = max(imin, a - halo)
            hi[j] = min(imax, b + halo)
    first, last, count = -1, -1, 0
    for j in range(NY):
        if lo[j] < hi[j]:
            if first < 0:
                first = j
            last = j + 1
            count += hi[j] - lo[j]
            bounds[B.WIN_I0] = min(bounds[B.WIN_I0], lo[j])
            bounds[B.WIN_I1] = max(bounds[B.WIN_I1], hi[j])
    if first >= 0:
        bounds[B.WIN_J0] = min(bounds[B.WIN_J0], first)
        bounds[B.WIN_J1] = max(bounds[B.WIN_J1], last)
    bounds[B.ROW_FIRST] = max(first, 0)
    bounds[B.ROW_END] = max(last, 0)
    bounds[B.CELLS] = count


@njit(cache=True)
def _row_max(values, r0, r1):
    """Largest of ``values[r0:r1]`` (non-negative measures; 0 for no rows)."""
    top = 0.0
    for j in range(r0, r1):
        top = max(top, values[j])
    return top


@njit(cache=True)
def inflow_rate(state, c2, inflow, g, dx, dy):
    """CFL rate of the inflow nodes (they may lie outside the measured cells)."""
    V, PX, PY = state
    nj, ni = inflow[0], inflow[1]
    lam = 0.0
    for m in range(nj.size):
        v = V[nj[m], ni[m]]
        if v > 0.0:
            cc = c2[nj[m], ni[m]]
            a = math.sqrt(g * cc * cc * v)
            lam = max(
                lam, (abs(PX[nj[m], ni[m]]) / v + a) / dx + (abs(PY[nj[m], ni[m]]) / v + a) / dy
            )
    return lam


# -- sources ---------------------------------------------------------------------------
@njit(cache=True)
def hydrograph_volume(times, q, n, t0, t1):
    """Exact ∫ Q dt over ``[t0, t1]`` of a piecewise-linear hydrograph (zero outside)."""
    total = 0.0
    for k in range(n - 1):
        a = max(t0, times[k])
        b = min(t1, times[k + 1])
        if b <= a:
            continue
        span = times[k + 1] - times[k]
        qa = q[k] + (q[k + 1] - q[k]) * (a - times[k]) / span
        qb = q[k] + (q[k + 1] - q[k]) * (b - times[k]) / span
        total += 0.5 * (qa + qb) * (b - a)
    return total


@njit(cache=True)
def add_inflows(V, z, c2, inflow, t0, t1, cell_area, zmin, acc):
    """Add the volume of each hydrograph over ``[t0, t1]`` evenly to its nodes."""
    nj, ni, offsets, times, q, lengths = inflow
    for k in range(lengths.size):
        vol = hydrograph_volume(times[k], q[k], lengths[k], t0, t1)
        if vol <= 0.0:
            continue
        count = offsets[k + 1] - offsets[k]
        dv = vol / (count * cell_area)
        for m in range(offsets[k], offsets[k + 1]):
            V[nj[m], ni[m]] += dv
            # potential energy the added volume brings: height above zmin plus the
            # pressure head of the column it joins (generously, the full depth)
            head = z[nj[m], ni[m]] - zmin + c2[nj[m], ni[m]] * V[nj[m], ni[m]]
            acc[ACC_ENERGY_IN] += 2.0 * dv * cell_area * head
        acc[ACC_INFLOW] += vol


@njit(cache=True)
def entrain(state, z, erodible, c2, cth, gx, gy, st, lo, hi, dt, coefficient, thr, zmin):
    """McDougall & Hungr (2005) growth ``dh/dt = E_s h |w|`` limited by the erodible layer.

    The eroded bed-normal thickness ``dh`` joins the flow at rest (volume per map
    area ``dh / cosθ``) and lowers the bed by the same vertical amount. Returns the
    entrained volume per unit map area summed over cells, and that volume times its
    height above ``zmin``.
    """
    V, PX, PY = state
    total = 0.0
    energy = 0.0
    for j in range(V.shape[0]):
        for i in range(lo[j], hi[j]):
            if st[j, i] != CORE or erodible[j, i] <= 0.0:
                continue
            h = V[j, i] * cth[j, i]
            if h < thr:
                continue
            w = bed_speed(V[j, i], PX[j, i], PY[j, i], gx[j, i], gy[j, i])
            dh = min(erodible[j, i], coefficient * h * w * dt)
            if dh <= 0.0:
                continue
            dv = dh / cth[j, i]
            V[j, i] += dv
            z[j, i] -= dv
            erodible[j, i] -= dh
            total += dv
            energy += 2.0 * dv * (z[j, i] - zmin + c2[j, i] * V[j, i])
    return total, energy


# -- one step and the loop -------------------------------------------------------------
@njit(cache=True)
def _stage(
    src,
    dst,
    base,
    geom,
    faces,
    work,
    active,
    rows,
    ghosts,
    dt,
    dx,
    dy,
    order,
    g,
    thr,
    theta,
    kind,
    params,
    heun_final,
    final,
    parallel,
    parts,
    peaks,
    t,
    rho,
    arrival,
    curvature,
    kacc,
    watch,
    track,
    fluxes,
):
    """One stage ``dst = src + dt L(src)`` with friction; returns the volume to open boundaries.

    With ``track > 0`` what crosses each face is added to ``fluxes`` with that weight
    (1 at first order, 1/2 per Heun stage): see :func:`runout.depthavg._mass.track_fluxes`.

    ``base`` is the state at the start of the step (used by the final Heun stage). The
    ``final`` stage of a step measures the new state into ``rows`` and the occupied
    columns into ``active``. ``parts`` is the number of row chunks (threads). The first
    stage records the peaks of its source, the accepted state at time ``t``.
    """
    V, PX, PY = src
    V1, PX1, PY1 = dst
    z, c2, cth, gx, gy, zfx, zfy, st, hxx, hxy, hyy, bent = geom
    XM, YM, ADX, ADY = faces
    held, fac, outflow, DPX, DPY, UX, UY, BX, BY = work
    lo, hi, ra, rb, bounds = active
    NY = V.shape[0]
    r0, r1 = bounds[B.ROW_FIRST], bounds[B.ROW_END]  # the rows with active cells
    w0, w1 = max(0, r0 - 2), min(NY, r1 + 2)  # and with the first pass's window
    fill_ghosts(V, PX, PY, ghosts, max(0, r0 - 3), r1 + 3)
    record = not heun_final  # the first stage's source is the accepted state at time t
    hmax, smax, pmax, tarr = peaks
    if parallel:
        prepare(
            V, PX, PY, z, c2, cth, gx, gy, st, lo, hi, w0, w1, g, thr, True, V1, PX1, PY1,
            UX, UY, BX, BY, record, t, rho, arrival, hmax, smax, pmax, tarr,
        )  # fmt: skip
    else:
        prepare_serial(
            V, PX, PY, z, c2, cth, gx, gy, st, lo, hi, w0, w1, g, thr, True, V1, PX1, PY1,
            UX, UY, BX, BY, record, t, rho, arrival, hmax, smax, pmax, tarr,
        )  # fmt: skip
    fill_looped_weights(BX, BY, ghosts)
    chunks = np.empty(parts + 1, dtype=np.int64)
    split_rows(lo, hi, r0, r1, parts, chunks)
    buffers = np.zeros((parts, BUFFER_ROWS, V.shape[1]))
    if parallel:
        sweep(
            V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
            lo, hi, chunks, buffers, order, g, thr, theta, dt, dx, dy, kind, params,
            XM, YM, PX1, PY1, held, heun_final, base[0], base[1], base[2], DPX, DPY,
            hxx, hxy, hyy, curvature, ADX, ADY, bent,
        )  # fmt: skip
    else:
        sweep_serial(
            V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
            lo, hi, chunks, buffers, order, g, thr, theta, dt, dx, dy, kind, params,
            XM, YM, PX1, PY1, held, heun_final, base[0], base[1], base[2], DPX, DPY,
            hxx, hxy, hyy, curvature, ADX, ADY, bent,
        )  # fmt: skip
    fill_looped_flags(held, fac, ghosts)
    if parallel:
        outflow_factors(V, st, lo, hi, r0, r1, dt, dx, dy, XM, YM, held, fac, ADX, ADY)
    else:
        outflow_factors_serial(V, st, lo, hi, r0, r1, dt, dx, dy, XM, YM, held, fac, ADX, ADY)
    fill_looped_flags(held, fac, ghosts)
    if parallel:
        mass_update(
            V, st, lo, hi, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1, PY1, outflow,
            final, heun_final, base[0], c2, gx, gy, g, rows[0], rows[1], rows[2], rows[3],
            rows[4], rows[5], ra, rb, chunks, buffers, ADX, ADY, peaks[3], arrival,
            rows[6], rows[7], kacc, rows[8], watch, UX, UY, track, fluxes,
        )  # fmt: skip
    else:
        mass_update_serial(
            V, st, lo, hi, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1, PY1, outflow,
            final, heun_final, base[0], c2, gx, gy, g, rows[0], rows[1], rows[2], rows[3],
            rows[4], rows[5], ra, rb, chunks, buffers, ADX, ADY, peaks[3], arrival,
            rows[6], rows[7], kacc, rows[8], watch, UX, UY, track, fluxes,
        )  # fmt: skip
    return outflow[r0:r1].sum()


@njit(cache=True)
def advance(
    state,
    stage1,
    stage2,
    geom,
    faces,
    work,
    rows,
    active,
    peaks,
    ghosts,
    inflow,
    erodible,
    settings,
    kind,
    params,
    t,
    t_stop,
    max_steps,
    acc,
    where,
    fluxes,
):
    """Advance the state from ``t`` towards ``t_stop``.

    ``settings`` is ``np.array(Settings(...))`` (float64; see :class:`Settings` for
    the slots). Its ``threads`` is the number of row chunks of the parallel kernels
    (no ``numba.get_num_threads`` in here: a compiled call of it is a dynamic global
    and would keep this function out of the cache).
    Returns ``(t, steps, status)``; ``where`` receives ``(row, column)`` of a failure.
    The state is only committed after a step passed its checks.
    """
    dx = settings[S_DX]
    dy = settings[S_DY]
    g = settings[S_G]
    cfl = settings[S_CFL]
    thr = settings[S_THR]
    theta = settings[S_THETA]
    fixed_dt = settings[S_FIXED_DT]
    rho = settings[S_RHO]
    arrival = settings[S_ARRIVAL]
    rest_speed = settings[S_REST_SPEED]
    entrainment = settings[S_ENTRAINMENT]
    energy_budget = settings[S_ENERGY_BUDGET]
    max_dt = settings[S_MAX_DT]
    inflow_end = settings[S_INFLOW_END]
    zmin = settings[S_ZMIN]
    order = int(settings[S_ORDER])
    halo = int(settings[S_HALO])
    stop_fraction = settings[S_STOP_FRACTION]
    threads = max(1, int(settings[S_THREADS]))
    curvature = settings[S_CURVATURE] != 0.0
    track = settings[S_TRACK] != 0.0
    # the acceleration term of the CFL rate (cell_measures); none with a fixed step, whose
    # Courant number is then the plain wave rate times dt
    kacc = 0.0 if fixed_dt > 0.0 else 4.0 * g * cfl / min(dx, dy)
    lo, hi, ra, rb, bounds = active
    z, c2, cth, gx, gy, zfx, zfy, st, hxx, hxy, hyy, bent = geom
    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r, new_r, cr_r = rows
    cell_area = dx * dy
    steps = 0
    status = -1
    while t < t_stop and steps < max_steps:
        lam = acc[ACC_LAMBDA]
        if fixed_dt > 0.0:
            dt = fixed_dt
        elif lam > 0.0:
            dt = cfl / lam
        else:
            dt = max_dt
        dt = min(dt, max_dt, t_stop - t)
        if t_stop - (t + dt) < 1e-12 * max(1.0, t_stop):
            dt = t_stop - t
        par = threads > 1 and bounds[B.CELLS] >= PARALLEL_MIN_CELLS
        parts = threads if par else 1
        r0, r1 = bounds[B.ROW_FIRST], bounds[B.ROW_END]  # the rows the stages update and measure
        # the rest test's finer measures (material crossing faces, new arrivals) only
        # once every thick cell moves slower than rest_speed (they cannot end a run
        # before): no cost while the flow runs
        watch = rest_speed >= 0.0 and acc[ACC_THICK_SPEED] < rest_speed
        weight = (1.0 if order == 1 else 0.5) if track else 0.0
        out = _stage(
            state, stage1, state, geom, faces, work, active, rows, ghosts, dt, dx, dy,
            order, g, thr, theta, kind, params, False, order == 1, par, parts,
            peaks, t, rho, arrival, curvature, kacc, watch, weight, fluxes,
        )  # fmt: skip
        new = stage1
        if order == 2:
            out2 = _stage(
                stage1, stage2, state, geom, faces, work, active, rows, ghosts, dt, dx, dy,
                order, g, thr, theta, kind, params, True, True, par, parts,
                peaks, t, rho, arrival, curvature, kacc, watch, weight, fluxes,
            )  # fmt: skip
            out = 0.5 * (out + out2)
            new = stage2
        for j in range(r0, r1):
            if bad_r[j] >= 0:
                where[0] = j
                where[1] = bad_r[j]
                status = NON_FINITE
                break
        if status >= 0:
            break
        ke = ke_r[r0:r1].sum() * cell_area
        if ke > energy_budget + g * acc[ACC_ENERGY_IN]:
            j = r0 + int(np.argmax(sp_r[r0:r1]))
            where[0] = j
            where[1] = arg_r[j]
            acc[ACC_KINETIC] = ke
            status = ENERGY_GROWTH
            break
        # the step is accepted
        acc[ACC_COURANT] = max(acc[ACC_COURANT], dt * lam)
        copy_active(new, state, lo, hi, r0, r1, 0, par)
        acc[ACC_OUTFLOW] += out
        add_inflows(state[0], z, c2, inflow, t, t + dt, cell_area, zmin, acc)
        if entrainment > 0.0:
            gained, energy = entrain(
                state, z, erodible, c2, cth, gx, gy, st, lo, hi, dt, entrainment, thr, zmin
            )
            if gained > 0.0:
                acc[ACC_ENTRAINED] += gained * cell_area
                acc[ACC_ENERGY_IN] += energy * cell_area
                j0 = max(0, bounds[B.ROW_FIRST] - 2)
                j1 = min(z.shape[0], bounds[B.ROW_END] + 2)
                copy_ghost_geometry((z,), ghosts, j0, j1)
                face_beds(z, st, zfx, zfy, j0, j1)
                cell_geometry(z, st, dx, dy, c2, cth, gx, gy, j0, j1)
                copy_ghost_geometry((c2, cth, gx, gy), ghosts, j0, j1)
                bed_curvature(gx, gy, st, dx, dy, hxx, hxy, hyy, j0, j1)
                copy_ghost_geometry((hxx, hxy, hyy), ghosts, j0, j1)
                bend_flags(gx, gy, bent, j0, j1)
        t += dt
        steps += 1
        update_active(state[0], lo, hi, halo, ra, rb, bounds, inflow, ghosts, par, False)
        acc[ACC_LAMBDA] = max(_row_max(lam_r, r0, r1), inflow_rate(state, c2, inflow, g, dx, dy))
        acc[ACC_KINETIC] = ke
        acc[ACC_PEAK_KINETIC] = max(acc[ACC_PEAK_KINETIC], ke)
        top = _row_max(sp_r, r0, r1)
        acc[ACC_MAX_SPEED] = top
        acc[ACC_PEAK_SPEED] = max(acc[ACC_PEAK_SPEED], top)
        # at rest: nothing moved in two consecutive steps (a fixed point: every cell
        # held, every face locked); or, after moving, every cell at least `arrival`
        # thick slower than rest_speed and the front (the cells reaching `arrival`)
        # not advancing (films may drain on for ever on slopes steeper than the
        # friction angle: they do not keep a run going); or, if asked, the kinetic
        # energy below stop_fraction of its peak
        acc[ACC_STILL_STEPS] = acc[ACC_STILL_STEPS] + 1.0 if mov_r[r0:r1].sum() == 0 else 0.0
        thick_top = _row_max(tk_r, r0, r1)
        acc[ACC_THICK_SPEED] = thick_top
        if rest_speed >= 0.0 and t >= inflow_end:
            settled = (
                watch
                and acc[ACC_PEAK_SPEED] > 2.0 * rest_speed
                and thick_top < rest_speed
                and _row_max(cr_r, r0, r1) < rest_speed
                and new_r[r0:r1].sum() == 0
            )
            if (
                acc[ACC_STILL_STEPS] >= 2.0
                or settled
                or (stop_fraction > 0.0 and ke < stop_fraction * acc[ACC_PEAK_KINETIC])
            ):
                status = AT_REST
                break
    # the peaks of the last accepted state (each step records its starting state)
    par = threads > 1 and bounds[B.CELLS] >= PARALLEL_MIN_CELLS
    if par:
        record_peaks(state[0], state[1], state[2], cth, gx, gy, st, lo, hi, t, rho, arrival,
                     peaks[0], peaks[1], peaks[2], peaks[3])  # fmt: skip
    else:
        record_peaks_serial(state[0], state[1], state[2], cth, gx, gy, st, lo, hi, t, rho,
                            arrival, peaks[0], peaks[1], peaks[2], peaks[3])  # fmt: skip
    if status < 0:
        status = REACHED if t >= t_stop else BUDGET
    return t, steps, status
