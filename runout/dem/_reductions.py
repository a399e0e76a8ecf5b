"""Chunk reductions and the energy ledger of a step, blow-up checks, energy shares.

The serial bookkeeping of :func:`runout.dem.engine.advance` after the kernels of a step:
:func:`chunk_sums` adds the chunks' sums in chunk order (and the wall forces, impulses and
force peaks), :func:`book_step` books the works, energies and dissipation of the step in
``ebuf``, :func:`blow_up`, :func:`contact_checks` and :func:`energy_growth` name the
particle (or pair) of a blow-up. Also
the per-particle shares of the energy sums (:func:`_energy_shares`, for the open-system
ledger), the inverse masses and the gravitational energy of the periodic images.
"""

from __future__ import annotations

import math

from numba import njit

from runout.dem._layout import (
    CONTACT_ENERGY,
    CONTACT_STEP,
    E_AC,
    E_AF,
    E_AL,
    E_AM,
    E_AX,
    E_DDASH,
    E_DEST,
    E_DFRIC,
    E_DLOCAL,
    E_DMASS,
    E_EN,
    E_ET,
    E_KR,
    E_KT,
    E_PG,
    E_POS,
    E_SD,
    E_SF,
    E_TIME,
    E_UD,
    E_UF,
    E_WEXT,
    E_WFLUID,
    ENERGY,
    F_DEREF,
    F_DQ,
    F_DSTEPS,
    F_DW,
    F_DWALL,
    F_QMAX,
    F_WORST,
    NONFINITE,
    NRS,
    OVERLAP,
    P_EI,
    P_EJ,
    P_EREF,
    P_ESTEPS,
    P_EW,
    P_NEN,
    P_NSTEP,
    P_QMAX,
    P_SI,
    P_SJ,
    P_SQ,
    P_WORST,
    R_AC,
    R_AF,
    R_AL,
    R_AM,
    R_AX,
    R_BC,
    R_BF,
    R_BL,
    R_BM,
    R_BX,
    R_DD,
    R_DF,
    R_EI,
    R_EN,
    R_EREF,
    R_ESTEPS,
    R_ET,
    R_EW,
    R_EWALL,
    R_KPOS,
    R_KR,
    R_KT,
    R_NEN,
    R_NSTEP,
    R_PG,
    R_PGNEXT,
    R_QMAX,
    R_SI,
    R_SQ,
    R_SW,
    R_WORST,
)


@njit(cache=True, error_model="numpy")
def _energy_shares(
    mi,
    ii,
    pg,
    vx0,
    vy0,
    vz0,
    vx1,
    vy1,
    vz1,
    wx0,
    wy0,
    wz0,
    wx1,
    wy1,
    wz1,
    cfx,
    cfy,
    cfz,
    ctx,
    cty,
    ctz,
    dfx,
    dfy,
    dfz,
    lfx,
    lfy,
    lfz,
    ltx,
    lty,
    ltz,
    fex,
    fey,
    fez,
    ewn,
    ewt,
    dt,
    am,
):
    """One particle's shares of the energy sums of :func:`_update_rows` (the same terms).

    ``pg``: its gravitational energy (periodic image included); the velocities before (0)
    and after (1) the kick; the contact, drag and local damping forces and torques;
    ``fe*`` its external force; ``ewn``, ``ewt`` the elastic energy of its wall contacts;
    ``dt``, ``am`` the time step and the mass damping. Returns the ``NPE`` shares in the
    order of the ``PE_*`` columns (``PE_KT``, ``PE_KR``, ``PE_PG``, ``PE_EWN``, ``PE_EWT``,
    ``PE_BC`` … ``PE_BX``, ``PE_AC`` … ``PE_AX``). Scalars only: an array argument costs an atomic
    reference count increment and decrement per call, more than the arithmetic.
    """
    hdt = 0.5 * dt
    fmx = -am * mi * 0.5 * (vx0 + vx1)
    fmy = -am * mi * 0.5 * (vy0 + vy1)
    fmz = -am * mi * 0.5 * (vz0 + vz1)
    tmx = -am * ii * 0.5 * (wx0 + wx1)
    tmy = -am * ii * 0.5 * (wy0 + wy1)
    tmz = -am * ii * 0.5 * (wz0 + wz1)
    return (
        0.5 * mi * (vx0 * vx1 + vy0 * vy1 + vz0 * vz1),  # PE_KT
        0.5 * ii * (wx0 * wx1 + wy0 * wy1 + wz0 * wz1),  # PE_KR
        pg,  # PE_PG
        ewn,  # PE_EWN
        ewt,  # PE_EWT
        hdt * (cfx * vx0 + cfy * vy0 + cfz * vz0 + ctx * wx0 + cty * wy0 + ctz * wz0),  # PE_BC
        hdt * (fmx * vx0 + fmy * vy0 + fmz * vz0 + tmx * wx0 + tmy * wy0 + tmz * wz0),  # PE_BM
        hdt * (lfx * vx0 + lfy * vy0 + lfz * vz0 + ltx * wx0 + lty * wy0 + ltz * wz0),  # PE_BL
        hdt * (dfx * vx0 + dfy * vy0 + dfz * vz0),  # PE_BF
        hdt * (fex * vx0 + fey * vy0 + fez * vz0),  # PE_BX
        hdt * (cfx * vx1 + cfy * vy1 + cfz * vz1 + ctx * wx1 + cty * wy1 + ctz * wz1),  # PE_AC
        hdt * (fmx * vx1 + fmy * vy1 + fmz * vz1 + tmx * wx1 + tmy * wy1 + tmz * wz1),  # PE_AM
        hdt * (lfx * vx1 + lfy * vy1 + lfz * vz1 + ltx * wx1 + lty * wy1 + ltz * wz1),  # PE_AL
        hdt * (dfx * vx1 + dfy * vy1 + dfz * vz1),  # PE_AF
        hdt * (fex * vx1 + fey * vy1 + fez * vz1),  # PE_AX
    )


@njit(cache=True, error_model="numpy")
def _inverse_masses(mass, inertia, rad, fixed, im, ia):
    """``1/m`` and ``1/(I + m R²)`` of every particle, 0 for fixed ones."""
    for i in range(mass.shape[0]):
        if fixed[i]:
            im[i] = 0.0
            ia[i] = 0.0
        else:
            im[i] = 1.0 / mass[i]
            ia[i] = 1.0 / (inertia[i] + mass[i] * rad[i] * rad[i])


@njit(cache=True, error_model="numpy")
def _image_energy(mass, vol, fixed, image, fpar, ipar):
    """Gravitational energy ``−Σ (m − ρ_f V) g·(k L)`` of the periodic images ``k``."""
    e = 0.0
    if ipar[0] == 0 and ipar[1] == 0 and ipar[2] == 0:
        return e
    rho_f = fpar[13] if ipar[4] != 0 else 0.0
    for i in range(mass.shape[0]):
        if fixed[i]:
            continue
        mg = mass[i] - rho_f * vol[i]
        e -= mg * (
            fpar[1] * image[i, 0] * fpar[10]
            + fpar[2] * image[i, 1] * fpar[11]
            + fpar[3] * image[i, 2] * fpar[12]
        )
    return e


@njit(cache=True, error_model="numpy")
def chunk_sums(redp, redu, wred, tot, winst, wimp, wpeak, dt):
    """The sums of the chunks' rows of a step, in chunk order (deterministic).

    ``tot``: the particle kernel's sums (``R_*`` below ``NRS``); the walls get the force of the
    particles, ``winst``, its impulse added to ``wimp`` and its magnitude to the running
    maxima ``wpeak``. Returns the pair kernel's sums: elastic normal and tangential
    energy, dashpot and friction work, and the number of overlaps above the limit.
    """
    nch = redp.shape[0]
    nw = wred.shape[1]
    e_n = 0.0
    e_t = 0.0
    d_dash = 0.0
    d_fric = 0.0
    nover = 0.0
    for c in range(NRS):
        tot[c] = 0.0
    for ch in range(nch):
        e_n += redp[ch, 0]
        e_t += redp[ch, 1]
        d_dash += redp[ch, 2]
        d_fric += redp[ch, 3]
        nover += redp[ch, 4]
        for c in range(NRS):
            tot[c] += redu[ch, c]
    for wi in range(nw):
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for ch in range(nch):
            sx += wred[ch, wi, 0]
            sy += wred[ch, wi, 1]
            sz += wred[ch, wi, 2]
        # force on the wall is minus the force on the particles
        winst[wi, 0] = -sx
        winst[wi, 1] = -sy
        winst[wi, 2] = -sz
        wimp[wi, 0] -= sx * dt
        wimp[wi, 1] -= sy * dt
        wimp[wi, 2] -= sz * dt
        # the largest force magnitude so far (one column per reader, reset apart)
        mag = math.sqrt(sx * sx + sy * sy + sz * sz)
        for c in range(wpeak.shape[1]):
            if mag > wpeak[wi, c]:
                wpeak[wi, c] = mag
    return e_n, e_t, d_dash, d_fric, nover


@njit(cache=True, error_model="numpy")
def book_step(ebuf, tot, e_n, e_t, d_dash, d_fric, pg_img, fpar, ipar, it, dt):
    """Book step ``it`` of the call into the energy ledger ``ebuf`` (``E_*``).

    The works of the last step (carried second halves plus this step's first halves), the
    energies at ``t_n``, and the contact dissipation split between dashpots and friction;
    counts the step (``ipar[7]``). ``e_n … d_fric``: the pair sums of :func:`chunk_sums`,
    ``pg_img``: the gravitational energy of the periodic images.
    """
    en_w = tot[R_EN]
    et_w = tot[R_ET]
    # works over the last step [t_{n−1}, t_n]: the carried second halves plus this
    # step's first halves (none before the first step)
    w_c = 0.0
    w_m = 0.0
    w_l = 0.0
    w_f = 0.0
    w_x = 0.0
    if ipar[9] != 0:
        w_c = ebuf[E_AC] + tot[R_BC]
        w_m = ebuf[E_AM] + tot[R_BM]
        w_l = ebuf[E_AL] + tot[R_BL]
        w_f = ebuf[E_AF] + tot[R_BF]
        w_x = ebuf[E_AX] + tot[R_BX]
    ebuf[E_AC] = tot[R_AC]
    ebuf[E_AM] = tot[R_AM]
    ebuf[E_AL] = tot[R_AL]
    ebuf[E_AF] = tot[R_AF]
    ebuf[E_AX] = tot[R_AX]
    ipar[7] += 1
    ebuf[E_KT] = tot[R_KT]
    ebuf[E_KR] = tot[R_KR]
    ebuf[E_PG] = tot[R_PG] + pg_img
    # contact dissipation of the step: minus the work of the contact forces (mid-step
    # velocities) minus the change of the elastic energy; split between dashpots and
    # friction in proportion to the per-contact estimates (half-step velocities)
    el_new = e_n + en_w + e_t + et_w
    d_contact = -w_c - (el_new - ebuf[E_EN] - ebuf[E_ET])
    est_dash = abs(d_dash + tot[R_DD])
    est_fric = abs(d_fric + tot[R_DF])
    ebuf[E_DEST] += d_dash + tot[R_DD] + d_fric + tot[R_DF]
    est = est_dash + est_fric
    # the interval [t_{n−1}, t_n] belongs to the contacts of both its ends: when the
    # last dissipative contact opened at t_n (no estimate now), the second half of its
    # work at t_{n−1} and the release of its elastic energy are still its dissipation
    sp_dash = est_dash
    sp_fric = est_fric
    if est == 0.0:
        sp_dash = ebuf[E_SD]
        sp_fric = ebuf[E_SF]
    sp = sp_dash + sp_fric
    ebuf[E_UD] = 0.0
    ebuf[E_UF] = 0.0
    if sp > 0.0:
        ebuf[E_UD] = sp_dash / sp
        ebuf[E_UF] = sp_fric / sp
        ebuf[E_DDASH] += d_contact * sp_dash / sp
        ebuf[E_DFRIC] += d_contact * sp_fric / sp
    # (no dissipative contact at either end of the step: what is left is integration
    # error, e.g. at the start and end of elastic contacts, and stays in the
    # energy-balance residual)
    ebuf[E_SD] = est_dash
    ebuf[E_SF] = est_fric
    ebuf[E_EN] = e_n + en_w
    ebuf[E_ET] = e_t + et_w
    ebuf[E_DMASS] += -w_m
    ebuf[E_DLOCAL] += -w_l
    ebuf[E_WFLUID] += w_f
    ebuf[E_WEXT] += w_x
    ebuf[E_TIME] = fpar[19] + (ipar[13] + it) * dt  # time of this force evaluation
    ebuf[E_POS] = tot[R_KPOS] + el_new


@njit(cache=True, error_model="numpy")
def blow_up(bad, ptr, nbr, pst, rad, nover, ipar, status):
    """``status``: code, step, particle and other particle of a non-finite state or overlap.

    A non-finite particle first, else the pair with the largest overlap (relative to the
    smaller radius) when ``nover`` pairs are too deep, else the particle too deep in a wall.
    """
    n = rad.shape[0]
    code = OVERLAP
    who = -1
    other = -1
    for i in range(n):
        if bad[i] == NONFINITE:
            code = NONFINITE
            who = i
            break
    if who < 0 and nover > 0:
        # the pair with the largest overlap (relative to the smaller radius)
        worst = -1.0
        for i in range(n):
            for k in range(ptr[i], ptr[i + 1]):
                j = nbr[k]
                rr = pst[k, 0] / min(rad[i], rad[j])
                if rr > worst:
                    worst = rr
                    who = i
                    other = j
    if who < 0:
        # else the particle too deep in a wall
        for i in range(n):
            if bad[i] == OVERLAP:
                who = i
                break
    status[0] = code
    status[1] = ipar[7]
    status[2] = who
    status[3] = other


@njit(cache=True, error_model="numpy")
def contact_checks(redp, redu, rb, fpar, ipar, status):
    """The per-contact checks of a step: whether a contact was past its critical step or
    opened having created energy; then ``status`` gets the pair (or particle, ``−1``) and
    ``fpar[F_D*]`` the details.

    ``redp``, ``redu``: the pair and particle kernels' chunk rows (``P_*``, ``R_*``
    columns: :func:`runout.dem._pairs._pair_rows`, :func:`runout.dem._integrate._update_rows`);
    ``rb``: the pairs whose audit was closed at the step's list rebuild (a ``P_*`` row,
    :func:`runout.dem._rebuild._close_lost`).
    Keeps the largest ``W/E_ref`` of an opened contact and ``(dt/dt_c)²`` of an active one
    in ``fpar[F_WORST]``, ``fpar[F_QMAX]``. The first chunk's offender is named (pairs
    before walls); the step check before the energy audit.
    """
    nch = redp.shape[0]
    nstep = 0.0
    nen = rb[P_NEN]
    fpar[F_WORST] = max(fpar[F_WORST], rb[P_WORST])
    for ch in range(nch):
        nstep += redp[ch, P_NSTEP] + redu[ch, R_NSTEP]
        nen += redp[ch, P_NEN] + redu[ch, R_NEN]
        fpar[F_WORST] = max(fpar[F_WORST], redp[ch, P_WORST], redu[ch, R_WORST])
        fpar[F_QMAX] = max(fpar[F_QMAX], redp[ch, P_QMAX], redu[ch, R_QMAX])
    if nstep == 0.0 and nen == 0.0:
        return False
    status[1] = ipar[7]
    fpar[F_DWALL] = -1.0
    if nstep > 0.0:
        status[0] = CONTACT_STEP
        for ch in range(nch):
            if redp[ch, P_NSTEP] > 0.0:
                status[2] = int(redp[ch, P_SI])
                status[3] = int(redp[ch, P_SJ])
                fpar[F_DQ] = redp[ch, P_SQ]
                return True
        for ch in range(nch):
            if redu[ch, R_NSTEP] > 0.0:
                status[2] = int(redu[ch, R_SI])
                status[3] = -1
                fpar[F_DWALL] = redu[ch, R_SW]
                fpar[F_DQ] = redu[ch, R_SQ]
                return True
    status[0] = CONTACT_ENERGY
    if rb[P_NEN] > 0.0:
        status[2] = int(rb[P_EI])
        status[3] = int(rb[P_EJ])
        fpar[F_DW] = rb[P_EW]
        fpar[F_DEREF] = rb[P_EREF]
        fpar[F_DSTEPS] = rb[P_ESTEPS]
        return True
    for ch in range(nch):
        if redp[ch, P_NEN] > 0.0:
            status[2] = int(redp[ch, P_EI])
            status[3] = int(redp[ch, P_EJ])
            fpar[F_DW] = redp[ch, P_EW]
            fpar[F_DEREF] = redp[ch, P_EREF]
            fpar[F_DSTEPS] = redp[ch, P_ESTEPS]
            return True
    for ch in range(nch):
        if redu[ch, R_NEN] > 0.0:
            status[2] = int(redu[ch, R_EI])
            status[3] = -1
            fpar[F_DWALL] = redu[ch, R_EWALL]
            fpar[F_DW] = redu[ch, R_EW]
            fpar[F_DEREF] = redu[ch, R_EREF]
            fpar[F_DSTEPS] = redu[ch, R_ESTEPS]
            return True
    return True


@njit(cache=True, error_model="numpy")
def energy_growth(ebuf, tot, pg_img, fpar, mass, v, ipar, status):
    """Whether the energy grew beyond its limit; then ``status`` gets the fastest particle.

    The energy available is the initial kinetic and elastic energy, the gravitational
    energy released up to ``x_{n+1}``, the work of the fluid and the external forces and
    the kinetic energy of the particles moving with the fluid.
    """
    # energy available: initial kinetic + elastic, gravity released up to x_{n+1}
    pg_next = tot[R_PGNEXT] + pg_img
    avail = (
        fpar[17] + max(0.0, fpar[18] - pg_next) + abs(ebuf[E_WFLUID]) + abs(ebuf[E_WEXT]) + fpar[20]
    )
    if not (ebuf[E_POS] > fpar[16] * avail + 1e-300 and fpar[16] > 0.0):
        return False
    n = mass.shape[0]
    who = 0
    big = -1.0
    for i in range(n):
        ke = mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        if ke > big:
            big = ke
            who = i
    status[0] = ENERGY
    status[1] = ipar[7]
    status[2] = who
    status[3] = -1
    return True
