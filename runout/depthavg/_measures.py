"""Measures of the state a stage produced (CFL rate, kinetic energy, speeds, rest) and
the peak fields (see :mod:`runout.depthavg._stage`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from runout.depthavg._reconstruct import CORE


@njit(cache=True, forceinline=True, error_model="numpy")
def occupies(v, cth, st, thr):
    """Whether a cell of volume ``v`` per map area keeps its row active.

    A core cell does where it is at least ``thr`` thick (bed-normal): a thinner film
    carries no momentum and exchanges nothing with films or dry cells, so it changes
    only next to a thicker cell, which brings it into the active set's halo. (A run
    leaves such films wherever it passed; counting them kept the whole path active
    after the flow had stopped.) Any other cell does as soon as it holds material.
    """
    return v * cth >= thr if st == CORE else v > 0.0


@njit(cache=True, error_model="numpy")
def measure_row(V, PX, PY, st, c2, gx, gy, g, rdx, rdy, kacc, j, la, lb, scratch,
                lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, cth, tarr, arrival, tk_r,
                new_r, watch, thr):  # fmt: skip
    """Measure the state of row ``j``'s columns ``la <= i < lb`` into the per-row arrays.

    CFL rate, kinetic energy, top speed and its column and moving cells of the core
    cells at least ``thr`` thick (films carry no momentum: they neither move nor
    accelerate during a step), and the first non-finite column
    (:func:`cell_measures`, :func:`add_cell`);
    for the rest test, the top speed of the cells at least ``arrival`` thick
    (``tk_r``) and, with ``watch``, the number of cells that have reached that
    thickness without an arrival time yet in ``tarr`` (``new_r``: the front advanced).
    ``scratch`` (4 rows of the raster's width) receives the per-cell measures of a
    vectorised pass; the sums are then taken in column order. The row's CFL rate is
    ``(r + sqrt(r² + q)) / 2`` with ``r`` and ``q`` the largest wave rate and slope term
    of its cells (:func:`cell_measures`; at least each cell's own rate, and exactly the
    wave rate on a flat bed). Returns the occupied columns ``first, last``
    (:func:`occupies`; ``lb, la`` if none).
    """
    if la < lb:
        for i in range(np.uint64(la), np.uint64(lb)):
            scratch[0, i], scratch[1, i], scratch[2, i], scratch[3, i] = cell_measures(
                V[j, i], PX[j, i], PY[j, i], c2[j, i], gx[j, i], gy[j, i], g, rdx, rdy, kacc
            )
    row = empty_row()
    bad = -1
    first, last = lb, la
    thick_top2 = 0.0
    arrived = 0
    slope_term = 0.0
    for i in range(la, lb):
        v = V[j, i]
        occupied = occupies(v, cth[j, i], st[j, i], thr)
        if occupied:
            first = min(first, i)
            last = i + 1
        if st[j, i] != CORE:
            continue
        px = PX[j, i]
        py = PY[j, i]
        if not (math.isfinite(v) and math.isfinite(px) and math.isfinite(py)):
            if bad < 0:
                bad = i
            continue
        # (films, thinner than ``thr``, carry no momentum and cannot move during the
        # step: no CFL rate, energy or speed; nor do they keep the row active)
        if not occupied:
            continue
        moving = px != 0.0 or py != 0.0
        row = add_cell(row, i, moving, scratch[0, i], scratch[1, i], scratch[2, i])
        slope_term = max(slope_term, scratch[3, i])
        if v * cth[j, i] >= arrival:
            if moving:
                thick_top2 = max(thick_top2, scratch[1, i])
            if watch and math.isnan(tarr[j, i]):
                arrived += 1
    rate, ke, top2, arg, count = row
    lam = cfl_rate(rate, slope_term)
    store_row((lam, ke, top2, arg, count), bad, j, lam_r, ke_r, sp_r, arg_r, mov_r, bad_r)
    tk_r[j] = math.sqrt(thick_top2)
    new_r[j] = arrived
    return first, last


@njit(cache=True, forceinline=True, error_model="numpy")
def empty_row():
    """The measures of a row before any cell: see :func:`add_cell`."""
    return 0.0, 0.0, 0.0, -1, 0


@njit(cache=True, forceinline=True, error_model="numpy")
def store_row(row, bad, j, lam_r, ke_r, sp_r, arg_r, mov_r, bad_r):
    """Row ``j``'s measures (:func:`add_cell`) and first non-finite column ``bad``
    into the per-row arrays; the top speed is the root of the top squared speed."""
    lam, ke, top2, arg, moving = row
    lam_r[j] = lam
    ke_r[j] = ke
    sp_r[j] = math.sqrt(top2)
    arg_r[j] = arg
    mov_r[j] = moving
    bad_r[j] = bad


@njit(cache=True, forceinline=True, error_model="numpy")
def cfl_rate(rate, slope_term):
    """The CFL rate ``λ = (r + sqrt(r² + q)) / 2`` from a wave rate ``r`` and a slope
    term ``q`` (:func:`cell_measures`; of a cell, or the largest of a set of cells)."""
    return 0.5 * (rate + math.sqrt(rate * rate + slope_term))


@njit(cache=True, forceinline=True, error_model="numpy")
def cell_measures(v, px, py, c2, gx, gy, g, rdx, rdy, kacc):
    """Wave rate, squared speed along the bed, kinetic energy and slope term of a cell.

    The wave rate is ``r = (|u| + a)/dx + (|v| + a)/dy`` with ``a = sqrt(g c2 W)``,
    ``W = c2 v``; ``rdx, rdy`` are the reciprocal spacings. A layer on a slope gains
    speed during the step, at up to ``A = g cos²θ |∇z|`` (map components: g sinθ cosθ),
    so the CFL rate ``λ`` is the one whose step ``dt = C/λ`` keeps
    ``(r + A dt / min(dx, dy)) dt <= C``: ``λ = (r + sqrt(r² + q)) / 2`` with the slope
    term ``q = kacc A / g``, ``kacc = 4 g C / min(dx, dy)`` (0: the wave rate alone) and
    ``|∇z|`` bounded by ``|∂z/∂x| + |∂z/∂y|`` (at most √2 times it; no root).
    :func:`measure_row` forms ``λ`` (:func:`cfl_rate`) from the row's largest ``r`` and
    ``q``. Without the slope term a thin layer released on a 75° slope, whose waves are
    slow, takes a first step of seconds in which it crosses cells. For a cell with
    ``v > 0``; branch-free (meaningless for ``v <= 0``, which :func:`add_cell` skips).
    """
    ux = px / v
    uy = py / v
    a = math.sqrt(g * c2 * c2 * v)
    rate = (abs(ux) + a) * rdx + (abs(uy) + a) * rdy
    uz = gx * ux + gy * uy
    w2 = ux * ux + uy * uy + uz * uz
    return rate, w2, 0.5 * v * w2, kacc * c2 * (abs(gx) + abs(gy))


@njit(cache=True, forceinline=True, error_model="numpy")
def add_cell(row, i, moving, lam_i, w2, ke_i):
    """Add wet cell ``i`` (its :func:`cell_measures`) to a row's measures.

    ``row`` = (CFL rate, kinetic energy, top squared speed along the bed, its column,
    moving cells); returns the updated tuple (the row's top speed is the square root
    of its top squared speed: one root per row, not per cell). Only moving cells
    (non-zero momentum) count for energy and speed.
    """
    lam, ke, top2, arg, count = row
    lam = max(lam, lam_i)
    if moving:
        count += 1
        ke += ke_i
        if w2 > top2:
            top2 = w2
            arg = i
    return lam, ke, top2, arg, count


@njit(cache=True, forceinline=True, error_model="numpy")
def record_peak(v, ux, uy, cth, gx, gy, t, rho, arrival, peak):
    """The peak values of a core cell holding ``v > 0`` at velocity ``(ux, uy)`` at time ``t``.

    ``peak`` = (thickness, speed, pressure ``ρv²``, first arrival) so far; returns them
    updated: the thickness everywhere; speed, pressure and arrival (time ``t``) where
    ``h >= arrival`` (films: no speed, pressure or arrival worth mapping). Scalars
    only (see :func:`_momentum`), branch-free.
    """
    hmax, smax, pmax, tarr = peak
    h = v * cth
    reached = h >= arrival
    w = speed_along_bed(ux, uy, gx, gy)
    faster = reached and w > smax
    return (
        h if h > hmax else hmax,
        w if faster else smax,
        rho * w * w if faster else pmax,
        t if (reached and math.isnan(tarr)) else tarr,
    )


@njit(cache=True, forceinline=True, error_model="numpy")
def bed_speed(V, PX, PY, gx, gy):
    """Speed along the bed from the map-projected momentum."""
    if V <= 0.0:
        return 0.0
    return speed_along_bed(PX / V, PY / V, gx, gy)


@njit(cache=True, forceinline=True, error_model="numpy")
def speed_along_bed(ux, uy, gx, gy):
    """Speed along the bed from the map-projected velocity and the bed gradient."""
    uz = gx * ux + gy * uy
    return math.sqrt(ux * ux + uy * uy + uz * uz)


@njit(cache=True)
def mechanical_energy(V, PX, PY, z, c2, gx, gy, st, lo, hi, r0, r1, zmin, g):
    """Kinetic plus potential energy (per unit density and cell area, m³/s²) of the core
    cells of rows ``r0 … r1 − 1``, columns ``lo[j] … hi[j] − 1``: ``½ |u|² V (1 + |∇z|²) +
    g V (z − zmin) + ½ g cos²θ V²`` a cell (``V`` volume per map area; the last term the
    pressure's energy). The shallow-water energy: it never grows in a stable run without
    sources."""
    total = 0.0
    for j in range(r0, r1):
        for i in range(lo[j], hi[j]):
            v = V[j, i]
            if st[j, i] != CORE or v <= 0.0:
                continue
            ke = 0.5 * (PX[j, i] ** 2 + PY[j, i] ** 2) / v * (1.0 + gx[j, i] ** 2 + gy[j, i] ** 2)
            total += ke + g * v * (z[j, i] - zmin) + 0.5 * g * c2[j, i] * v * v
    return total
