"""Ghost cells at open and looped edges: the state, flags and weights they copy."""

from __future__ import annotations

from numba import njit

from runout.depthavg._reconstruct import LOOPED, OPEN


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
