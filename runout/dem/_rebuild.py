"""Neighbour rebuild: the new Verlet list with the pair histories, or a cell order first.

With spatial sorting the particles are renumbered in the order of their cells before a
list is built, so that neighbours in space are neighbours in memory (the caller permutes
the per-particle arrays, :meth:`runout.dem.state.ParticleState.permute`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from runout.dem.neighbours import build_grid_box, scan_pairs, transfer_history, wrap_positions


@njit(cache=True, error_model="numpy")
def _rebuild(state, pairs, renum, lo, length, periodic, skin, sort, par):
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
    """
    x, rad, fixed, image, xb = state[0], state[3], state[8], state[10], state[11]  # KERNEL_FIELDS
    ptr, nbr, ht, hr = pairs[0], pairs[1], pairs[3], pairs[4]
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
    transfer_history(ptr, nbr, ht, hr, new_of_old, nptr, nnbr, nht, nhr)
    for i in range(n):
        xb[i, 0] = x[i, 0]
        xb[i, 1] = x[i, 1]
        xb[i, 2] = x[i, 2]
    return (
        (nptr, nnbr, npsh, nht, nhr, np.zeros((np_, 2))),
        np.zeros(0, dtype=np.int64),
        (box, nc, cell_start, cell_particles),
    )
