"""One explicit stage of the finite-volume update, as four race-free passes.

1. :func:`prepare` — over the active window widened by two cells: copies the source
   state into the destination, stores each cell's velocities (zero for films) and
   its hydrostatic weights along x and y, so that the faces do not recompute them,
   and (first stage) records the peak fields of the accepted state the step starts
   from.
2. :func:`sweep` — rows in chunks (one per thread); every face touching an active
   cell is computed once, a row of faces at a time into buffers (the y faces above
   the row, then its x faces; at second order each cell's limited slopes once per
   axis first), and each active cell gathers its momentum fluxes from the buffers,
   applies the basal resistance and marks itself *held* when it was and stays
   exactly at rest. Only the mass fluxes are stored.
3. :func:`outflow_factors` — the share of its outflow each cell can actually deliver
   (< 1 only if it would otherwise go negative).
4. :func:`mass_update` — every cell gathers its mass fluxes, scaled by the donor's
   factor; a face between two held cells carries no mass, so a deposit at rest
   stays at rest (no creep from numerical diffusion). The final stage of a step also
   forms Heun's average and measures the new state (CFL rate, kinetic energy, speed,
   non-finite values, occupied columns) in the same pass.

The loops over the cells or faces of a row are branch-free (every case computed, the
right value selected, so the results are those of case-by-case code) and run over
unsigned column indices: Numba then drops its wraparound of negative indices, a row's
loads are contiguous, and LLVM vectorises the loops. Faces next to a wall, a ghost or
an open boundary, rare, are recomputed out of line (:func:`face_values`). Helpers
called per cell take and return scalars, never arrays (see :func:`_momentum`).

Arrays are the internal (padded) rasters ``(NY, NX)``; ``lo[j]:hi[j]`` is the range
of active columns of row ``j``. X faces ``[j, i]`` lie between ``(j, i)`` and
``(j, i + 1)``; Y faces ``[j, i]`` between ``(j, i)`` and ``(j + 1, i)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from runout.depthavg._friction import apply_friction
from runout.depthavg._reconstruct import (
    CLOSED,
    CORE,
    OPEN,
    cell_slopes,
    cell_velocity,
    face_state,
    hydrostatic_weight,
)
from runout.depthavg._riemann import hll_flux, wall_flux
from runout.depthavg._twin import parallel_and_serial
from runout.rheology.kernels import (
    BINGHAM,
    CHEN,
    COULOMB,
    FRICTIONLESS,
    JOHNSON,
    QUADRATIC,
    VOELLMY,
)

PARAMETER_SLOTS = 8
"""Length of the rheology parameter vector the kernels take (padded; held as a tuple)."""


@njit(cache=True, forceinline=True)
def parameter_tuple(params):
    """The first :data:`PARAMETER_SLOTS` rheology parameters as a tuple of scalars.

    A Numba tuple has a length fixed when the function is compiled, so it is written
    out here; the check below refuses to import a module whose ``PARAMETER_SLOTS``
    differs from it (raising the slots means adding entries here).
    """
    return (params[0], params[1], params[2], params[3], params[4], params[5], params[6],
            params[7])  # fmt: skip


_built = len(parameter_tuple.py_func(np.zeros(PARAMETER_SLOTS + 64)))
if _built != PARAMETER_SLOTS:
    raise ImportError(
        f"runout.depthavg._stage: PARAMETER_SLOTS = {PARAMETER_SLOTS} but parameter_tuple "
        f"builds {_built} entries; "
        "write out one entry per slot in parameter_tuple"
    )


# -- pass 1: primitives ----------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def window(lo, hi, j, pad, NX):
    """Columns ``[a, b)`` of row ``j`` within ``pad`` cells of an active cell."""
    NY = lo.size
    a, b = NX, 0
    for k in range(max(0, j - pad), min(NY, j + pad + 1)):
        if lo[k] < hi[k]:
            a = min(a, lo[k])
            b = max(b, hi[k])
    return max(0, a - pad), min(NX, b + pad)


def _prepare(
    V, PX, PY, z, c2, cth, gx, gy, st, lo, hi, j0, j1, g, thr, copy, V1, PX1, PY1,
    UX, UY, BX, BY, record, t, rho, arrival, hmax, smax, pmax, tarr,
):  # fmt: skip
    """Pass 1: ``dst = src`` (if ``copy``), velocities and weights.

    Over the active window widened by two cells (the second-order stencil; rows
    ``j0 <= j < j1`` contain it). The copy covers the whole window (the mass pass
    then overwrites the core cells of the active columns). With ``record`` the
    source state (the accepted state at time ``t``) also updates the peak fields:
    peak thickness everywhere; peak speed, pressure ``ρv²`` and first arrival where
    ``h >= arrival``. The loops are branch-free over unsigned columns (vectorised).
    """
    NY, NX = V.shape
    for j in prange(j0, j1):
        a, b = window(lo, hi, j, 2, NX)
        if a >= b:
            continue
        first, last = np.uint64(a), np.uint64(b)
        for i in range(first, last):
            v = V[j, i]
            UX[j, i] = cell_velocity(v, PX[j, i], cth[j, i], thr)
            UY[j, i] = cell_velocity(v, PY[j, i], cth[j, i], thr)
        if copy:
            for i in range(first, last):
                V1[j, i] = V[j, i]
                PX1[j, i] = PX[j, i]
                PY1[j, i] = PY[j, i]
        if record:
            # films carry no momentum, so their zero velocity is also their speed
            for i in range(first, last):
                v = V[j, i]
                old = (hmax[j, i], smax[j, i], pmax[j, i], tarr[j, i])
                new = record_peak(
                    v, UX[j, i], UY[j, i], cth[j, i], gx[j, i], gy[j, i], t, rho, arrival, old
                )
                keep = not (v > 0.0 and st[j, i] == CORE)
                hmax[j, i] = old[0] if keep else new[0]
                smax[j, i] = old[1] if keep else new[1]
                pmax[j, i] = old[2] if keep else new[2]
                tarr[j, i] = old[3] if keep else new[3]
        if j < 1 or j > NY - 2:
            continue
        one = np.uint64(1)
        for i in range(np.uint64(max(a, 1)), np.uint64(min(b, NX - 1))):
            v = V[j, i]
            ux = UX[j, i]
            uy = UY[j, i]
            speed2 = ux * ux + uy * uy
            zc, cc, sc = z[j, i], c2[j, i], st[j, i]
            bx = hydrostatic_weight(
                v, zc, cc, sc, speed2,
                V[j, i - one], z[j, i - one], c2[j, i - one], st[j, i - one],
                V[j, i + one], z[j, i + one], c2[j, i + one], st[j, i + one], g,
            )  # fmt: skip
            by = hydrostatic_weight(
                v, zc, cc, sc, speed2,
                V[j - 1, i], z[j - 1, i], c2[j - 1, i], st[j - 1, i],
                V[j + 1, i], z[j + 1, i], c2[j + 1, i], st[j + 1, i], g,
            )  # fmt: skip
            BX[j, i] = 1.0 if v <= 0.0 else bx
            BY[j, i] = 1.0 if v <= 0.0 else by


# -- pass 2: faces and momentum --------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _wall_face(C0, C1, S0, S1, zf, g):
    """:func:`face_values` of a face with a closed cell on one side (a wall).

    Kept out of line: walls are few, and the hot path inlines only the open case.
    """
    V0, z0, c20, _, _, un0, ut0, b0 = C0
    V1, z1, c21, _, s1, un1, ut1, b1 = C1
    if s1 == CLOSED:
        W, ze, un, _ = face_state(V0, z0, c20, un0, ut0, b0, S0, zf, zf, 1)
        _, p, _ = wall_flux(W, un, c20, g, True)
        return 0.0, p + 0.5 * g * (W + c20 * V0) * (ze - z0), 0.0, 0.0
    W, ze, un, _ = face_state(V1, z1, c21, un1, ut1, b1, S1, zf, zf, -1)
    _, p, _ = wall_flux(W, un, c21, g, False)
    return 0.0, 0.0, p + 0.5 * g * (W + c21 * V1) * (ze - z1), 0.0


@njit(cache=True, forceinline=True, error_model="numpy")
def _riemann_face(C0, C1, S0, S1, zf, zs, g):
    """Reconstructed states and HLL flux of the face between two cells that are not walls.

    Cells come as the tuple of :func:`_cell`, ``S0, S1`` are their limited differences
    along the face normal, ``zf`` and ``zs`` the continuous and the hydrostatic bed at
    the face. Returns ``W, z_eff, u_n`` of the left and of the right face state and the
    three fluxes. Branch-free.
    """
    V0, z0, c20, _, _, un0, ut0, b0 = C0
    V1, z1, c21, _, _, un1, ut1, b1 = C1
    # A shoreline: a dry cell whose bed is above the wet cell's surface. The face bed is
    # raised to that surface, so that the wet side shows no depth there and a lake at
    # rest does not leak into the dry cell (the linear bed at the face may be lower).
    # (At most one of the two cases holds.)
    eta0 = z0 + c20 * V0
    eta1 = z1 + c21 * V1
    zs = max(zs, eta0) if (V1 <= 0.0 and V0 > 0.0 and z1 >= eta0) else zs
    zs = max(zs, eta1) if (V0 <= 0.0 and V1 > 0.0 and z0 >= eta1) else zs
    WL, zL, uL, vL = face_state(V0, z0, c20, un0, ut0, b0, S0, zf, zs, 1)
    WR, zR, uR, vR = face_state(V1, z1, c21, un1, ut1, b1, S1, zf, zs, -1)
    m, p, t = hll_flux(WL, uL, vL, WR, uR, vR, c20, c21, g)
    return WL, zL, uL, WR, zR, uR, m, p, t


@njit(cache=True, forceinline=True, error_model="numpy")
def _with_bed_source(p, W, c2, V, z_eff, z, g):
    """Normal momentum flux seen by a cell: ``p`` plus its half-cell bed source."""
    return p + 0.5 * g * (W + c2 * V) * (z_eff - z)


@njit(cache=True, forceinline=True, error_model="numpy")
def interior_face(C0, C1, S0, S1, zf, zs, g, thr):
    """Fluxes of a face between two core cells (see :func:`face_values`); branch-free."""
    V0, z0, c20, cth0, _, _, _, _ = C0
    V1, z1, c21, cth1, _, _, _, _ = C1
    WL, zL, _, WR, zR, _, m, p, t = _riemann_face(C0, C1, S0, S1, zf, zs, g)
    left = _with_bed_source(p, WL, c20, V0, zL, z0, g)
    right = _with_bed_source(p, WR, c21, V1, zR, z1, g)
    # two films (or dry cells) exchange nothing: otherwise round-off films diffuse a
    # cell per step across the map, far ahead of any front, and keep it active
    films = V0 * cth0 < thr and V1 * cth1 < thr
    return (
        0.0 if films else m,
        0.0 if films else left,
        0.0 if films else right,
        0.0 if films else t,
    )


@njit(cache=True, error_model="numpy")
def face_values(C0, C1, S0, S1, zf, zs, g, thr):
    """Fluxes of the face between cells 0 (left) and 1 (right), whatever their status.

    Each cell comes as the tuple of :func:`_cell`: volume, bed, ``cos²θ``, ``cosθ``,
    status, velocities normal and tangential to the face, hydrostatic weight along the
    face normal; ``S0, S1`` are the two cells' limited differences along the face
    normal (:func:`~runout.depthavg._reconstruct.cell_slopes`), ``zf`` and ``zs`` the
    continuous and the hydrostatic bed at the face (static, from the geometry).
    Returns the mass flux, the normal momentum flux seen by the left and by the right
    cell (with their half-cell bed sources) and the tangential momentum flux.

    The face loops take :func:`interior_face` for faces between two core cells (it
    equals this function there) and this one, out of line, for faces next to a
    ghost, a wall or an open boundary.
    """
    V0, z0, c20, cth0, s0, _, _, _ = C0
    V1, z1, c21, cth1, s1, _, _, _ = C1
    if s0 != CORE and s1 != CORE:
        return 0.0, 0.0, 0.0, 0.0
    if V0 * cth0 < thr and V1 * cth1 < thr:
        return 0.0, 0.0, 0.0, 0.0
    if s1 == CLOSED or s0 == CLOSED:
        return _wall_face(C0, C1, S0, S1, zf, g)
    WL, zL, uL, WR, zR, uR, m, p, t = _riemann_face(C0, C1, S0, S1, zf, zs, g)
    # an open boundary lets material out but never in: where the Riemann solution
    # would draw mass from the ghost, the face acts as a wall
    if s1 == OPEN and m < 0.0:
        m, t = 0.0, 0.0
        _, p, _ = wall_flux(WL, uL, c20, g, True)
    elif s0 == OPEN and m > 0.0:
        m, t = 0.0, 0.0
        _, p, _ = wall_flux(WR, uR, c21, g, False)
    left = _with_bed_source(p, WL, c20, V0, zL, z0, g)
    right = _with_bed_source(p, WR, c21, V1, zR, z1, g)
    return m, left, right, t


@njit(cache=True, forceinline=True, error_model="numpy")
def _cell(V, z, c2, cth, st, UN, UT, B, j, i):
    """The scalars of cell ``(j, i)`` that a face needs (``UN`` normal to the face).

    Branch-free, so that Numba prunes the reference counts of its array arguments.
    """
    return V[j, i], z[j, i], c2[j, i], cth[j, i], st[j, i], UN[j, i], UT[j, i], B[j, i]


@njit(cache=True, forceinline=True, error_model="numpy")
def _slopes_at(S, i):
    return S[0, i], S[1, i], S[2, i], S[3, i]


# The row loops below run over unsigned columns (see the module docstring; measured on
# a fully wet 1000 × 1000 grid, one thread, first order: the sweep went from 46 to
# 26 ms). Each returns at once on an empty range.
@njit(cache=True, error_model="numpy")
def _row_slopes(V, z, c2, cth, st, UN, UT, B, j, a, b, dj, di, thr, theta, S):
    """Limited differences of cells ``(j, i)``, ``a <= i < b``, into ``S[0:4, i]``.

    Along y (``dj, di = 1, 0``; ``UN, UT, B`` = ``UY, UX, BY``) or along x
    (``0, 1``; ``UX, UY, BX``).
    """
    if a >= b:
        return
    step = np.uint64(di)
    for i in range(np.uint64(a), np.uint64(b)):
        S[0, i], S[1, i], S[2, i], S[3, i] = cell_slopes(
            _cell(V, z, c2, cth, st, UN, UT, B, j, i),
            _cell(V, z, c2, cth, st, UN, UT, B, j - dj, i - step),
            _cell(V, z, c2, cth, st, UN, UT, B, j + dj, i + step),
            thr,
            theta,
        )


@njit(cache=True, forceinline=True, error_model="numpy")
def _hold(Va, za, c2a, ctha, Vb, zb, c2b, cthb, g, spacing, static):
    """Driving force and static resistance across a face, per unit map area and density.

    ``Va, za, c2a, ctha`` and ``Vb, zb, c2b, cthb`` are the volume per map area, bed,
    ``cos²θ`` and ``cosθ`` of the two cells, ``spacing`` their distance and
    ``static = (A/ρ, B)`` the static resistance ``τ_b(h, 0) = A + B ρ g h cosθ`` of
    the rheology (:func:`static_coefficients`). The drive is ``g W_f |Δη| / spacing``
    (``W = h cosθ``, ``η = z + W``, ``W_f`` the mean of the two cells); the resistance
    the mean over the two cells of ``τ_b(h, 0) / (ρ cosθ)``, over
    ``L = sqrt(1 + (Δz/spacing)²)`` (the bed-parallel length per map length). Returns
    the drive, the resistance times ``L`` and ``L²``.
    """
    A, Bc = static
    Wa = c2a * Va
    Wb = c2b * Vb
    drive = 0.5 * g * (Wa + Wb) * abs((zb + Wb) - (za + Wa)) * (1.0 / spacing)
    # (A = 0 for a purely frictional law: no division; a loop-invariant test)
    ra = (A / ctha if A != 0.0 else 0.0) + Bc * g * Va * ctha
    rb = (A / cthb if A != 0.0 else 0.0) + Bc * g * Vb * cthb
    slope = (zb - za) * (1.0 / spacing)
    # the resistance's L² (compared squared: no root in the face loop)
    return drive, 0.5 * (ra + rb), 1.0 + slope * slope


@njit(cache=True, forceinline=True, error_model="numpy")
def face_admissible(Va, za, c2a, ctha, Vb, zb, c2b, cthb, g, spacing, static):
    """Whether the basal resistance at rest can hold the surface step across a face.

    Arguments as :func:`_hold`. Holding a step is what a yield stress or a friction
    angle does at rest; a face that is held and whose two cells are held carries no
    mass, so that a deposit is an equilibrium of the scheme face by face (statically
    admissible where it is at rest). Branch-free.
    """
    drive, resistance, L2 = _hold(Va, za, c2a, ctha, Vb, zb, c2b, cthb, g, spacing, static)
    return drive * drive * L2 <= resistance * resistance


@njit(cache=True, error_model="numpy")
def static_coefficients(kind, pt):
    """``(A/ρ, B)`` of the static basal resistance ``τ_b(h, 0) = A + B ρ g h cosθ``.

    (Coulomb: cohesion and ``(1 − r_u) tanφ``; Voellmy: 0 and μ; Bingham, Johnson and
    the quadratic law: the yield stress and 0; Chen: ``c cosφ`` and ``sinφ``; the
    others hold nothing.)
    """
    rho = pt[0]
    if kind == COULOMB:
        return pt[1] / rho, pt[2]
    if kind == VOELLMY:
        return 0.0, pt[1]
    if kind == BINGHAM or kind == JOHNSON or kind == QUADRATIC:
        return pt[1] / rho, 0.0
    if kind == CHEN:
        return pt[1] / rho, pt[2]
    return 0.0, 0.0


@njit(cache=True, error_model="numpy")
def _row_faces(V, z, c2, cth, st, UN, UT, B, zf, F, j, a, b, dj, di, g, thr, S0, S1,
               fm, fl, fr, ft, store, AD, spacing, static):  # fmt: skip
    """Faces between cells ``(j, i)`` and ``(j + dj, i + di)``, ``a <= i < b``.

    Y faces (``dj, di = 1, 0``; ``UN, UT, B`` = ``UY, UX, BY``, face beds ``zfy``, mass
    fluxes ``YM``) or x faces (``0, 1``; ``UX, UY, BX``, ``zfx``, ``XM``). ``fm, fl,
    fr, ft`` receive the mass flux, the normal momentum flux seen by the cell behind
    and by the cell ahead, and the tangential momentum flux; with ``store`` the mass
    flux also goes into ``F``, and whether the face is held at rest
    (:func:`face_admissible`; ``spacing`` the distance of the cells, ``static`` the
    rheology's static coefficients) into ``AD``. ``S0[:, i]`` and ``S1[:, i + di]`` are
    the limited differences of the two cells along the face normal (zeros at first
    order).
    """
    if a >= b:
        return
    step = np.uint64(di)
    for i in range(np.uint64(a), np.uint64(b)):
        m, pl, pr, t = interior_face(
            _cell(V, z, c2, cth, st, UN, UT, B, j, i),
            _cell(V, z, c2, cth, st, UN, UT, B, j + dj, i + step),
            _slopes_at(S0, i), _slopes_at(S1, i + step), zf[0, j, i], zf[1, j, i], g, thr,
        )  # fmt: skip
        fm[i], fl[i], fr[i], ft[i] = m, pl, pr, t
    for i in range(a, b):
        if st[j, i] != CORE or st[j + dj, i + di] != CORE:
            fm[i], fl[i], fr[i], ft[i] = face_values(
                _cell(V, z, c2, cth, st, UN, UT, B, j, i),
                _cell(V, z, c2, cth, st, UN, UT, B, j + dj, i + di),
                _slopes_at(S0, i), _slopes_at(S1, i + di), zf[0, j, i], zf[1, j, i], g, thr,
            )  # fmt: skip
    if store:
        for i in range(np.uint64(a), np.uint64(b)):
            F[j, i] = fm[i]
    if store and (static[0] != 0.0 or static[1] != 0.0):  # (else every flag stays 1)
        for i in range(np.uint64(a), np.uint64(b)):
            AD[j, i] = face_admissible(
                V[j, i], z[j, i], c2[j, i], cth[j, i],
                V[j + dj, i + step], z[j + dj, i + step], c2[j + dj, i + step],
                cth[j + dj, i + step], g, spacing, static,
            )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _row_union(lo, hi, j0, j1):
    if lo[j0] >= hi[j0]:
        return lo[j1], hi[j1]
    if lo[j1] >= hi[j1]:
        return lo[j0], hi[j0]
    return min(lo[j0], lo[j1]), max(hi[j0], hi[j1])


@njit(cache=True, error_model="numpy")
def split_rows(lo, hi, j0, j1, parts, chunks):
    """Row boundaries of ``parts`` chunks of ``j0 <= j < j1`` with equal active cells.

    ``chunks`` (length ``parts + 1``) receives them; empty chunks are allowed.
    """
    total = 0
    for j in range(j0, j1):
        total += max(0, hi[j] - lo[j])
    chunks[0] = j0
    c = 1
    seen = 0
    for j in range(j0, j1):
        seen += max(0, hi[j] - lo[j])
        while c < parts and seen * parts >= c * total:
            chunks[c] = j + 1
            c += 1
    while c <= parts:
        chunks[c] = j1
        c += 1


BUFFER_ROWS = 24
"""Rows (of the raster's width) of the per-chunk buffer of :func:`sweep_rows`."""


def _sweep(
    V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
    lo, hi, chunks, buffers, order, g, thr, theta, dt, dx, dy, kind, params,
    XM, YM, PX1, PY1, held, heun_final, Vb, PXb, PYb, DPX, DPY, hxx, hxy, hyy, curvature,
    ADX, ADY, bent,
):  # fmt: skip
    """Pass 2: faces and momentum, rows ``chunks[c] <= j < chunks[c + 1]`` per chunk.

    ``buffers[c]`` (:data:`BUFFER_ROWS` rows of the raster's width, zeros at the
    start of the stage) is chunk ``c``'s: see :func:`sweep_rows`.
    """
    # the parameters as scalars (a tuple): no reference counting of an array per call
    pt = parameter_tuple(params)
    for c in prange(chunks.size - 1):
        sweep_rows(
            V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
            lo, hi, chunks[c], chunks[c + 1], buffers[c], order, g, thr, theta, dt, dx, dy,
            kind, pt, XM, YM, PX1, PY1, held, heun_final, Vb, PXb, PYb, DPX, DPY,
            hxx, hxy, hyy, curvature, ADX, ADY, bent,
        )  # fmt: skip


@njit(cache=True, error_model="numpy")
def sweep_rows(
    V, PX, PY, z, c2, cth, gx, gy, st, zfx, zfy, UX, UY, BX, BY,
    lo, hi, j0, j1, buffer, order, g, thr, theta, dt, dx, dy, kind, pt,
    XM, YM, PX1, PY1, held, heun_final, Vb, PXb, PYb, DPX, DPY, hxx, hxy, hyy, curvature,
    ADX, ADY, bent,
):  # fmt: skip
    """Faces and momentum of rows ``j0 <= j < j1`` (one chunk of :func:`sweep`).

    Per row: the y faces above it (the ones below were computed for the row before),
    the x faces, then the momentum of its active core cells from the face buffers.
    A single stage (first order, or the first Heun stage) stores its explicit
    increment in ``DPX, DPY`` and integrates the friction from the stage's start.
    The final Heun stage (``heun_final``) builds the Heun explicit update
    ``P_n + (ΔP₁ + ΔP₂)/2`` from the step's start ``(Vb, PXb, PYb)`` and integrates the
    friction once over the whole step from ``P_n``, so that friction transients keep
    the accuracy of the first-order update instead of being averaged twice.
    ``buffer`` rows: 0–3 the y faces below the current row (mass flux, normal momentum
    flux seen by the lower and by the upper cell, tangential momentum flux), 4–7 those
    above, 8–11 the row's x faces, and at second order 12–15 and 16–19 the y slopes of
    the current and the next row of cells, 20–23 the x slopes of the current row (left
    zero at first order); ``pt`` is the rheology's parameter tuple.
    """
    if j0 >= j1:
        return
    rdx, rdy = 1.0 / dx, 1.0 / dy
    second = order == 2
    bm, bl, br, bt = buffer[0], buffer[1], buffer[2], buffer[3]
    am, al, ar, at = buffer[4], buffer[5], buffer[6], buffer[7]
    xm, xl, xr, xt = buffer[8], buffer[9], buffer[10], buffer[11]
    y_here, y_next, sx = buffer[12:16], buffer[16:20], buffer[20:24]
    static = static_coefficients(kind, pt)
    a, b = _row_union(lo, hi, j0 - 1, j0)
    # the faces below the chunk (their mass fluxes belong to the chunk below)
    if second:
        _row_slopes(V, z, c2, cth, st, UY, UX, BY, j0 - 1, a, b, 1, 0, thr, theta, y_here)
        _row_slopes(V, z, c2, cth, st, UY, UX, BY, j0, a, b, 1, 0, thr, theta, y_next)
    _row_faces(V, z, c2, cth, st, UY, UX, BY, zfy, YM, j0 - 1, a, b, 1, 0, g, thr,
               y_here, y_next, bm, bl, br, bt, False, ADY, dy, static)  # fmt: skip
    y_here, y_next = y_next, y_here
    pa, pb = a, b  # the columns of the current row whose y slopes are in y_here
    for j in range(j0, j1):
        a, b = _row_union(lo, hi, j, j + 1)
        if second:
            _row_slopes(V, z, c2, cth, st, UY, UX, BY, j, a, min(b, pa), 1, 0, thr, theta,
                        y_here)  # fmt: skip
            _row_slopes(V, z, c2, cth, st, UY, UX, BY, j, max(a, pb), b, 1, 0, thr, theta,
                        y_here)  # fmt: skip
            _row_slopes(V, z, c2, cth, st, UY, UX, BY, j + 1, a, b, 1, 0, thr, theta, y_next)
        _row_faces(V, z, c2, cth, st, UY, UX, BY, zfy, YM, j, a, b, 1, 0, g, thr,
                   y_here, y_next, am, al, ar, at, True, ADY, dy, static)  # fmt: skip
        pa, pb = a, b
        la, lb = lo[j], hi[j]
        if la < lb:
            # x faces la - 1|la to lb - 1|lb, and the slopes of their cells
            if second:
                _row_slopes(V, z, c2, cth, st, UX, UY, BX, j, la - 1, lb + 1, 0, 1, thr,
                            theta, sx)  # fmt: skip
            _row_faces(V, z, c2, cth, st, UX, UY, BX, zfx, XM, j, la - 1, lb, 0, 1, g, thr,
                       sx, sx, xm, xl, xr, xt, True, ADX, dx, static)  # fmt: skip
            for i in range(la, lb):
                if st[j, i] != CORE:
                    continue
                if heun_final:
                    base = (Vb[j, i], PXb[j, i], PYb[j, i], DPX[j, i], DPY[j, i])
                else:
                    base = (0.0, 0.0, 0.0, 0.0, 0.0)
                px0, py0 = PX[j, i], PY[j, i]
                gxc, gyc = gx[j, i], gy[j, i]
                # the momentum flowing in from each neighbour, re-projected onto this
                # cell's tangent plane (see :func:`bend_rate`)
                bend = 0.0
                if bent[j, i]:  # (on a plane every neighbour has the same gradient)
                    bend = c2[j, i] * (
                        rdx * bend_rate(xm[i - 1], UX[j, i - 1], UY[j, i - 1], gx[j, i - 1],
                                        gy[j, i - 1], gxc, gyc)
                        + rdx * bend_rate(-xm[i], UX[j, i + 1], UY[j, i + 1], gx[j, i + 1],
                                          gy[j, i + 1], gxc, gyc)
                        + rdy * bend_rate(bm[i], UX[j - 1, i], UY[j - 1, i], gx[j - 1, i],
                                          gy[j - 1, i], gxc, gyc)
                        + rdy * bend_rate(-am[i], UX[j + 1, i], UY[j + 1, i], gx[j + 1, i],
                                          gy[j + 1, i], gxc, gyc)
                    )  # fmt: skip
                # bed-normal stress over ρ g h, at the velocity the stage (the step, for
                # the final Heun stage) starts from
                normal = cth[j, i]
                if curvature and kind != FRICTIONLESS and bent[j, i]:  # (plane: no curvature)
                    v0 = base[0] if heun_final else V[j, i]
                    inv = 1.0 / v0 if v0 > 0.0 else 0.0
                    p0x = base[1] if heun_final else px0
                    p0y = base[2] if heun_final else py0
                    normal = normal_stress_factor(
                        p0x * inv, p0y * inv, normal, hxx[j, i], hxy[j, i], hyy[j, i], g
                    )
                bed = (c2[j, i], cth[j, i], gxc, gyc, normal)
                px, py, dpx, dpy = _momentum(
                    V[j, i], px0, py0, base, bed, dt, rdx, rdy, thr, kind, pt, heun_final,
                    xm[i] - xm[i - 1], am[i] - bm[i], xl[i] - xr[i - 1], at[i] - bt[i],
                    al[i] - br[i], xt[i] - xt[i - 1], bend, g,
                )  # fmt: skip
                PX1[j, i] = px
                PY1[j, i] = py
                if second and not heun_final:  # the final Heun stage needs it
                    DPX[j, i] = dpx
                    DPY[j, i] = dpy
                resting = px0 == 0.0 and py0 == 0.0 and px == 0.0 and py == 0.0
                held[j, i] = 1 if resting else 0
        bm, am = am, bm
        bl, al = al, bl
        br, ar = ar, br
        bt, at = at, bt
        y_here, y_next = y_next, y_here


@njit(cache=True, forceinline=True, error_model="numpy")
def bend_rate(m, ux, uy, gxn, gyn, gxc, gyc):
    """Rate at which the inflow through one face changes slope, for its re-projection.

    ``m`` is the mass flux into the cell (m²/s; <= 0: nothing flows in), ``ux, uy``
    the velocity (map components) of the neighbour it comes from, ``gxn, gyn`` and
    ``gxc, gyc`` the bed gradients of the neighbour and of the cell. The inflow carries
    the neighbour's bed-tangent velocity ``w = (u, ∇z_n·u)``; projected onto the
    cell's tangent plane (normal ``n ∝ (−∇z_c, 1)``) its map components become
    ``u + cos²θ_c ((∇z_n − ∇z_c)·u) ∇z_c``. This returns ``m (∇z_n − ∇z_c)·u``; the
    caller multiplies by ``cos²θ_c`` and ``∇z_c``. Branch-free.
    """
    rate = m * ((gxn - gxc) * ux + (gyn - gyc) * uy)
    return rate if m > 0.0 else 0.0


@njit(cache=True, forceinline=True, error_model="numpy")
def normal_stress_factor(ux, uy, cth, hxx, hxy, hyy, g):
    """Bed-normal stress over ``ρ g h``: ``cosθ (1 + u_hᵀ (∇∇z) u_h / g)``.

    ``ux, uy`` are the map components of the velocity and ``hxx, hxy, hyy`` the bed's
    second derivatives. The centripetal part is ``cosθ u_hᵀ (∇∇z) u_h``, the bed's
    normal curvature along the velocity times the squared speed along the bed (to first
    order in h/R; positive on concave beds).
    """
    k = ux * ux * hxx + 2.0 * ux * uy * hxy + uy * uy * hyy
    return cth * (1.0 + k / g)


@njit(cache=True, forceinline=True, error_model="numpy")
def _momentum(
    v, px0, py0, base, bed, dt, rdx, rdy, thr, kind, pt, heun_final,
    dmx, dmy, dnx, dty, dny, dtx, bend, g,
):  # fmt: skip
    """Momentum of a core cell from its flux differences, with basal resistance.

    ``v, px0, py0`` are the stage's source state of the cell; ``base`` (used by the
    final Heun stage) the step's start ``(V, PX, PY)`` and the first stage's explicit
    increments ``(ΔPx, ΔPy)``. ``dmx, dmy`` are the differences (right minus left
    face) of the mass fluxes along x and y, ``dnx, dty`` those of the x momentum
    through x and y faces, ``dny, dtx`` those of the y momentum through y and x faces.
    ``bed`` is ``(cos²θ, cosθ, ∂z/∂x, ∂z/∂y, σ / (ρ g h))`` of the cell (the last from
    :func:`normal_stress_factor` at the velocity the stage, or the step for the final
    Heun stage, starts from; where it is not positive the material is airborne and
    feels no basal resistance) and ``bend`` the re-projection of the inflow (the sum of
    :func:`bend_rate` over the faces, times ``cos²θ``), added along ``∇z`` to the
    explicit increments.
    Returns the new momentum and the explicit increments of this stage. Scalars only:
    for a helper that takes arrays and has branches, Numba keeps a reference-count
    increment and decrement per array argument and call, which in the face loop cost
    more than the whole momentum update.
    """
    c2, cth, gx, gy, normal = bed
    vs = v - dt * (dmx * rdx + dmy * rdy)
    # The bed-slope force of the fluxes acts on the stage's volume v; the material the
    # step brings in (or takes away), vs − v, feels it too: without this the thin rear
    # of a fast layer, which loses mass every step, gains speed on every step (the
    # force of v on the mass vs < v) and the front loses it, by O(1) on steep slopes.
    gravity = dt * g * c2 * (vs - v)
    dpx = -dt * (dnx * rdx + dty * rdy) + dt * bend * gx - gravity * gx
    dpy = -dt * (dny * rdy + dtx * rdx) + dt * bend * gy - gravity * gy
    # Depth for friction and the film rule: the tentative new volume, except for a
    # cell at rest, which keeps its volume if it stays held, so that the decision to
    # hold it cannot depend on dt through fluxes the lock will cancel.
    if heun_final:
        vb, pxb, pyb, dpx1, dpy1 = base
        px0, py0 = pxb, pyb
        resting = px0 == 0.0 and py0 == 0.0 and vb > 0.0
        v_est = vb if resting else 0.5 * (vb + vs)
        px = px0 + 0.5 * (dpx1 + dpx)
        py = py0 + 0.5 * (dpy1 + dpy)
    else:
        resting = px0 == 0.0 and py0 == 0.0 and v > 0.0
        v_est = v if resting else vs
        px = px0 + dpx
        py = py0 + dpy
    if v_est * cth < thr:
        px = 0.0
        py = 0.0
    elif kind != FRICTIONLESS:
        px, py = apply_friction(v_est, px0, py0, px, py, cth, normal, gx, gy, dt, kind, pt)
    return px, py, dpx, dpy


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
    and the occupied columns ``ra[j]:rb[j]`` (``V1 > 0``) of these rows. (Arrays,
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
        f = XM[j, i]
        if f != 0.0:
            use, fk, _ = _limited_flux(f, k_here, fac[j, i + 1], a, held[j, i + 1], ADX[j, i],
                                       1.0)  # fmt: skip
            if use:
                q = w * fk
                d = i if fk > 0.0 else i + 1
                XV[j, i] += q
                XU[j, i] += q * UX[j, d]
                XW[j, i] += q * UY[j, d]
        if j + 1 >= NY:
            continue
        f = YM[j, i]
        if f != 0.0:
            use, fk, _ = _limited_flux(f, k_here, fac[j + 1, i], a, held[j + 1, i], ADY[j, i],
                                       1.0)  # fmt: skip
            if use:
                q = w * fk
                d = j if fk > 0.0 else j + 1
                YV[j, i] += q
                YU[j, i] += q * UX[d, i]
                YW[j, i] += q * UY[d, i]


@njit(cache=True, error_model="numpy")
def measure_row(V, PX, PY, st, c2, gx, gy, g, rdx, rdy, kacc, j, la, lb, scratch,
                lam_r, ke_r, sp_r, arg_r, mov_r, bad_r, cth, tarr, arrival, tk_r,
                new_r, watch):  # fmt: skip
    """Measure the state of row ``j``'s columns ``la <= i < lb`` into the per-row arrays.

    CFL rate, kinetic energy, top speed and its column, moving cells and the first
    non-finite column of the core cells (:func:`cell_measures`, :func:`add_cell`);
    for the rest test, the top speed of the cells at least ``arrival`` thick
    (``tk_r``) and, with ``watch``, the number of cells that have reached that
    thickness without an arrival time yet in ``tarr`` (``new_r``: the front advanced).
    ``scratch`` (4 rows of the raster's width) receives the per-cell measures of a
    vectorised pass; the sums are then taken in column order. The row's CFL rate is
    ``(r + sqrt(r² + q)) / 2`` with ``r`` and ``q`` the largest wave rate and slope term
    of its cells (:func:`cell_measures`; at least each cell's own rate, and exactly the
    wave rate on a flat bed). Returns the occupied columns ``first, last`` (``V > 0``,
    any status; ``lb, la`` if none).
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
        if st[j, i] != CORE:
            if v > 0.0:
                first = min(first, i)
                last = i + 1
            continue
        px = PX[j, i]
        py = PY[j, i]
        if not (math.isfinite(v) and math.isfinite(px) and math.isfinite(py)):
            if bad < 0:
                bad = i
            continue
        if v <= 0.0:
            continue
        first = min(first, i)
        last = i + 1
        moving = px != 0.0 or py != 0.0
        row = add_cell(row, i, moving, scratch[0, i], scratch[1, i], scratch[2, i])
        slope_term = max(slope_term, scratch[3, i])
        if v * cth[j, i] >= arrival:
            if moving:
                thick_top2 = max(thick_top2, scratch[1, i])
            if watch and math.isnan(tarr[j, i]):
                arrived += 1
    rate, ke, top2, arg, count = row
    lam = 0.5 * (rate + math.sqrt(rate * rate + slope_term))
    store_row((lam, ke, top2, arg, count), bad, j, lam_r, ke_r, sp_r, arg_r, mov_r, bad_r)
    tk_r[j] = math.sqrt(thick_top2)
    new_r[j] = arrived
    return first, last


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
def cell_measures(v, px, py, c2, gx, gy, g, rdx, rdy, kacc):
    """Wave rate, squared speed along the bed, kinetic energy and slope term of a cell.

    The wave rate is ``r = (|u| + a)/dx + (|v| + a)/dy`` with ``a = sqrt(g c2 W)``,
    ``W = c2 v``; ``rdx, rdy`` are the reciprocal spacings. A layer on a slope gains
    speed during the step, at up to ``A = g cos²θ |∇z|`` (map components: g sinθ cosθ),
    so the CFL rate ``λ`` is the one whose step ``dt = C/λ`` keeps
    ``(r + A dt / min(dx, dy)) dt <= C``: ``λ = (r + sqrt(r² + q)) / 2`` with the slope
    term ``q = kacc A / g``, ``kacc = 4 g C / min(dx, dy)`` (0: the wave rate alone) and
    ``|∇z|`` bounded by ``|∂z/∂x| + |∂z/∂y|`` (at most √2 times it; no root).
    :func:`measure_row` forms ``λ`` from the row's largest ``r`` and ``q``. Without it a
    thin layer released on a 75° slope, whose waves are slow, takes a first step of
    seconds in which it crosses cells. For a cell with ``v > 0``; branch-free
    (meaningless for ``v <= 0``, which :func:`add_cell` skips).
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


prepare, prepare_serial = parallel_and_serial(_prepare)
sweep, sweep_serial = parallel_and_serial(_sweep)
outflow_factors, outflow_factors_serial = parallel_and_serial(_outflow_factors)
mass_update, mass_update_serial = parallel_and_serial(_mass_update)
