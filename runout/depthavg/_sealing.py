"""The CFL rate of a step, leaving out deposits sealed at rest.

A cell is *locked* in a step when it was held at rest (:mod:`runout.depthavg._stage`:
it was and stayed exactly at rest) and none of its four faces carried mass (each face
between two held cells and held itself, :func:`runout.depthavg._mass._open`): its state
did not change in that step. It is *sealed* when every cell within ``SEAL_RADIUS``
cells of it (a square, diagonals included) is locked as well. At first order a cell's
update reads its four neighbours, and whether it is held reads theirs, so a change
travels at most two cells per step: a sealed cell, three cells or more from anything
that moved, does not change in the next step either, and its wave speed ``sqrt(g h)``
— in a deposit several metres thick the fastest on the map — need not limit that step.

The rate of the next step is then the largest of

* the CFL rate of the cells that are not sealed (:func:`open_rate`), and
* ``C`` times the rate of all cells, ``C`` the CFL number, so that a sealed cell runs
  at a Courant number of at most 1, the stability limit of the first-order scheme,
  even if it is set moving after all (material added by an exchange, a hold decided
  differently at the new step).

With the default ``C = 0.4`` a step grows by up to 2.5 times. Only at first order, with
an adaptive step, after the inflows have ended and without entrainment (the driver
decides: :func:`runout.depthavg._driver.advance`), and once fewer than half the active
cells move (before, sealed cells are too few to pay for the search).
The sealed cells themselves do not change; what still moves changes as a first-order
result does with its time step (tests/depthavg/test_sealing.py: a slide's deposit within
7.3 mm of its 0.5 m release thickness, its front in the same cell).
"""

from __future__ import annotations

from numba import njit, prange

from runout.depthavg._measures import cell_measures, cfl_rate, occupies
from runout.depthavg._reconstruct import CLOSED, CORE
from runout.depthavg._twin import parallel_and_serial

SEAL_RADIUS = 2
"""Cells around a sealed cell that must be locked too (first order: a change travels
two cells per step, one through the fluxes and one through the hold)."""


@njit(cache=True, forceinline=True, error_model="numpy")
def _locked(j, i, lo, hi, r0, r1, st, held, ADX, ADY):
    """Whether cell ``(j, i)`` kept its state in the step (1) or may have changed (0).

    Cells outside the active set and closed cells are never updated; an open or looped
    ghost follows its neighbours and counts as changed.
    """
    s = st[j, i]
    if s == CLOSED:
        return 1
    if j < r0 or j >= r1 or i < lo[j] or i >= hi[j]:
        return 1 if s == CORE else 0
    if s != CORE or held[j, i] != 1:
        return 0
    shut = (
        held[j, i + 1] == 1 and ADX[j, i] == 1
        and held[j, i - 1] == 1 and ADX[j, i - 1] == 1
        and held[j + 1, i] == 1 and ADY[j, i] == 1
        and held[j - 1, i] == 1 and ADY[j - 1, i] == 1
    )  # fmt: skip
    return 1 if shut else 0


def _lock_rows(lo, hi, r0, r1, st, held, ADX, ADY, locked):
    """``locked[j, i]`` (:func:`_locked`) over the active cells ``lo[j] <= i < hi[j]``."""
    for j in prange(r0, r1):
        for i in range(lo[j], hi[j]):
            locked[j, i] = _locked(j, i, lo, hi, r0, r1, st, held, ADX, ADY)


@njit(cache=True, forceinline=True, error_model="numpy")
def _sealed(j, i, lo, hi, r0, r1, st, held, ADX, ADY, locked):
    """Whether every cell within ``SEAL_RADIUS`` of active cell ``(j, i)`` is locked
    (``locked`` over the active cells, :func:`_locked` elsewhere); stops at the first
    that is not."""
    NY, NX = st.shape
    R = SEAL_RADIUS
    if locked[j, i] != 1:
        return False
    for k in range(max(1, j - R), min(NY - 1, j + R + 1)):
        inside = r0 <= k < r1
        for m in range(max(1, i - R), min(NX - 1, i + R + 1)):
            if inside and lo[k] <= m < hi[k]:
                ok = locked[k, m]
            else:
                ok = _locked(k, m, lo, hi, r0, r1, st, held, ADX, ADY)
            if ok != 1:
                return False
    return True


def _open_rates(V, PX, PY, st, c2, cth, gx, gy, g, rdx, rdy, kacc, thr, lo, hi, r0, r1,
                held, ADX, ADY, locked, lam_r):  # fmt: skip
    """``lam_r[j]``: the CFL rate of row ``j``'s occupied core cells that are not sealed
    (as :func:`~runout.depthavg._measures.measure_row` forms it: from the row's largest
    wave rate and slope term; 0 for a row with none)."""
    for j in prange(r0, r1):
        rate = 0.0
        slope = 0.0
        for i in range(lo[j], hi[j]):
            if st[j, i] != CORE or not occupies(V[j, i], cth[j, i], CORE, thr):
                continue
            if _sealed(j, i, lo, hi, r0, r1, st, held, ADX, ADY, locked):
                continue
            r, _, _, q = cell_measures(V[j, i], PX[j, i], PY[j, i], c2[j, i], gx[j, i],
                                       gy[j, i], g, rdx, rdy, kacc)  # fmt: skip
            rate = max(rate, r)
            slope = max(slope, q)
        lam_r[j] = cfl_rate(rate, slope)


lock_rows, lock_rows_serial = parallel_and_serial(_lock_rows)
open_rates, open_rates_serial = parallel_and_serial(_open_rates)


@njit(cache=True, error_model="numpy")
def open_rate(state, geom, held, ADX, ADY, lo, hi, r0, r1, g, rdx, rdy, kacc, thr,
              locked, lam_r, parallel):  # fmt: skip
    """The CFL rate of the cells of ``state`` that are not sealed (module docstring).

    ``held``, ``ADX``, ``ADY`` are the flags of the step just taken, ``lo, hi, r0,
    r1`` its active set; ``locked`` (uint8, the raster's shape) and ``lam_r`` (one
    per row) are scratch.
    """
    V, PX, PY = state
    c2, cth, gx, gy, st = geom[1], geom[2], geom[3], geom[4], geom[7]
    if r0 >= r1:
        return 0.0
    if parallel:
        lock_rows(lo, hi, r0, r1, st, held, ADX, ADY, locked)
        open_rates(V, PX, PY, st, c2, cth, gx, gy, g, rdx, rdy, kacc, thr, lo, hi, r0, r1,
                   held, ADX, ADY, locked, lam_r)  # fmt: skip
    else:
        lock_rows_serial(lo, hi, r0, r1, st, held, ADX, ADY, locked)
        open_rates_serial(V, PX, PY, st, c2, cth, gx, gy, g, rdx, rdy, kacc, thr, lo, hi,
                          r0, r1, held, ADX, ADY, locked, lam_r)  # fmt: skip
    top = 0.0
    for j in range(r0, r1):
        top = max(top, lam_r[j])
    return top
