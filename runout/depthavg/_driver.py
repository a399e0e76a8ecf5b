"""The time loop of the depth-averaged solver, compiled as a whole.

:func:`advance` runs steps until a target time, a step budget, rest, or a blow-up,
without returning to Python: ghost fill, one or two stages (first order, or MUSCL
with Heun's SSP-RK2), inflow hydrographs, entrainment, stability checks, peak
fields and the active set. Only rows and columns of the active set (wet cells and a
halo) are touched, so a step costs what the flow covers.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from runout.depthavg import _bounds as B
from runout.depthavg._accumulators import (
    ACC_COURANT,
    ACC_ENERGY_IN,
    ACC_ENTRAINED,
    ACC_INFLOW,
    ACC_KINETIC,
    ACC_LAMBDA,
    ACC_MAX_SPEED,
    ACC_MECHANICAL,
    ACC_OUTFLOW,
    ACC_PEAK_KINETIC,
    ACC_PEAK_SPEED,
    ACC_SIZE,
    ACC_STILL_STEPS,
    ACC_THICK_SPEED,
)
from runout.depthavg._active import update_active
from runout.depthavg._geometry import (
    bed_curvature,
    bend_flags,
    cell_geometry,
    copy_ghost_geometry,
    face_beds,
)
from runout.depthavg._ghosts import fill_ghosts, fill_looped_flags, fill_looped_weights
from runout.depthavg._inputs import add_inflows, entrain, inflow_rate
from runout.depthavg._mass import (
    mass_update,
    mass_update_serial,
    outflow_factors,
    outflow_factors_serial,
)
from runout.depthavg._measures import measure_row, mechanical_energy, record_peak
from runout.depthavg._reconstruct import CORE
from runout.depthavg._sealing import open_rate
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

__all__ = [  # (the accumulator slots and update_active re-exported for the component)
    "ACC_COURANT",
    "ACC_ENERGY_IN",
    "ACC_ENTRAINED",
    "ACC_INFLOW",
    "ACC_KINETIC",
    "ACC_LAMBDA",
    "ACC_MAX_SPEED",
    "ACC_MECHANICAL",
    "ACC_OUTFLOW",
    "ACC_PEAK_KINETIC",
    "ACC_PEAK_SPEED",
    "ACC_SIZE",
    "ACC_STILL_STEPS",
    "ACC_THICK_SPEED",
    "AT_REST",
    "BUDGET",
    "ENERGY_GROWTH",
    "NON_FINITE",
    "PARALLEL_MIN_CELLS",
    "REACHED",
    "SENTINEL",
    "Settings",
    "advance",
    "measure",
    "record_peaks",
    "record_peaks_serial",
    "update_active",
]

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
SENTINEL = 5  # material reached one of the watched cells (``sentinels``)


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
    mech_budget: float  # mechanical energy the material can have (0: no check)
    seal: float  # 1: deposits sealed at rest leave the CFL rate (runout.depthavg._sealing)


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
S_MECH_BUDGET = 21
S_SEAL = 22

MECH_TOLERANCE = 1.01
"""A run whose mechanical energy exceeds its bound by more than 1 % has blown up."""

MECH_EVERY = 4
"""Steps between the checks of the mechanical energy (its cost: one pass over the active cells)."""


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
    args = (src[0], src[1], src[2], dst[0], dst[1], dst[2], lo, hi, j0, j1, pad)
    if parallel:
        _copy3(*args)
    else:
        _copy3_serial(*args)


@njit(cache=True)
def measure(state, c2, cth, gx, gy, st, lo, hi, g, dx, dy, kacc, tarr, arrival, thr, rows,
            watch):  # fmt: skip
    """Per row: CFL rate, kinetic energy, max speed (and column), moving cells, first NaN,
    and for the rest test the top speed of thick cells and, with ``watch``, the cells
    newly reached (:func:`~runout.depthavg._measures.measure_row`).

    A one-off scan of the whole map (when the fields are read in), so serial: a parallel
    twin cost seconds of compiling for milliseconds of scanning. (``watch`` is an
    argument, not the literal ``False``, and the rows are int64: :func:`measure_row` is
    then compiled once, for this and for the time loop.)
    """
    V, PX, PY = state
    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r, new_r, _ = rows
    NY, NX = V.shape
    rdx, rdy = 1.0 / dx, 1.0 / dy
    scratch = np.empty((4, NX))
    for j in range(NY):
        measure_row(V, PX, PY, st, c2, gx, gy, g, rdx, rdy, kacc, j, lo[j], hi[j], scratch,
                    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, cth, tarr, arrival, tk_r,
                    new_r, watch, thr)  # fmt: skip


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


@njit(cache=True)
def _row_max(values, r0, r1):
    """Largest of ``values[r0:r1]`` (non-negative measures; 0 for no rows)."""
    top = 0.0
    for j in range(r0, r1):
        top = max(top, values[j])
    return top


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
    # each kernel's arguments written once, for its parallel or its serial twin
    args = (
        V, PX, PY, z, c2, cth, gx, gy, st, lo, hi, w0, w1, g, thr, True, V1, PX1, PY1,
        UX, UY, BX, BY, record, t, rho, arrival, hmax, smax, pmax, tarr,
    )  # fmt: skip
    if parallel:
        prepare(*args)
    else:
        prepare_serial(*args)
    fill_looped_weights(BX, BY, ghosts)
    chunks = np.empty(parts + 1, dtype=np.int64)
    split_rows(lo, hi, r0, r1, parts, chunks)
    buffers = np.zeros((parts, BUFFER_ROWS, V.shape[1]))
    args = (
        V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
        lo, hi, chunks, buffers, order, g, thr, theta, dt, dx, dy, kind, params,
        XM, YM, PX1, PY1, held, heun_final, base[0], base[1], base[2], DPX, DPY,
        hxx, hxy, hyy, curvature, ADX, ADY, bent,
    )  # fmt: skip
    if parallel:
        sweep(*args)
    else:
        sweep_serial(*args)
    fill_looped_flags(held, fac, ghosts)
    args = (V, st, lo, hi, r0, r1, dt, dx, dy, XM, YM, held, fac, ADX, ADY)
    if parallel:
        outflow_factors(*args)
    else:
        outflow_factors_serial(*args)
    fill_looped_flags(held, fac, ghosts)
    args = (
        V, st, lo, hi, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1, PY1, outflow,
        final, heun_final, base[0], c2, gx, gy, g, rows[0], rows[1], rows[2], rows[3],
        rows[4], rows[5], ra, rb, chunks, buffers, ADX, ADY, peaks[3], arrival,
        rows[6], rows[7], kacc, rows[8], watch, UX, UY, track, fluxes,
    )  # fmt: skip
    if parallel:
        mass_update(*args)
    else:
        mass_update_serial(*args)
    return outflow[r0:r1].sum()


@njit(cache=True)
def _any_wet(V, cells):
    """Whether any of the cells ``(row, column)`` holds material."""
    for k in range(cells.shape[0]):
        if V[cells[k, 0], cells[k, 1]] > 0.0:
            return True
    return False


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
    sentinels,
):
    """Advance the state from ``t`` towards ``t_stop``.

    ``settings`` is ``np.array(Settings(...))`` (float64; see :class:`Settings` for
    the slots). Its ``threads`` is the number of row chunks of the parallel kernels
    (no ``numba.get_num_threads`` in here: a compiled call of it is a dynamic global
    and would keep this function out of the cache).
    Returns ``(t, steps, status)``; ``where`` receives ``(row, column)`` of a failure.
    The state is only committed after a step passed its checks. ``sentinels`` (int64,
    ``(n, 2)``: rows and columns of the padded arrays) are watched cells: the loop stops
    after the first accepted step that leaves material in one of them (status
    ``SENTINEL``, unless the same step ended the run at rest), as a caller looking at them
    after every step would (the dormant DEM zones of :mod:`runout.coupling`).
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
    # The stages' flags as run-time booleans, not the literals True and False: Numba
    # compiles a callee once per literal it is passed, and _stage with all it calls is
    # most of the solver's compile time. (``order`` is 1 or 2, so ``never`` is False.)
    heun = order == 2
    never = order < 0
    stop_fraction = settings[S_STOP_FRACTION]
    threads = max(1, int(settings[S_THREADS]))
    curvature = settings[S_CURVATURE] != 0.0
    track = settings[S_TRACK] != 0.0
    mech_budget = settings[S_MECH_BUDGET]
    # the acceleration term of the CFL rate (cell_measures); none with a fixed step, whose
    # Courant number is then the plain wave rate times dt
    kacc = 0.0 if fixed_dt > 0.0 else 4.0 * g * cfl / min(dx, dy)
    lo, hi, ra, rb, bounds = active
    z, c2, cth, gx, gy, zfx, zfy, st, hxx, hxy, hyy, bent = geom
    lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, tk_r, new_r, cr_r = rows
    cell_area = dx * dy
    # deposits sealed at rest leave the CFL rate (first order, adaptive step, no inflow
    # or entrainment left: runout.depthavg._sealing); its scratch
    seal = settings[S_SEAL] != 0.0 and order == 1 and fixed_dt <= 0.0 and entrainment <= 0.0
    held, ADX, ADY = work[0], faces[2], faces[3]
    locked = np.empty(state[0].shape, dtype=np.uint8)
    seal_r = np.zeros(state[0].shape[0])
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
            order, g, thr, theta, kind, params, never, not heun, par, parts,
            peaks, t, rho, arrival, curvature, kacc, watch, weight, fluxes,
        )  # fmt: skip
        new = stage1
        if order == 2:
            out2 = _stage(
                stage1, stage2, state, geom, faces, work, active, rows, ghosts, dt, dx, dy,
                order, g, thr, theta, kind, params, heun, heun, par, parts,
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
        # the shallow-water energy, kinetic and potential, never grows in a stable run
        # (a forced step past the Courant limit can grow it slowly, below the kinetic
        # bound above); looked at every MECH_EVERY steps, over the active set (the films
        # left outside it do not move: leaving out their potential energy only lowers
        # the sum against the budget, which counts every cell holding material)
        if mech_budget > 0.0 and steps % MECH_EVERY == 0:
            em = cell_area * mechanical_energy(
                new[0], new[1], new[2], z, c2, gx, gy, st, lo, hi, r0, r1, zmin, g
            )
            if em > MECH_TOLERANCE * mech_budget + g * acc[ACC_ENERGY_IN]:
                j = r0 + int(np.argmax(sp_r[r0:r1]))
                where[0] = j
                where[1] = arg_r[j]
                acc[ACC_KINETIC] = ke
                acc[ACC_MECHANICAL] = em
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
        # the rate of the next step: every occupied cell's, or, once fewer than half the
        # active cells move (a cheap gate: no search while a flow runs), that of the
        # cells not sealed in a deposit (a sealed cell then runs at a Courant number of
        # at most 1)
        lam_next = _row_max(lam_r, r0, r1)
        if seal and t + dt >= inflow_end and 2 * mov_r[r0:r1].sum() < bounds[B.CELLS]:
            lam_open = open_rate(
                state, geom, held, ADX, ADY, lo, hi, r0, r1, g, 1.0 / dx, 1.0 / dy, kacc,
                thr, locked, seal_r, par,
            )  # fmt: skip
            lam_next = max(lam_open, cfl * lam_next)
        t += dt
        steps += 1
        update_active(
            state[0], cth, st, thr, lo, hi, halo, ra, rb, bounds, inflow, ghosts, par, never
        )
        acc[ACC_LAMBDA] = max(lam_next, inflow_rate(state, c2, inflow, g, dx, dy))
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
        if _any_wet(state[0], sentinels):
            status = SENTINEL
            break
    # the peaks of the last accepted state (each step records its starting state)
    par = threads > 1 and bounds[B.CELLS] >= PARALLEL_MIN_CELLS
    args = (state[0], state[1], state[2], cth, gx, gy, st, lo, hi, t, rho, arrival,
            peaks[0], peaks[1], peaks[2], peaks[3])  # fmt: skip
    if par:
        record_peaks(*args)
    else:
        record_peaks_serial(*args)
    if status < 0:
        status = REACHED if t >= t_stop else BUDGET
    return t, steps, status
