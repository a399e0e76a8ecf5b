"""The contact law, shared by particle–particle and particle–wall contacts (Numba).

Derivation (and where the seed's Annex IV is corrected)
-------------------------------------------------------
Let ``n = (x_i − x_j)/|x_i − x_j|`` point from particle j to particle i (for a wall: from
the wall's contact point to the particle). The material point of i at the contact is at
``−R_i n`` from its centre, that of j at ``+R_j n``. Their relative velocity is

    v = (v_i + ω_i × (−R_i n)) − (v_j + ω_j × (R_j n)) = (v_i − v_j) − (R_i ω_i + R_j ω_j) × n,

which is the seed's (iv.2) *only* with n pointing from 2 to 1 (with n from 1 to 2, as its
figure suggests, the rotational term changes sign). The normal part is ``v_n = v · n``
(positive when separating) and the tangential part is ``v_t = v − v_n n``. The seed's
(iv.6) adds ``(ω_1 R_1 + ω_2 R_2) × n`` back to that, which cancels the rotational term it
contains and would make rolling produce no tangential slip: it is wrong. (iv.3)–(iv.4)
are *increments* (``δ_N = v_n dt``); here the normal force uses the total overlap
``δ = R_i + R_j − |x_i − x_j|`` so no drift accumulates:

    F_n = (k_n δ − c_n v_n) n                  (force on i; linear law)
    F_n = max(k_H δ^{3/2} − η δ^{1/4} v_n, 0) n  (Hertz, k_H = (4/3) E* √R*, η = α √(m* k_H))

The linear law allows the small tensile dashpot force at the end of a contact (the
classical solution ``e = exp(−π ζ/√(1 − ζ²))`` assumes it); the Hertz law never attracts,
and its Tsuji coefficient is calibrated with that clamp. The Coulomb limit uses the
compressive part ``max(F_n, 0)`` only.

The tangential spring ``ξ`` accumulates ``v_t dt`` (iv.7); before the increment the stored
spring is projected onto the current tangent plane and rescaled to its previous length
(a rotation of the spring with the contact to first order; :func:`rotate_spring`, done
by the caller). The trial force
``F_t = −k_t ξ − c_t v_t`` is limited by the Coulomb slider (iv.8–iv.9,
``|F_t| <= μ |F_n| + c A_c``). When it slides the spring is reset to carry the Coulomb
force alone, ``ξ = −F_t/k_t`` (no viscous force in gross sliding); the friction work of the
step is what the force did on the slip minus the change of the spring's energy,
``−F_t · v_t dt − Δ(½ k_t |ξ|²)``, which closes the energy balance exactly even when the
spring jumps as a contact starts to slide. (LAMMPS keeps the viscous part,
``ξ = −(F_t + c_t v_t)/k_t``; with the Mindlin stiffness falling as the contact unloads,
that makes a sliding contact stick spuriously at the end of a damped impact, and the
tangential impulse of a gross-sliding Hertz–Mindlin impact falls 5–10 % below
``μ (1 + e) m v_n`` — see ``tests/dem/test_dem_chung_ooi.py``.) The torques are
``(−R_i n) × F_t`` on i and ``(R_j n) × (−F_t)`` on j (both ``−R n × F_t``).

Rolling resistance (elastic–plastic spring, Ai et al. 2011 type C): the rolling angle
``θ_r`` accumulates the tangential part of ``(ω_i − ω_j) dt`` (rotated like ``ξ``); the
rolling torque ``M_r = −k_r θ_r − c_r ω_r`` on i (``+`` on j), ``k_r = κ k_t R*²``,
``c_r = 2 ζ_r √(k_r I_r)``, ``1/I_r = 1/(I_i + m_i R_i²) + 1/(I_j + m_j R_j²)``, limited to
``μ_r R* |F_n|``.
"""

from __future__ import annotations

import math

from numba import njit

from runout.dem.materials import LAW_LINEAR

__all__ = ["FASTMATH", "contact_law", "rolling_law", "rotate_spring", "rotate_spring_dx"]

# Fast-math flags of the contact kernels: no "nnan"/"ninf" (so NaN/inf still propagate to
# the blow-up check), only re-association, contraction (FMA), reciprocal division and
# approximate functions.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

# The functions below take and return scalars only and are inlined into the contact loops:
# an array argument of an inlined function costs an atomic reference-count increment and
# decrement per call, which in a loop over contacts costs more than the contact law itself.


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def rotate_spring(hx, hy, hz, nx, ny, nz):
    """Project the spring ``h`` on the plane ⟂ n, keeping its length.

    The length is restored by ``s = √(old²/new²)`` in its (1,1) Padé form about 1,
    ``(new² + 3 old²)/(3 new² + old²)``, whose relative error is below
    ``(d²/old²)³/16`` (``d = h·n``) — under 1e-13 for the small rotation of a contact in
    one step; the square root itself for larger rotations.

    Returns
    -------
    tuple
        The rotated spring ``(hx, hy, hz)``.
    """
    old2 = hx * hx + hy * hy + hz * hz
    if old2 == 0.0:
        return 0.0, 0.0, 0.0
    d = hx * nx + hy * ny + hz * nz
    hx -= d * nx
    hy -= d * ny
    hz -= d * nz
    new2 = hx * hx + hy * hy + hz * hz
    if new2 > 0.0:
        s = (new2 + 3.0 * old2) / (3.0 * new2 + old2)
        if d * d > 1e-4 * old2:
            s = math.sqrt(old2 / new2)
        hx *= s
        hy *= s
        hz *= s
    return hx, hy, hz


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def rotate_spring_dx(hx, hy, hz, dx, dy, dz, r2, q):
    """:func:`rotate_spring` from the unnormalised branch vector ``d = r n``.

    ``r2 = |d|²`` and ``q = 1/r2``. The same projection and Padé rescaling, written so
    that its division does not wait for the square root of ``r2`` (``(h·n)² = (h·d)²/r2``:
    ``s = (4 o r2 − (h·d)²)/(4 o r2 − 3 (h·d)²)`` with ``o = |h|²``), which shortens the
    dependency chain of a contact by one division.
    """
    o = hx * hx + hy * hy + hz * hz
    if o == 0.0:
        return 0.0, 0.0, 0.0
    dp = hx * dx + hy * dy + hz * dz
    t = dp * q
    hx -= t * dx
    hy -= t * dy
    hz -= t * dz
    dp2 = dp * dp
    or2 = o * r2
    if or2 > dp2:
        s = (4.0 * or2 - dp2) / (4.0 * or2 - 3.0 * dp2)
        if dp2 > 1e-4 * or2:
            s = math.sqrt(or2 / (or2 - dp2))
        hx *= s
        hy *= s
        hz *= s
    return hx, hy, hz


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def contact_law(
    law,
    p1,
    p2,
    mu,
    coh,
    p10,
    p11,
    p12,
    p13,
    p14,
    delta,
    nx,
    ny,
    nz,
    vx,
    vy,
    vz,
    rstar,
    sm,
    hx,
    hy,
    hz,
    dt,
):
    """Normal and tangential force of one contact, and the updated tangential spring.

    Parameters
    ----------
    law, p1, p2, mu, coh, p10, p11, p12, p13, p14 : float
        Slots 0, 1, 2, 5, 9, 10, 11, 12, 13 and 14 of the contact's parameter vector (see
        :mod:`runout.dem.materials`).
    delta : float
        Overlap (> 0).
    nx, ny, nz : float
        Unit normal from j (or the wall) to i.
    vx, vy, vz : float
        Relative velocity of the contact points (i minus j).
    rstar, sm : float
        Effective radius and ``√m*``.
    hx, hy, hz : float
        Tangential spring, already rotated into the current tangent plane
        (:func:`rotate_spring`).
    dt : float
        Time step.

    Returns
    -------
    tuple
        ``(fx, fy, fz, cx, cy, cz, fn, afn, kt, e_n, e_t, d_dash, d_fric, hx, hy, hz,
        kst)``: force on i, ``c = n × F_t`` (torque on i is ``−R_i c``, on j ``−R_j c``),
        signed and compressive normal force, tangential stiffness, elastic energy of the
        normal and tangential springs, dashpot and friction work in this step, the new
        tangential spring, and the coefficient of the per-contact step check: the contact
        is past its critical step when ``dt² kst > m*`` (:mod:`runout.dem._critical`).
    """
    vn = vx * nx + vy * ny + vz * nz
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    if law == LAW_LINEAR:
        kn = p1
        kt = p2
        ikt = p12
        cn = p10 * sm  # 2 ζ_n √(k_n m*)
        ct = p11 * sm  # 2 ζ_t √(k_t m*)
        fn_el = kn * delta
        fn = fn_el - cn * vn
        kst = p14
    else:
        sq = math.sqrt(rstar * delta)  # Hertz contact radius a = √(R* δ)
        fn_el = 4.0 / 3.0 * p1 * sq * delta
        kt = 8.0 * p2 * sq
        ikt = 1.0 / kt if kt > 0.0 else 0.0
        s4 = math.sqrt(sq) * sm  # (R* δ)^{1/4} √m*
        cn = p10 * s4  # α √(m* k_H) δ^{1/4},  k_H = (4/3) E* √R*
        ct = p11 * s4  # α √(m* 8 G* √R*) δ^{1/4}
        # Hertz: no attraction (the Tsuji α is calibrated with this clamp)
        fn = max(fn_el - cn * vn, 0.0)
        kst = p14 * sq  # tangent stiffness 2 E* √(R* δ) over 4 g² (see _critical)
    # elastic energy: ½ k δ² (linear), (2/5) F δ (Hertz)
    e_n = p13 * fn_el * delta
    d_dash = (fn_el - fn) * vn * dt
    afn = max(fn, 0.0)  # a tensile (dashpot) normal force presses nothing together

    # tangential spring: increment, Coulomb limit
    r2 = hx * hx + hy * hy + hz * hz  # |ξ|² before the increment
    hx += vtx * dt
    hy += vty * dt
    hz += vtz * dt
    ftx = -kt * hx - ct * vtx
    fty = -kt * hy - ct * vty
    ftz = -kt * hz - ct * vtz
    limit = mu * afn
    if coh != 0.0:
        limit += coh * 2.0 * math.pi * rstar * delta
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    d_fric = 0.0
    if ft2 > limit * limit:
        # gross sliding: the force is the Coulomb force along the trial direction and the
        # spring is reset to carry it alone (no viscous part while sliding)
        s = limit / math.sqrt(ft2)
        ftx *= s
        fty *= s
        ftz *= s
        if kt > 0.0:
            # friction work: what the force did on the slip minus the change of the
            # spring's energy (closes the balance exactly, including the jump of the
            # spring when a contact starts to slide)
            hx = -ftx * ikt
            hy = -fty * ikt
            hz = -ftz * ikt
            d_fric = -(ftx * vtx + fty * vty + ftz * vtz) * dt - 0.5 * kt * (
                hx * hx + hy * hy + hz * hz - r2
            )
    else:
        d_dash += ct * (vtx * vtx + vty * vty + vtz * vtz) * dt
    e_t = 0.5 * kt * (hx * hx + hy * hy + hz * hz)

    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    fx = fn * nx + ftx
    fy = fn * ny + fty
    fz = fn * nz + ftz
    return fx, fy, fz, cx, cy, cz, fn, afn, kt, e_n, e_t, d_dash, d_fric, hx, hy, hz, kst


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def rolling_law(ax, ay, az, nx, ny, nz, wx, wy, wz, kt, rstar, ieff, afn, mur, krr, zr, dt):
    """Rolling resistance torque of one contact and the updated rolling angle.

    Parameters
    ----------
    ax, ay, az : float
        Stored rolling angle of the contact.
    nx, ny, nz : float
        Unit normal from j (or the wall) to i.
    wx, wy, wz : float
        Relative spin ``ω_i − ω_j``.
    kt, rstar, ieff, afn : float
        Tangential stiffness, effective radius, effective rolling inertia and compressive
        normal force of the contact.
    mur, krr, zr : float
        Rolling friction ``μ_r``, stiffness ratio ``k_r/(k_t R*²)`` and damping ratio
        (slots 6–8 of the parameter vector).
    dt : float
        Time step.

    Returns
    -------
    tuple
        ``(mx, my, mz, e_r, d_dash, d_fric, ax, ay, az)``: rolling torque on i (``−M`` on
        j), elastic energy of the rolling spring, its damping and friction work in this
        step, and the new rolling angle.
    """
    wn = wx * nx + wy * ny + wz * nz
    wtx = wx - wn * nx
    wty = wy - wn * ny
    wtz = wz - wn * nz
    kr = krr * kt * rstar * rstar
    cr = 2.0 * zr * math.sqrt(kr * ieff)
    ax, ay, az = rotate_spring(ax, ay, az, nx, ny, nz)
    a2 = ax * ax + ay * ay + az * az
    ax += wtx * dt
    ay += wty * dt
    az += wtz * dt
    mx = -kr * ax - cr * wtx
    my = -kr * ay - cr * wty
    mz = -kr * az - cr * wtz
    mlim = mur * rstar * afn
    m2 = mx * mx + my * my + mz * mz
    d_dash = 0.0
    d_fric = 0.0
    if m2 > mlim * mlim:
        s = mlim / math.sqrt(m2)
        mx *= s
        my *= s
        mz *= s
        if kr > 0.0:
            ax = -mx / kr
            ay = -my / kr
            az = -mz / kr
            d_fric = -(mx * wtx + my * wty + mz * wtz) * dt - 0.5 * kr * (
                ax * ax + ay * ay + az * az - a2
            )
    else:
        d_dash = cr * (wtx * wtx + wty * wty + wtz * wtz) * dt
    e_r = 0.0
    if kr > 0.0:
        e_r = 0.5 * kr * (ax * ax + ay * ay + az * az)
    return mx, my, mz, e_r, d_dash, d_fric, ax, ay, az
