"""The active set: the cells holding material, widened by a halo, row by row.

``lo[j]:hi[j]`` are row ``j``'s active columns; ``bounds`` (named slots in
:mod:`runout.depthavg._bounds`) the rows that hold any, the limits, the count and the
window touched since the fields were last written.
"""

from __future__ import annotations

from numba import njit, prange

from runout.depthavg import _bounds as B
from runout.depthavg._measures import occupies
from runout.depthavg._reconstruct import LOOPED
from runout.depthavg._twin import parallel_and_serial


def _row_extents_kernel(V, cth, st, thr, lo, hi, ra, rb):
    NY = V.shape[0]
    for j in prange(NY):
        a, b = hi[j], lo[j]
        for i in range(lo[j], hi[j]):
            if occupies(V[j, i], cth[j, i], st[j, i], thr):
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
def update_active(
    V, cth, st, thr, lo, hi, halo, ra, rb, bounds, inflow, ghosts, parallel=True, scan=True
):
    """Active columns: cells holding material, widened by ``halo`` in x and y.

    Core cells count where they are at least ``thr`` thick (``cth``: cosθ, ``st``:
    status; :func:`~runout.depthavg._measures.occupies`): the films a run leaves
    behind do not keep their rows active.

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
        _row_extents(V, cth, st, thr, lo, hi, ra, rb)
    elif scan:
        _row_extents_serial(V, cth, st, thr, lo, hi, ra, rb)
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
