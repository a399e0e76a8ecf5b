"""Contact detection: a linked-cell grid built by counting sort and a Verlet neighbour list.

The seed's Annex VI surveys the options (all-pairs, cell mapping, nearest-particle lists,
quadtrees, Delaunay); this module implements the standard combination for spheres:

1. **Cell grid** (:func:`build_cells`): cells at least ``2 R_max + skin`` wide, each particle
   binned by a counting sort (count, prefix sum, scatter), so the particles of cell ``c`` are
   ``cell_particles[cell_start[c]:cell_start[c + 1]]``. O(N).
2. **Verlet list** (:func:`build_verlet`): for every particle, the particles ``j > i`` of its
   own and the neighbouring cells closer than ``R_i + R_j + skin``, stored as a half list in
   CSR form (``ptr``, ``nbr``), each row sorted. It stays valid until some particle has moved
   more than ``skin / 2`` since the build (then two particles may have closed the skin).
   Pairs of two fixed particles are left out.
3. **History transfer** (:func:`transfer_history`): the tangential and rolling springs (and
   the state of the pairs in contact) of
   pairs present in both lists are copied (looked up in the new, sorted rows, through the
   renumbering of the particles when they were re-sorted); pairs that left the list are
   forgotten.

**Spatial sorting.** The engine may renumber the particles in the order of their cells
(the counting sort's ``cell_particles``) at every rebuild, so that particles close in space
are close in memory. The particles of a cell are then a contiguous range, every pair
``i < j`` has ``cell(i) <= cell(j)``, and the scan visits only the neighbouring cells
``c' >= c`` (``sorted_cells=True`` in :func:`scan_pairs`): half the distance tests.

:func:`brute_force_pairs` is the O(N²) reference used by the tests.

Periodic axes use the minimum image; their box length must exceed twice the cut-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = [
    "brute_force_pairs",
    "build_cells",
    "build_grid",
    "build_grid_box",
    "build_verlet",
    "cell_grid_shape",
    "grid_overlaps",
    "scan_pairs",
    "transfer_history",
    "transpose",
    "wrap_positions",
]


@njit(cache=True, error_model="numpy")
def wrap_positions(x, image, lo, length, periodic):
    """Wrap positions into the box on periodic axes, counting the crossings in ``image``."""
    n = x.shape[0]
    for i in range(n):
        for a in range(3):
            if periodic[a]:
                s = math.floor((x[i, a] - lo[a]) / length[a])
                if s != 0:
                    x[i, a] -= s * length[a]
                    image[i, a] += s


@njit(cache=True, error_model="numpy")
def cell_grid_shape(x, rad, cutoff, lo, length, periodic):
    """Origin, cell size and cell counts of a grid covering all particles.

    Periodic axes span the box; other axes the particles' extent. Cells are at least
    ``cutoff`` wide; the total count is capped near ``8 N`` (cells grow when particles
    spread far), which keeps memory O(N) whatever the extent.
    """
    n = x.shape[0]
    origin = np.zeros(3)
    span = np.zeros(3)
    for a in range(3):
        if periodic[a]:
            origin[a] = lo[a]
            span[a] = length[a]
        else:
            mn = np.inf
            mx = -np.inf
            for i in range(n):
                if x[i, a] < mn:
                    mn = x[i, a]
                if x[i, a] > mx:
                    mx = x[i, a]
            if n == 0:
                mn = 0.0
                mx = 0.0
            origin[a] = mn - 1e-9 * (1.0 + abs(mn))
            span[a] = max(mx - origin[a], 0.0) * (1.0 + 1e-12) + 1e-12
    nc = np.ones(3, dtype=np.int64)
    for a in range(3):
        nc[a] = max(1, int(span[a] / cutoff))
    cap = max(8 * n, 27)
    while nc[0] * nc[1] * nc[2] > cap:
        big = 0
        for a in range(1, 3):
            if nc[a] > nc[big]:
                big = a
        nc[big] = max(1, nc[big] // 2)
    size = np.empty(3)
    for a in range(3):
        size[a] = span[a] / nc[a]
        if size[a] <= 0.0:
            size[a] = cutoff
    return origin, size, nc


@njit(cache=True, error_model="numpy")
def build_cells(x, origin, size, nc):
    """Bin particles into cells by counting sort.

    Returns
    -------
    cell_of : int64[N]
        Linear cell index of each particle.
    cell_start : int64[ncells + 1]
        Prefix sums of the counts.
    cell_particles : int64[N]
        Particle indices grouped by cell (ascending within a cell).
    """
    n = x.shape[0]
    ncell = nc[0] * nc[1] * nc[2]
    cell_of = np.empty(n, dtype=np.int64)
    count = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        c0 = min(max(int((x[i, 0] - origin[0]) / size[0]), 0), nc[0] - 1)
        c1 = min(max(int((x[i, 1] - origin[1]) / size[1]), 0), nc[1] - 1)
        c2 = min(max(int((x[i, 2] - origin[2]) / size[2]), 0), nc[2] - 1)
        c = (c0 * nc[1] + c1) * nc[2] + c2
        cell_of[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    cell_start = count.copy()
    fill = count[:ncell].copy()
    cell_particles = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        cell_particles[fill[c]] = i
        fill[c] += 1
    return cell_of, cell_start, cell_particles


@njit(cache=True, error_model="numpy")
def build_grid_box(x, rad, skin, lo, length, periodic):
    """:func:`build_grid`, and the grid's geometry ``box = (origin, cell size)``, (2, 3)."""
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, rad[i])
    cutoff = 2.0 * rmax + skin
    origin, size, nc = cell_grid_shape(x, rad, cutoff, lo, length, periodic)
    cell_of, cell_start, cell_particles = build_cells(x, origin, size, nc)
    box = np.empty((2, 3))
    box[0] = origin
    box[1] = size
    return nc, cell_of, cell_start, cell_particles, box


@njit(cache=True, error_model="numpy")
def build_grid(x, rad, skin, lo, length, periodic):
    """The cell grid of the particles and their counting sort into it.

    Cells are at least ``2 R_max + skin`` wide (:func:`cell_grid_shape`).

    Returns
    -------
    nc : int64[3]
        Cell counts.
    cell_of, cell_start, cell_particles : int64 arrays
        As :func:`build_cells`.
    """
    nc, cell_of, cell_start, cell_particles, _ = build_grid_box(x, rad, skin, lo, length, periodic)
    return nc, cell_of, cell_start, cell_particles


@njit(cache=True, error_model="numpy")
def grid_overlaps(xq, rq, x, rad, box, nc, cell_start, cell_particles, reach, length, periodic):
    """Particles of a cell grid that overlap query spheres: O(neighbours) per query.

    Parameters
    ----------
    xq, rq : float64[k, 3], float64[k]
        Query centres and radii.
    x, rad : float64[N, 3], float64[N]
        Current centres and radii of the particles (rows as in ``cell_particles``).
    box, nc, cell_start, cell_particles : arrays
        A grid from :func:`build_grid_box`, built when every particle was within
        ``reach − R_max`` of where it is binned (−1 in ``cell_particles``: skipped).
    reach : float
        How far a particle's centre may be from the query's and still overlap it, plus
        how far it may have moved since the grid was built (``R_q,max + R_max + skin/2``).
    length, periodic : float64[3], bool[3]
        Box lengths and periodic axes (minimum image).

    Returns
    -------
    q, j : int64 arrays
        The overlapping pairs (query ``q``, particle ``j``), by query then particle.
    """
    k = xq.shape[0]
    out_q = []
    out_j = []
    lo_c = np.empty(3, dtype=np.int64)
    cnt = np.empty(3, dtype=np.int64)
    found = np.empty(0, dtype=np.int64)
    for q in range(k):
        for a in range(3):
            c0 = math.floor((xq[q, a] - reach - box[0, a]) / box[1, a])
            c1 = math.floor((xq[q, a] + reach - box[0, a]) / box[1, a])
            if periodic[a]:
                lo_c[a] = c0
                cnt[a] = min(c1 - c0 + 1, nc[a])
            else:
                c0 = min(max(c0, 0), nc[a] - 1)
                c1 = min(max(c1, 0), nc[a] - 1)
                lo_c[a] = c0
                cnt[a] = c1 - c0 + 1
        hits = []
        for o0 in range(cnt[0]):
            a0 = (lo_c[0] + o0) % nc[0]
            for o1 in range(cnt[1]):
                a1 = (lo_c[1] + o1) % nc[1]
                for o2 in range(cnt[2]):
                    a2 = (lo_c[2] + o2) % nc[2]
                    c = (a0 * nc[1] + a1) * nc[2] + a2
                    for s in range(cell_start[c], cell_start[c + 1]):
                        j = cell_particles[s]
                        if j < 0:
                            continue
                        d2 = 0.0
                        for a in range(3):
                            d = _min_image(xq[q, a] - x[j, a], a, length, periodic)
                            d2 += d * d
                        cut = rq[q] + rad[j]
                        if d2 < cut * cut:
                            hits.append(j)
        if len(hits) > 0:
            found = np.sort(np.array(hits, dtype=np.int64))
            for j in found:
                out_q.append(q)
                out_j.append(j)
    rq_ = np.empty(len(out_q), dtype=np.int64)
    rj_ = np.empty(len(out_j), dtype=np.int64)
    for t in range(len(out_q)):
        rq_[t] = out_q[t]
        rj_[t] = out_j[t]
    return rq_, rj_


@njit(cache=True, error_model="numpy")
def _min_image(d, a, length, periodic):
    if periodic[a]:
        return d - length[a] * np.rint(d / length[a])
    return d


@njit(cache=True, error_model="numpy")
def _offsets(nca, per):
    """Distinct neighbour-cell offsets along one axis (first, count)."""
    if nca >= 3 or not per:
        return -1, 3
    if nca == 2:
        return 0, 2
    return 0, 1


@njit(cache=True, error_model="numpy")
def _scan_rows(i0, i1, scan, ptr, nbr, shift, count_only):
    """Count (or list and sort) the neighbours ``j > i`` of the particles ``i0 <= i < i1``.

    ``scan``: the inputs of :func:`scan_pairs` as one flat tuple, ``(x, rad, fixed, skin,
    length, periodic, nc, cell_of, cell_start, cell_particles, sorted_cells)`` (a tuple
    nested in it would not pass into the parallel loop of :func:`_scan_parallel`).
    ``shift[k]``: the periodic image code of pair ``k`` (see :func:`scan_pairs`).
    """
    x, rad, fixed, skin, length, periodic, nc, cell_of, cell_start, cell_particles, srt = scan
    px, py, pz = periodic[0], periodic[1], periodic[2]
    lx, ly, lz = length[0], length[1], length[2]
    ilx, ily, ilz = 1.0 / lx, 1.0 / ly, 1.0 / lz
    f0, n0 = _offsets(nc[0], px)
    f1, n1 = _offsets(nc[1], py)
    f2, n2 = _offsets(nc[2], pz)
    for i in range(i0, i1):
        ci = cell_of[i]
        c2 = ci % nc[2]
        c1 = (ci // nc[2]) % nc[1]
        c0 = ci // (nc[1] * nc[2])
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        ri = rad[i]
        fi = fixed[i]
        cnt = 0
        pos = ptr[i]
        for o0 in range(f0, f0 + n0):
            a0 = c0 + o0
            if px:
                a0 %= nc[0]
            elif a0 < 0 or a0 >= nc[0]:
                continue
            for o1 in range(f1, f1 + n1):
                a1 = c1 + o1
                if py:
                    a1 %= nc[1]
                elif a1 < 0 or a1 >= nc[1]:
                    continue
                for o2 in range(f2, f2 + n2):
                    a2 = c2 + o2
                    if pz:
                        a2 %= nc[2]
                    elif a2 < 0 or a2 >= nc[2]:
                        continue
                    c = (a0 * nc[1] + a1) * nc[2] + a2
                    if srt and c < ci:
                        continue  # all its particles are below i
                    for q in range(cell_start[c], cell_start[c + 1]):
                        j = cell_particles[q]
                        if j <= i or (fi and fixed[j]):
                            continue
                        dx = xi0 - x[j, 0]
                        dy = xi1 - x[j, 1]
                        dz = xi2 - x[j, 2]
                        kx = 0.0
                        ky = 0.0
                        kz = 0.0
                        if px:
                            kx = np.rint(dx * ilx)
                            dx -= lx * kx
                        if py:
                            ky = np.rint(dy * ily)
                            dy -= ly * ky
                        if pz:
                            kz = np.rint(dz * ilz)
                            dz -= lz * kz
                        cut = ri + rad[j] + skin
                        if dx * dx + dy * dy + dz * dz < cut * cut:
                            if not count_only:
                                nbr[pos] = j
                                shift[pos] = int(9.0 * (1.0 + kx) + 3.0 * (1.0 + ky) + 1.0 + kz)
                                pos += 1
                            cnt += 1
        if count_only:
            ptr[i + 1] = cnt
        else:
            # insertion sort of the row (rows are short)
            s = ptr[i]
            for a in range(s + 1, pos):
                key = nbr[a]
                sk = shift[a]
                b = a - 1
                while b >= s and nbr[b] > key:
                    nbr[b + 1] = nbr[b]
                    shift[b + 1] = shift[b]
                    b -= 1
                nbr[b + 1] = key
                shift[b + 1] = sk


@njit(cache=True, parallel=True, error_model="numpy")
def _scan_parallel(scan, ptr, nbr, shift, count_only):
    n = scan[0].shape[0]
    for c in prange((n + 255) // 256):
        i0 = np.int64(c) * 256
        _scan_rows(i0, min(np.int64(n), i0 + 256), scan, ptr, nbr, shift, count_only)


@njit(cache=True, error_model="numpy")
def scan_pairs(x, rad, fixed, skin, length, periodic, cells, sorted_cells, parallel):
    """Half Verlet list (CSR) from a cell grid (:func:`build_grid`).

    ``cells``: the grid, ``(nc, cell_of, cell_start, cell_particles)`` (as returned by
    :func:`build_grid`). ``sorted_cells``: the particles are numbered in cell order
    (``cell_particles`` is the identity), so only the neighbouring cells ``c' >= c`` are
    scanned. ``parallel``: scan the particles in parallel.

    Returns
    -------
    ptr, nbr : int64 arrays
        As :func:`build_verlet`.
    shift : int8[npairs]
        Periodic image of every pair: ``9 (1 + k_x) + 3 (1 + k_y) + 1 + k_z``, where the
        minimum-image branch vector is ``x_i − x_j − k·L`` (``k_a ∈ {−1, 0, 1}``, 0 on
        non-periodic axes; 13: no shift). Positions are wrapped only at rebuilds and move
        less than the skin in between, so the image of a listed pair does not change
        until the next rebuild.
    """
    n = x.shape[0]
    ptr = np.zeros(n + 1, dtype=np.int64)
    nbr = np.empty(0, dtype=np.int64)
    shift = np.empty(0, dtype=np.int8)
    scan = (x, rad, fixed, skin, length, periodic, *cells, sorted_cells)  # flat
    for count_only in (True, False):
        if parallel:
            _scan_parallel(scan, ptr, nbr, shift, count_only)
        elif n > 0:
            _scan_rows(np.int64(0), np.int64(n), scan, ptr, nbr, shift, count_only)
        if count_only:
            for i in range(n):
                ptr[i + 1] += ptr[i]
            nbr = np.empty(ptr[n], dtype=np.int64)
            shift = np.empty(ptr[n], dtype=np.int8)
    return ptr, nbr, shift


@njit(cache=True, error_model="numpy")
def build_verlet(x, rad, fixed, skin, lo, length, periodic, parallel=False):
    """Half Verlet list (CSR) of the pairs closer than ``R_i + R_j + skin``.

    Parameters
    ----------
    x : float64[N, 3]
        Positions (already wrapped into the box on periodic axes).
    rad : float64[N]
        Radii.
    fixed : bool[N]
        Fixed particles; fixed–fixed pairs are not listed.
    skin : float
        Verlet skin.
    lo, length : float64[3]
        Box origin and lengths (used on periodic axes).
    periodic : bool[3]
        Periodic axes.
    parallel : bool
        Scan the particles in parallel (worth it for large N only).

    Returns
    -------
    ptr : int64[N + 1]
    nbr : int64[npairs]
        Neighbours ``j > i`` of ``i`` are ``nbr[ptr[i]:ptr[i + 1]]``, ascending.
    """
    cells = build_grid(x, rad, skin, lo, length, periodic)
    # flags read from an array: plain bool values (a literal True/False would make Numba
    # compile scan_pairs a second time for the literal type)
    flags = np.zeros(2, dtype=np.bool_)
    flags[1] = parallel
    ptr, nbr, _ = scan_pairs(x, rad, fixed, skin, length, periodic, cells, flags[0], flags[1])
    return ptr, nbr


@njit(cache=True, error_model="numpy")
def transpose(ptr, nbr, n):
    """For every particle j, the pair indices ``k`` with ``nbr[k] == j`` (CSR)."""
    rptr = np.zeros(n + 1, dtype=np.int64)
    for k in range(nbr.shape[0]):
        rptr[nbr[k] + 1] += 1
    for j in range(n):
        rptr[j + 1] += rptr[j]
    fill = rptr[:n].copy()
    rk = np.empty(nbr.shape[0], dtype=np.int64)
    for i in range(n):
        for k in range(ptr[i], ptr[i + 1]):
            j = nbr[k]
            rk[fill[j]] = k
            fill[j] += 1
    return rptr, rk


@njit(cache=True, error_model="numpy")
def transfer_history(
    old_ptr, old_nbr, old_ht, old_hr, old_pst, old_pau, new_of_old, new_ptr, new_nbr, new_ht,
    new_hr, new_pst, new_pau, lost,
):  # fmt: skip
    """Carry the per-pair histories of the pairs present in both lists over to the new one.

    Parameters
    ----------
    old_ptr, old_nbr : int64 arrays
        The old half list (old particle numbers); it may have fewer rows than the new one
        (particles added since).
    old_ht, old_hr : float64[npairs_old, 3]
        Tangential springs and rolling angles of the old pairs.
    old_pst, old_pau : float64 arrays
        Their state at the last step (overlap and normal force, ``PS_*`` columns of
        :mod:`runout.dem._layout`, overlap 0 for an open pair) and their energy audit
        (``PA_*``).
    new_of_old : int64[N]
        New number of every old particle (the identity when they were not re-sorted).
    new_ptr, new_nbr : int64 arrays
        The new half list (rows ascending).
    new_ht, new_hr, new_pst, new_pau : float64 arrays
        Filled: the history of a pair found in both lists, zero otherwise.
    lost : int64[npairs_old]
        Filled: the old pairs in contact at the last step that are not in the new list
        (they have opened since: their energy audit is closed by the caller); returns how
        many.

    Only pairs with a non-zero history or in contact at the last step are looked up (in
    their new row). A pair whose two particles swapped order in the renumbering gets its
    springs negated (they are displacements of the first particle of the pair relative to
    the second); its state (scalars) is kept as it is.
    """
    nold = old_ptr.shape[0] - 1
    new_ht[:, :] = 0.0
    new_hr[:, :] = 0.0
    new_pst[:, :] = 0.0
    new_pau[:, :] = 0.0
    nps = new_pst.shape[1]
    npa = new_pau.shape[1]
    nlost = 0
    roll = old_hr.shape[0] > 0 and new_hr.shape[0] > 0
    for i in range(nold):
        for k in range(old_ptr[i], old_ptr[i + 1]):
            hz = old_ht[k, 0] == 0.0 and old_ht[k, 1] == 0.0 and old_ht[k, 2] == 0.0
            if roll:
                hz = hz and old_hr[k, 0] == 0.0 and old_hr[k, 1] == 0.0 and old_hr[k, 2] == 0.0
            if hz and not old_pst[k, 0] > 0.0:
                continue
            a = new_of_old[i]
            b = new_of_old[old_nbr[k]]
            sign = 1.0
            if a > b:
                # the pair is now (b, a): its springs, relative displacements of the first
                # particle against the second, change sign
                a, b = b, a
                sign = -1.0
            found = False
            for q in range(new_ptr[a], new_ptr[a + 1]):
                jb = new_nbr[q]
                if jb >= b:
                    if jb == b:
                        found = True
                        for c in range(3):
                            new_ht[q, c] = sign * old_ht[k, c]
                        if roll:
                            for c in range(3):
                                new_hr[q, c] = sign * old_hr[k, c]
                        for c in range(nps):
                            new_pst[q, c] = old_pst[k, c]
                        for c in range(npa):
                            new_pau[q, c] = old_pau[k, c]
                    break
            if not found and old_pst[k, 0] > 0.0:
                lost[nlost] = k
                nlost += 1
    return nlost


@njit(cache=True, error_model="numpy")
def brute_force_pairs(x, rad, extra, lo, length, periodic):
    """All pairs ``i < j`` closer than ``R_i + R_j + extra`` by the O(N²) search (tests only).

    Returns an int64 array of shape (npairs, 2), sorted by (i, j).
    """
    n = x.shape[0]
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            dx = _min_image(x[i, 0] - x[j, 0], 0, length, periodic)
            dy = _min_image(x[i, 1] - x[j, 1], 1, length, periodic)
            dz = _min_image(x[i, 2] - x[j, 2], 2, length, periodic)
            cut = rad[i] + rad[j] + extra
            if dx * dx + dy * dy + dz * dz < cut * cut:
                out.append((i, j))
    res = np.empty((len(out), 2), dtype=np.int64)
    for k in range(len(out)):
        res[k, 0] = out[k][0]
        res[k, 1] = out[k][1]
    return res
