"""Faces of the finite-volume update: reconstruction, HLL fluxes, walls and ghosts, and
whether the static resistance holds a face at rest (pass 2 of a stage, see
:mod:`runout.depthavg._stage`).

X faces ``[j, i]`` lie between cells ``(j, i)`` and ``(j, i + 1)``; Y faces ``[j, i]``
between ``(j, i)`` and ``(j + 1, i)``. A cell is passed as the tuple of
:func:`_cell`; helpers take and return scalars.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from runout.depthavg._reconstruct import CLOSED, CORE, OPEN, cell_slopes, face_state
from runout.depthavg._riemann import hll_flux, wall_flux
from runout.rheology.kernels import (
    BINGHAM,
    CHEN,
    COULOMB,
    JOHNSON,
    QUADRATIC,
    VOELLMY,
)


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
    # No creep uphill. Where neither face velocity points uphill, a mass flux uphill is
    # the HLL diffusion alone (sL sR ΔW / (sR − sL), of order a ΔW: at Froude ≪ 1 far
    # above the advected V u). On the bed-parallel form it diffuses the depth, not the
    # surface, so it moves a slow film up the slope against gravity (viscous and
    # yield-stress films above the reach of their release). It is scaled by the
    # hydrostatic weight of the wet cells: kept where the surface is level (a lake,
    # whose diffusion of η is gravity's), removed where the surface runs with the bed.
    rise = z1 - z0  # > 0: the right cell lies uphill
    # (at least one of them downhill: between two cells exactly at rest, as at the start
    # of a dam break, the flux is the Riemann problem's, whose rarefaction climbs)
    downhill = uL * rise < 0.0 or uR * rise < 0.0
    uphill = m * rise > 0.0 and uL * rise <= 0.0 and uR * rise <= 0.0 and downhill
    w = max(b0 if V0 > 0.0 else 0.0, b1 if V1 > 0.0 else 0.0)
    m = w * m if uphill else m
    t = m * (vL if m > 0.0 else vR)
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
