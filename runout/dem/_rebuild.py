"""Neighbour rebuild: the new Verlet list with the pair histories, or a cell order first.

With spatial sorting the particles are renumbered in the order of their cells before a
list is built, so that neighbours in space are neighbours in memory (the caller permutes
the per-particle arrays, :meth:`runout.dem.state.ParticleState.permute`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from runout.dem._layout import NPA, NPS, P_EI, P_EJ, P_EREF, P_ESTEPS, P_EW, P_NEN, P_WORST
from runout.dem.neighbours import build_grid_box, scan_pairs, transfer_history, wrap_positions


@njit(cache=True, error_model="numpy")
def _close_lost(
    lost, ptr, nbr, pst, pau, new_of_old, x, v, rad, mass, fixed, length, periodic, elim, rb
):
    """Close the energy audit of the old pairs ``lost`` (in contact at the last step, not in
    the new list): the last interval of their work, ``½ F_{n−1} (δ_{n−1} − δ_n)``, with
    ``δ_n`` from the current positions (minimum image on periodic axes), the reference
    energy raised to half the normal kinetic energy the pair leaves with; the largest ratio
    and the first offender go to ``rb`` (``P_*`` columns, new particle numbers).
    """
    n_old = ptr.shape[0] - 1
    for q in range(lost.shape[0]):
        k = lost[q]
        # the old row of pair k
        lo_, hi_ = 0, n_old
        while hi_ - lo_ > 1:
            mid = (lo_ + hi_) // 2
            if ptr[mid] <= k:
                lo_ = mid
            else:
                hi_ = mid
        i = new_of_old[lo_]
        j = new_of_old[nbr[k]]
        r2 = 0.0
        dv = 0.0
        for a in range(3):
            d = x[i, a] - x[j, a]
            if periodic[a]:
                d -= length[a] * math.floor(d / length[a] + 0.5)
            r2 += d * d
            dv += (v[i, a] - v[j, a]) * d
        r = math.sqrt(r2)
        dnew = rad[i] + rad[j] - r
        wk = pau[k, 0] + 0.5 * pst[k, 1] * (pst[k, 0] - dnew)
        vn = dv / r
        mstar = 0.0
        if not (fixed[i] and fixed[j]):
            mstar = (
                mass[i]
                if fixed[j]
                else (mass[j] if fixed[i] else mass[i] * mass[j] / (mass[i] + mass[j]))
            )
        er = max(pau[k, 1], 0.25 * mstar * vn * vn)
        if er < np.inf:  # (inf: voided by a move by hand)
            rb[P_WORST] = max(rb[P_WORST], wk / er)
        if elim > 0.0 and wk > elim * er:
            if rb[P_NEN] == 0.0:
                rb[P_EI] = i
                rb[P_EJ] = j
                rb[P_EW] = wk
                rb[P_EREF] = er
                rb[P_ESTEPS] = pau[k, 2]
            rb[P_NEN] += 1.0


@njit(cache=True, error_model="numpy")
def _rebuild(state, pairs, renum, lo, length, periodic, skin, sort, par, elim, rb):
    """New Verlet list with the pair histories carried over, or a renumbering to apply first.

    With ``sort``, when the particles are not in the order of their cells, nothing is built
    and the cell order ``perm`` is returned (new row ``q`` is old row ``perm[q]``): the
    caller renumbers every per-particle array
    (:meth:`runout.dem.state.ParticleState.permute`) and calls again with ``renum``, the new
    number of every old particle (empty: no renumbering since the old list), through which
    the pair histories are carried.

    ``state``, ``pairs``: the particle arrays and the old list with its per-pair arrays
    (:func:`runout.dem.engine.advance`). Returns ``(pairs, perm, grid)``: the new list (the
    old one when a renumbering is returned), ``perm``, empty when the list was built, and
    ``grid = (box, nc, cell_start, cell_particles)``, the cell grid it was built from
    (:func:`runout.dem.neighbours.build_grid_box`).

    A pair in contact at the last step that is not in the new list has opened (and moved
    apart by more than the skin in one step): its energy audit is closed here
    (:func:`_close_lost`, into ``rb``, the ``P_*`` columns of a pair-kernel row, merged
    with the step's by :func:`runout.dem._reductions.contact_checks`; ``elim`` the energy
    limit).
    """
    x, rad, fixed, image, xb = state[0], state[3], state[8], state[10], state[11]  # KERNEL_FIELDS
    ptr, nbr, ht, hr, pst, pau = pairs[0], pairs[1], pairs[3], pairs[4], pairs[5], pairs[6]
    n = x.shape[0]
    wrap_positions(x, image, lo, length, periodic)
    nc, cell_of, cell_start, cell_particles, box = build_grid_box(
        x, rad, skin, lo, length, periodic
    )
    if sort:
        for q in range(n):
            if cell_particles[q] != q:
                return pairs, cell_particles, (box, nc, cell_start, cell_particles)
    new_of_old = renum
    if renum.shape[0] == 0:
        new_of_old = np.arange(n)
    cells = (nc, cell_of, cell_start, cell_particles)
    nptr, nnbr, npsh = scan_pairs(x, rad, fixed, skin, length, periodic, cells, sort, par)
    np_ = nnbr.shape[0]
    nht = np.empty((np_, 3))
    nhr = np.empty((np_, 3))
    npst = np.empty((np_, NPS))
    npau = np.empty((np_, NPA))
    lost = np.empty(nbr.shape[0], dtype=np.int64)
    nlost = transfer_history(
        ptr, nbr, ht, hr, pst, pau, new_of_old, nptr, nnbr, nht, nhr, npst, npau, lost
    )
    if nlost > 0:
        _close_lost(lost[:nlost], ptr, nbr, pst, pau, new_of_old, x, state[1], rad, state[4], fixed,
                    length, periodic, elim, rb)  # fmt: skip
    for i in range(n):
        xb[i, 0] = x[i, 0]
        xb[i, 1] = x[i, 1]
        xb[i, 2] = x[i, 2]
    return (
        (nptr, nnbr, npsh, nht, nhr, npst, npau),
        np.zeros(0, dtype=np.int64),
        (box, nc, cell_start, cell_particles),
    )
