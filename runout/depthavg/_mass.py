"""Passes 3 and 4 of a stage: outflow factors, new volumes, what crosses each face.

See :mod:`runout.depthavg._stage`. A face carries mass unless its two cells and the
face itself are held at rest (:func:`_open`); the flux through a face is scaled by the
outflow factor of the cell it leaves (:func:`_limited_flux`), the same value both cells
of the face see, so the mass pass conserves volume to round-off.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from runout.depthavg._measures import measure_row
from runout.depthavg._reconstruct import CORE, OPEN
from runout.depthavg._twin import parallel_and_serial


# -- passes 3 and 4: mass ---------------------------------------------------------------
@njit(cache=True, forceinline=True, error_model="numpy")
def _open(a, b, held_face):
    """Whether a face carries mass: not both of its cells (held flags ``a, b``) held
    with the face held too (``held_face``: :func:`face_admissible`)."""
    return not (a == 1 and b == 1 and held_face == 1)


def _outflow_factors(V, st, lo, hi, j0, j1, dt, dx, dy, XM, YM, held, fac, ADX, ADY):
    """Pass 3: fraction of its outgoing mass flux each cell can deliver (active rows ``j0:j1``).

    Branch-free over unsigned columns (vectorised); cells other than core keep theirs.
    """
    NY = V.shape[0]
    one = np.uint64(1)
    for j in prange(max(j0, 1), min(j1, NY - 1)):
        if lo[j] >= hi[j]:
            continue
        for i in range(np.uint64(lo[j]), np.uint64(hi[j])):
            a = held[j, i]
            out = 0.0
            f = XM[j, i]
            use = f > 0.0 and _open(a, held[j, i + one], ADX[j, i])
            out = out + f / dx if use else out
            f = XM[j, i - one]
            use = f < 0.0 and _open(a, held[j, i - one], ADX[j, i - one])
            out = out - f / dx if use else out
            f = YM[j, i]
            use = f > 0.0 and _open(a, held[j + 1, i], ADY[j, i])
            out = out + f / dy if use else out
            f = YM[j - 1, i]
            use = f < 0.0 and _open(a, held[j - 1, i], ADY[j - 1, i])
            out = out - f / dy if use else out
            out *= dt
            k = 1.0 if out <= V[j, i] else V[j, i] / out
            fac[j, i] = k if st[j, i] == CORE else fac[j, i]


@njit(cache=True, forceinline=True, error_model="numpy")
def _crossing(use, fk, outward, v_here, cth_here, v_there, cth_there, arrival):
    """Speed ``|fk| / V`` of the material crossing a face, from a donor at least
    ``arrival`` thick (0 otherwise, or if the face carries nothing).

    ``fk`` is the (limited) mass flux, positive towards ``outward``; the donor is the
    cell it leaves. Films draining into a deposit do not count (they may never stop on
    slopes steeper than the friction angle).
    """
    out = fk * outward > 0.0
    v = v_here if out else v_there
    thick = (v_here * cth_here if out else v_there * cth_there) >= arrival
    return abs(fk) / v if (use and thick and v > 0.0) else 0.0


@njit(cache=True, error_model="numpy")
def _row_crossing(V, st, la, lb, j, cth, XM, YM, held, fac, ADX, ADY, arrival):
    """Top speed (:func:`_crossing`) of thick material across the faces of row ``j``'s
    core cells ``la <= i < lb`` (the fluxes of the stage just taken)."""
    top = 0.0
    for i in range(la, lb):
        if st[j, i] != CORE:
            continue
        a, k, v = held[j, i], fac[j, i], V[j, i]
        c = cth[j, i]
        use, fk, _ = _limited_flux(XM[j, i], k, fac[j, i + 1], a, held[j, i + 1], ADX[j, i], 1.0)
        top = max(top, _crossing(use, fk, 1.0, v, c, V[j, i + 1], cth[j, i + 1], arrival))
        use, fk, _ = _limited_flux(XM[j, i - 1], k, fac[j, i - 1], a, held[j, i - 1],
                                   ADX[j, i - 1], -1.0)  # fmt: skip
        top = max(top, _crossing(use, fk, -1.0, v, c, V[j, i - 1], cth[j, i - 1], arrival))
        use, fk, _ = _limited_flux(YM[j, i], k, fac[j + 1, i], a, held[j + 1, i], ADY[j, i], 1.0)
        top = max(top, _crossing(use, fk, 1.0, v, c, V[j + 1, i], cth[j + 1, i], arrival))
        use, fk, _ = _limited_flux(YM[j - 1, i], k, fac[j - 1, i], a, held[j - 1, i],
                                   ADY[j - 1, i], -1.0)  # fmt: skip
        top = max(top, _crossing(use, fk, -1.0, v, c, V[j - 1, i], cth[j - 1, i], arrival))
    return top


@njit(cache=True, forceinline=True, error_model="numpy")
def _limited_flux(f, k_here, k_there, held_here, held_there, held_face, outward):
    """A mass flux ``f`` through one face of a cell, scaled by its donor's factor.

    ``outward`` is +1 for the cell's face ahead (``f > 0`` leaves the cell) and -1 for
    the face behind; ``k_here``, ``k_there`` are the outflow factors of the cell and
    its neighbour, ``held_here``, ``held_there`` their held flags and ``held_face``
    the face's (:func:`face_admissible`). Returns whether the
    face carries mass (a non-zero flux, not both cells held), the scaled flux and the
    factor. Branch-free.
    """
    carries = f != 0.0 and _open(held_here, held_there, held_face)
    k = k_here if f * outward > 0.0 else k_there
    return carries, f * k, k


def _mass_update(
    V, st, lo, hi, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1, PY1, outflow,
    final, heun_final, Vb, c2, gx, gy, g, lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, ra, rb,
    chunks, buffers, ADX, ADY, tarr, arrival, tk_r, new_r, kacc, cr_r, watch,
    UX, UY, track, fluxes,
):  # fmt: skip
    """Pass 4: new volumes; films below the threshold keep their mass but no momentum.

    Where the outflow limiter cut a face of the cell (``fac < 1`` on its donor side),
    the momentum of pass 2 was built for the uncut fluxes; it is rescaled to the
    volume that actually arrived, keeping the velocity of pass 2, so that a cell next
    to a draining one does not receive momentum without the mass that carries it.
    Rows ``chunks[c] <= j < chunks[c + 1]`` per chunk (the rows with active cells,
    split as for the sweep; ``buffers[c]`` is chunk ``c``'s scratch, at least 4 rows
    of the raster's width); ``outflow[j]`` receives the volume (m³) that left row ``j``
    through open boundaries.

    The ``final`` stage of a step (with Heun's average ``(Vb + V1)/2`` if
    ``heun_final``) also measures the new state per row (CFL rate,
    kinetic energy, top speed and its column, moving cells, first non-finite column)
    and the occupied columns ``ra[j]:rb[j]`` of these rows (cells at least ``thr``
    thick: :func:`~runout.depthavg._measures.occupies`). (Arrays,
    not a tuple: writes through a tuple unpacked inside a Numba parfor are lost.)
    The per-cell work is branch-free over unsigned columns (vectorised); the sums and
    the top speed's column are then taken in column order, as a plain loop would.
    With ``track > 0`` the limited fluxes of the faces ahead of each cell (x and y) are
    also added, times ``track · dt``, to ``fluxes`` (:func:`track_fluxes`).
    """
    for c in prange(chunks.size - 1):
        scratch = buffers[c][:4]
        for j in range(chunks[c], chunks[c + 1]):
            _mass_row(
                V, st, lo[j], hi[j], j, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1,
                PY1, outflow, final, heun_final, Vb, c2, gx, gy, g, lam_r, ke_r, sp_r,
                arg_r, mov_r, bad_r, ra, rb, scratch, ADX, ADY, tarr, arrival, tk_r, new_r,
                kacc, cr_r, watch,
            )  # fmt: skip
            if track > 0.0:
                track_fluxes(j, lo[j], hi[j], track * dt, XM, YM, held, fac, ADX, ADY, UX, UY,
                             fluxes)  # fmt: skip


@njit(cache=True, error_model="numpy")
def _mass_row(
    V, st, la, lb, j, dt, dx, dy, thr, cth, XM, YM, held, fac, V1, PX1, PY1, outflow,
    final, heun_final, Vb, c2, gx, gy, g, lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, ra, rb,
    scratch, ADX, ADY, tarr, arrival, tk_r, new_r, kacc, cr_r, watch,
):  # fmt: skip
    """Row ``j`` of :func:`mass_update`, active columns ``la <= i < lb``.

    ``scratch`` (4 rows of the raster's width) serves :func:`measure_row`.
    """
    rdx, rdy = 1.0 / dx, 1.0 / dy
    changed = 0
    if la < lb:
        one = np.uint64(1)
        for i in range(np.uint64(la), np.uint64(lb)):
            a = held[j, i]
            k_here = fac[j, i]
            v0 = V[j, i]
            full = 0.0
            net = 0.0
            f = XM[j, i]
            full -= f * rdx
            use, fk, k = _limited_flux(f, k_here, fac[j, i + one], a, held[j, i + one],
                                       ADX[j, i], 1.0)  # fmt: skip
            cut = use and k < 1.0
            net = net - fk * rdx if use else net
            f = XM[j, i - one]
            full += f * rdx
            use, fk, k = _limited_flux(f, k_here, fac[j, i - one], a, held[j, i - one],
                                       ADX[j, i - one], -1.0)  # fmt: skip
            cut = cut or (use and k < 1.0)
            net = net + fk * rdx if use else net
            f = YM[j, i]
            full -= f * rdy
            use, fk, k = _limited_flux(f, k_here, fac[j + 1, i], a, held[j + 1, i], ADY[j, i],
                                       1.0)  # fmt: skip
            cut = cut or (use and k < 1.0)
            net = net - fk * rdy if use else net
            f = YM[j - 1, i]
            full += f * rdy
            use, fk, k = _limited_flux(f, k_here, fac[j - 1, i], a, held[j - 1, i],
                                       ADY[j - 1, i], -1.0)  # fmt: skip
            cut = cut or (use and k < 1.0)
            net = net + fk * rdy if use else net
            v = v0 + dt * net
            v = 0.0 if v < 0.0 else v
            px = PX1[j, i]
            py = PY1[j, i]
            tentative = v0 + dt * full
            scale = v / tentative if tentative > v else 1.0
            scale = 0.0 if tentative <= 0.0 else scale
            film = v * cth[j, i] < thr
            rescale = cut and not film
            px = 0.0 if film else (px * scale if rescale else px)
            py = 0.0 if film else (py * scale if rescale else py)
            vh = 0.5 * (Vb[j, i] + v)
            film_h = heun_final and vh * cth[j, i] < thr
            v = vh if heun_final else v
            px = 0.0 if film_h else px
            py = 0.0 if film_h else py
            core = st[j, i] == CORE
            V1[j, i] = v if core else V1[j, i]
            PX1[j, i] = px if core else PX1[j, i]
            PY1[j, i] = py if core else PY1[j, i]
            changed += 1 if (core and v != Vb[j, i]) else 0
    outflow[j] = _leaving(st, la, lb, j, dt, dx, dy, XM, YM, held, fac, ADX, ADY)
    if final:
        ra[j], rb[j] = measure_row(
            V1, PX1, PY1, st, c2, gx, gy, g, rdx, rdy, kacc, j, la, lb, scratch,
            lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, cth, tarr, arrival, tk_r, new_r, watch,
            thr,
        )  # fmt: skip
        # for the rest test, material that moved with no momentum counts as motion
        # (mass crossing faces whose step the cells at rest cannot hold, or a numerical
        # diffusion between cells barely moving), and, once the thick cells are slow
        # (``watch``), thick material crossing faces counts as moving at |flux| / V
        mov_r[j] += changed
        cr_r[j] = (
            _row_crossing(V, st, la, lb, j, cth, XM, YM, held, fac, ADX, ADY, arrival)
            if watch
            else 0.0
        )


@njit(cache=True, error_model="numpy")
def track_fluxes(j, la, lb, w, XM, YM, held, fac, ADX, ADY, UX, UY, fluxes):
    """Add what crosses the faces ahead of row ``j``'s cells ``la <= i < lb`` in a stage.

    ``fluxes`` = (x faces: volume, x and y momentum; y faces: the same), per unit face
    length; ``w`` = the stage's weight times ``dt``. The volume is the limited mass
    flux the mass pass applies (:func:`_limited_flux`, the same value both cells of a
    face see), the momentum that volume times the donor's velocity ``UX, UY`` (the
    stage's cell velocities: zero for films).
    """
    XV, XU, XW, YV, YU, YW = fluxes
    NY = YM.shape[0] + 1
    for i in range(la, lb):
        a, k_here = held[j, i], fac[j, i]
        use, fk, _ = _limited_flux(XM[j, i], k_here, fac[j, i + 1], a, held[j, i + 1],
                                   ADX[j, i], 1.0)  # fmt: skip
        d = i if fk > 0.0 else i + 1
        _add_crossing(use, w * fk, UX[j, d], UY[j, d], XV, XU, XW, j, i)
        if j + 1 < NY:
            use, fk, _ = _limited_flux(YM[j, i], k_here, fac[j + 1, i], a, held[j + 1, i],
                                       ADY[j, i], 1.0)  # fmt: skip
            d = j if fk > 0.0 else j + 1
            _add_crossing(use, w * fk, UX[d, i], UY[d, i], YV, YU, YW, j, i)


@njit(cache=True, forceinline=True, error_model="numpy")
def _add_crossing(use, q, ux, uy, AV, AU, AW, j, i):
    """Add volume ``q`` (per unit face length) crossing face ``[j, i]`` at velocity
    ``(ux, uy)`` to the face's counters, if the face carries mass (``use``)."""
    if use:
        AV[j, i] += q
        AU[j, i] += q * ux
        AW[j, i] += q * uy


@njit(cache=True, error_model="numpy")
def _leaving(st, la, lb, j, dt, dx, dy, XM, YM, held, fac, ADX, ADY):
    """Volume (m³) the active cells ``la <= i < lb`` of row ``j`` send to open boundaries."""
    leaving = 0.0
    for i in range(la, lb):
        if st[j, i] != CORE:
            continue
        east, west = st[j, i + 1] == OPEN, st[j, i - 1] == OPEN
        north, south = st[j + 1, i] == OPEN, st[j - 1, i] == OPEN
        if not (east or west or north or south):
            continue
        a, k_here = held[j, i], fac[j, i]
        use, fk, _ = _limited_flux(XM[j, i], k_here, fac[j, i + 1], a, held[j, i + 1],
                                   ADX[j, i], 1.0)  # fmt: skip
        if use and east:
            leaving += fk * dt * dy
        use, fk, _ = _limited_flux(XM[j, i - 1], k_here, fac[j, i - 1], a, held[j, i - 1],
                                   ADX[j, i - 1], -1.0)  # fmt: skip
        if use and west:
            leaving -= fk * dt * dy
        use, fk, _ = _limited_flux(YM[j, i], k_here, fac[j + 1, i], a, held[j + 1, i],
                                   ADY[j, i], 1.0)  # fmt: skip
        if use and north:
            leaving += fk * dt * dx
        use, fk, _ = _limited_flux(YM[j - 1, i], k_here, fac[j - 1, i], a, held[j - 1, i],
                                   ADY[j - 1, i], -1.0)  # fmt: skip
        if use and south:
            leaving -= fk * dt * dx
    return leaving


outflow_factors, outflow_factors_serial = parallel_and_serial(_outflow_factors)
mass_update, mass_update_serial = parallel_and_serial(_mass_update)
