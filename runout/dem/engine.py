"""The time-stepping kernel: contact forces, walls, fluid, integration and bookkeeping.

One call of :func:`advance` runs ``nsteps`` steps without returning to Python. A step is

1. rebuild the Verlet list if flagged (largest displacement since the last build above half
   the skin), carrying the contact histories over (:mod:`runout.dem.neighbours`). With
   spatial sorting on, the particles are first renumbered in the order of their cells, so
   that neighbours in space are neighbours in memory: :func:`advance` returns the cell
   order, the caller permutes all per-particle arrays in one place
   (:meth:`runout.dem.state.ParticleState.permute`: the state, the wall-contact histories
   and the ids in ``order`` alike) and calls again; the pair histories follow through the
   renumbering when the list is built;
2. :func:`pair_forces` — every listed pair once (parallel over chunks of rows ``i`` of the
   half list); a pair's force and torques are added to ``i`` and ``j`` in the buffer of the
   thread that computes it (``pbuf[thread]``, per-thread buffers: no two threads write the
   same memory; one buffer on the serial path);
3. :func:`particle_update` — parallel over particles: each one *gathers* its force from the
   per-thread buffers (and clears them), adds its wall and obstacle contacts, gravity,
   buoyancy, drag and the external forces, and integrates (below). With one thread the
   result does not depend on the chunking; with several the summation order of a
   particle's contacts may differ from run to run (round-off only);
4. serial bookkeeping of the per-chunk sums: wall forces, energy, blow-up checks.

Integration (the seed's iv.12–iv.16, corrected)
-----------------------------------------------
The equation of motion with mass-proportional (Rayleigh) damping is
``m a + α m v = F + m g`` (and ``I ω̇ + α I ω = M``). Central differences put velocities at
half steps: ``v_n = (v_{n+½} + v_{n−½})/2`` (iv.13) and ``a_n = (v_{n+½} − v_{n−½})/dt``
— the seed's (iv.14) prints the difference the other way round, which is the wrong sign.
Substituting gives

    v_{n+½} = [v_{n−½} (1 − α dt/2) + (F_n/m + g) dt] / (1 + α dt/2),

which is the seed's (iv.15) (it follows from the corrected iv.14), and
``x_{n+1} = x_n + v_{n+½} dt`` (iv.16). Spheres need no orientation, so the seed's
small-angle Euler-angle update (iv.18) is not used at all.

Cundall's local non-viscous damping (optional) replaces each component of the total force
``F_a`` by ``F_a − α_l |F_a| sign(v_a)``.

Energy at ``t_n``: translational and rotational kinetic energy ``½ m v_{n−½}·v_{n+½}``
(the leapfrog's conserved "shadow" kinetic energy — exact for a linear spring), gravity
``−(m − ρ_f V) g·x_n`` on unwrapped positions, elastic energy of the normal and tangential
(and rolling) springs, and the cumulative work of dashpots, friction sliding, mass and
local damping, the fluid drag and the external forces.

The work of a force over ``[t_{n−1}, t_n]`` is the trapezoid
``½ (F_{n−1} + F_n)·v_{n−½} dt``. Its two halves are summed over the particles when they
are known: ``½ F_n·v_{n−½} dt`` before the velocity update of step n, and
``½ F_n·v_{n+½} dt`` after it (carried in ``ebuf`` to the next step, where
``v_{n+½}`` is the ``v_{n'−½}`` of step ``n' = n + 1``), so that no force of the previous
step is stored per particle.

The contact dissipation of the interval, ``−W_c − ΔE_el``, is booked when a dissipative
contact is active at either end of it: in the step where the last such contact opened, the
carried half ``½ F_{n−1}·v_{n−½} dt`` of its dashpot force and the release of its elastic
energy are still to be booked (leaving them out cost a first-order, ``2 ζ ω dt`` relative,
loss per impact).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from runout.dem._layout import (
    CHUNK,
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
    E_FIELDS,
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
    NBUF,
    NONFINITE,
    NPE,
    NRP,
    NRU,
    OK,
    OVERLAP,
    R_AC,
    R_AF,
    R_AL,
    R_AM,
    R_AX,
    R_BAD,
    R_BC,
    R_BF,
    R_BL,
    R_BM,
    R_BX,
    R_DD,
    R_DF,
    R_EN,
    R_ET,
    R_FAR,
    R_KPOS,
    R_KR,
    R_KT,
    R_PG,
    R_PGNEXT,
    RENUMBER,
    SCHUNK,
)
from runout.dem._pairs import _pair_rows, pair_forces
from runout.dem._rebuild import _rebuild
from runout.dem._reductions import _image_energy, _inverse_masses, _store_shares
from runout.dem.contacts import contact_law, rolling_law, rotate_spring
from runout.dem.walls import wall_contacts

__all__ = ["E_FIELDS", "advance", "pair_forces", "particle_update"]


@njit(cache=True, error_model="numpy")
def _update_rows(
    i0,
    i1,
    x,
    v,
    w,
    rad,
    mass,
    inertia,
    vol,
    fixed,
    mat,
    image,
    xb,
    ufl,
    fext,
    pe,
    pbuf,
    wtype,
    wip,
    wfp,
    wdata,
    woff,
    wlen,
    wslot,
    wnslot,
    wpp,
    wht,
    whr,
    whn,
    scratch,
    fpar,
    ipar,
    wcount,
    wfn,
    bad,
    red,
    wred,
    store,
):
    """Gather, walls, body forces, damping and integration of particles ``i0 <= i < i1``.

    The chunk's sums go to ``red[0:NRU]`` and its wall forces to ``wred[wall]`` (see
    :func:`particle_update`); ``wcount[i]``, ``wfn[i]``: number of wall contacts of
    particle ``i`` and the sum of their ``|F_n|``. With ``store``, every particle's share
    of the energy sums goes to ``pe[i]`` (``PE_*`` columns), for the open-system ledger.
    """
    nw = wtype.shape[0]
    nt = pbuf.shape[0]
    dt = fpar[0]
    gx, gy, gz = fpar[1], fpar[2], fpar[3]
    am = fpar[4]
    al = fpar[5]
    half_skin2 = (0.5 * fpar[6]) ** 2
    rho_f = fpar[13]
    mu_f = fpar[14]
    olim = fpar[15]
    fluid = ipar[4] != 0
    external = ipar[14] != 0
    c1 = 1.0 - 0.5 * am * dt
    c2 = 1.0 / (1.0 + 0.5 * am * dt)
    hdt = 0.5 * dt
    # history rows i * nsl + slot of the 2-D wall-history arrays
    nsl = wht.shape[0] // x.shape[0] if x.shape[0] > 0 else 0
    for c in range(NRU):
        red[c] = 0.0
    for wi in range(nw):
        wred[wi, 0] = 0.0
        wred[wi, 1] = 0.0
        wred[wi, 2] = 0.0
    kt_sum = 0.0
    kr_sum = 0.0
    pg_sum = 0.0
    pg_next = 0.0
    kpos = 0.0
    e_n = 0.0
    e_t = 0.0
    d_dash = 0.0
    d_fric = 0.0
    bc = 0.0
    bm = 0.0
    bl = 0.0
    bf = 0.0
    ac = 0.0
    a_m = 0.0
    a_l = 0.0
    af = 0.0
    bx = 0.0
    ax_ = 0.0
    nfar = 0
    nbad = 0
    nbc = np.uint64(NBUF)
    # unsigned particle index (no wraparound test per array access); ``ib`` is the signed
    # first wall-history row of the particle
    for i in range(np.uint64(i0), np.uint64(i1)):
        ib = np.int64(i) * nsl
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        cnt = 0
        sfn = 0.0
        ewn = 0.0  # elastic energy of this particle's wall contacts
        ewt = 0.0
        # gather this particle's contact forces from the per-thread buffers, and clear them
        for t in range(np.uint64(nt)):
            fx += pbuf[t, i, 0]
            fy += pbuf[t, i, 1]
            fz += pbuf[t, i, 2]
            tx += pbuf[t, i, 3]
            ty += pbuf[t, i, 4]
            tz += pbuf[t, i, 5]
            for c in range(nbc):
                pbuf[t, i, c] = 0.0
        if fixed[i]:
            if nw > 0:
                wcount[i] = 0
                wfn[i] = 0.0
            if store:
                for c in range(NPE):
                    pe[i, c] = 0.0
            continue
        code = OK
        ri = rad[i]
        mi = mass[i]
        ii = inertia[i]
        # walls and obstacles
        for wi in range(nw):
            so = wslot[wi]
            ns = wnslot[wi]
            nc = wall_contacts(
                wtype[wi],
                wip[wi],
                wfp[wi],
                wdata[woff[wi] : woff[wi] + wlen[wi]],
                x[i, 0],
                x[i, 1],
                x[i, 2],
                ri,
                scratch[i],
            )
            used = 0  # bit mask of the slots used this step
            for c in range(nc):
                nx = scratch[i, c, 0]
                ny = scratch[i, c, 1]
                nz = scratch[i, c, 2]
                delta = scratch[i, c, 3]
                # the history slot of this contact: the same slot for a single-contact
                # wall, else the stored normal closest to this one
                s = so
                if ns > 1:
                    best = 0.7
                    s = -1
                    for q in range(ns):
                        if (used >> q) & 1:
                            continue
                        hq = ib + so + q
                        dot = whn[hq, 0] * nx + whn[hq, 1] * ny + whn[hq, 2] * nz
                        if dot > best:
                            best = dot
                            s = so + q
                    if s < 0:
                        for q in range(ns):
                            if (used >> q) & 1:
                                continue
                            hq = ib + so + q
                            if whn[hq, 0] == 0.0 and whn[hq, 1] == 0.0 and whn[hq, 2] == 0.0:
                                s = so + q
                                break
                    if s < 0:
                        for q in range(ns):
                            if not (used >> q) & 1:
                                s = so + q
                                break
                        for a in range(3):
                            wht[ib + s, a] = 0.0
                            whr[ib + s, a] = 0.0
                used |= 1 << (s - so)
                row = ib + s
                whn[row, 0] = nx
                whn[row, 1] = ny
                whn[row, 2] = nz
                # contact point velocity v_i + ω_i × (−R_i n)
                vx = v[i, 0] - ri * (w[i, 1] * nz - w[i, 2] * ny)
                vy = v[i, 1] - ri * (w[i, 2] * nx - w[i, 0] * nz)
                vz = v[i, 2] - ri * (w[i, 0] * ny - w[i, 1] * nx)
                hx, hy, hz = rotate_spring(wht[row, 0], wht[row, 1], wht[row, 2], nx, ny, nz)
                mt = mat[i]
                cfx, cfy, cfz, cx, cy, cz, fn, afn, kt, en, et, dd, df, hx, hy, hz = contact_law(
                    wpp[mt, wi, 0],
                    wpp[mt, wi, 1],
                    wpp[mt, wi, 2],
                    wpp[mt, wi, 5],
                    wpp[mt, wi, 9],
                    wpp[mt, wi, 10],
                    wpp[mt, wi, 11],
                    wpp[mt, wi, 12],
                    wpp[mt, wi, 13],
                    delta,
                    nx,
                    ny,
                    nz,
                    vx,
                    vy,
                    vz,
                    ri,
                    math.sqrt(mi),
                    hx,
                    hy,
                    hz,
                    dt,
                )
                wht[row, 0] = hx
                wht[row, 1] = hy
                wht[row, 2] = hz
                mx = 0.0
                my = 0.0
                mz = 0.0
                if wpp[mt, wi, 6] > 0.0:
                    mx, my, mz, er, ddr, dfr, ax, ay, az = rolling_law(
                        whr[row, 0],
                        whr[row, 1],
                        whr[row, 2],
                        nx,
                        ny,
                        nz,
                        w[i, 0],
                        w[i, 1],
                        w[i, 2],
                        kt,
                        ri,
                        ii + mi * ri * ri,
                        afn,
                        wpp[mt, wi, 6],
                        wpp[mt, wi, 7],
                        wpp[mt, wi, 8],
                        dt,
                    )
                    whr[row, 0] = ax
                    whr[row, 1] = ay
                    whr[row, 2] = az
                    et += er
                    dd += ddr
                    df += dfr
                fx += cfx
                fy += cfy
                fz += cfz
                tx += -ri * cx + mx
                ty += -ri * cy + my
                tz += -ri * cz + mz
                wred[wi, 0] += cfx
                wred[wi, 1] += cfy
                wred[wi, 2] += cfz
                e_n += en
                e_t += et
                ewn += en
                ewt += et
                d_dash += dd
                d_fric += df
                cnt += 1
                sfn += abs(fn)
                if delta > olim * ri:
                    code = OVERLAP
            for q in range(ns):
                if not (used >> q) & 1:
                    for a in range(3):
                        wht[ib + so + q, a] = 0.0
                        whr[ib + so + q, a] = 0.0
                        whn[ib + so + q, a] = 0.0
        if nw > 0:
            wcount[i] = cnt
            wfn[i] = sfn
        cfx, cfy, cfz, ctx, cty, ctz = fx, fy, fz, tx, ty, tz  # contact forces only
        # body forces
        mg = mi
        if fluid:
            mg = mi - rho_f * vol[i]
        fx += mg * gx
        fy += mg * gy
        fz += mg * gz
        dfx = 0.0
        dfy = 0.0
        dfz = 0.0
        if fluid and mu_f > 0.0:
            ux = ufl[i, 0] - v[i, 0]
            uy = ufl[i, 1] - v[i, 1]
            uz = ufl[i, 2] - v[i, 2]
            um = math.sqrt(ux * ux + uy * uy + uz * uz)
            re = rho_f * um * 2.0 * ri / mu_f
            if re < 1000.0:
                corr = 1.0 + 0.15 * re**0.687
            else:
                corr = 0.44 * re / 24.0
            cd = 3.0 * math.pi * mu_f * 2.0 * ri * corr
            dfx = cd * ux
            dfy = cd * uy
            dfz = cd * uz
            fx += dfx
            fy += dfy
            fz += dfz
        if external:
            fx += fext[i, 0]
            fy += fext[i, 1]
            fz += fext[i, 2]
        lfx = 0.0
        lfy = 0.0
        lfz = 0.0
        ltx = 0.0
        lty = 0.0
        ltz = 0.0
        if al > 0.0:
            lfx = -al * abs(fx) * np.sign(v[i, 0])
            lfy = -al * abs(fy) * np.sign(v[i, 1])
            lfz = -al * abs(fz) * np.sign(v[i, 2])
            ltx = -al * abs(tx) * np.sign(w[i, 0])
            lty = -al * abs(ty) * np.sign(w[i, 1])
            ltz = -al * abs(tz) * np.sign(w[i, 2])
            fx += lfx
            fy += lfy
            fz += lfz
            tx += ltx
            ty += lty
            tz += ltz
        # central differences with mass-proportional damping
        vx0, vy0, vz0 = v[i, 0], v[i, 1], v[i, 2]
        wx0, wy0, wz0 = w[i, 0], w[i, 1], w[i, 2]
        dtm = dt / mi
        dti = dt / ii
        vx1 = (vx0 * c1 + fx * dtm) * c2
        vy1 = (vy0 * c1 + fy * dtm) * c2
        vz1 = (vz0 * c1 + fz * dtm) * c2
        wx1 = (wx0 * c1 + tx * dti) * c2
        wy1 = (wy0 * c1 + ty * dti) * c2
        wz1 = (wz0 * c1 + tz * dti) * c2
        v[i, 0] = vx1
        v[i, 1] = vy1
        v[i, 2] = vz1
        w[i, 0] = wx1
        w[i, 1] = wy1
        w[i, 2] = wz1
        kt_sum += 0.5 * mi * (vx0 * vx1 + vy0 * vy1 + vz0 * vz1)
        kr_sum += 0.5 * ii * (wx0 * wx1 + wy0 * wy1 + wz0 * wz1)
        kpos += 0.5 * mi * (vx1 * vx1 + vy1 * vy1 + vz1 * vz1) + 0.5 * ii * (
            wx1 * wx1 + wy1 * wy1 + wz1 * wz1
        )
        # gravitational energy of the wrapped positions (the part of the periodic images is
        # added by advance: it changes only when positions are wrapped, at rebuilds)
        ux_ = x[i, 0]
        uy_ = x[i, 1]
        uz_ = x[i, 2]
        pg_sum -= mg * (gx * ux_ + gy * uy_ + gz * uz_)
        # the two halves of the trapezoidal works ½ (F_{n−1} + F_n)·v_{n−½} dt (this step's
        # force on the old half-step velocity) and ½ (F_n + F_{n+1})·v_{n+½} dt (on the new)
        bc += hdt * (cfx * vx0 + cfy * vy0 + cfz * vz0 + ctx * wx0 + cty * wy0 + ctz * wz0)
        ac += hdt * (cfx * vx1 + cfy * vy1 + cfz * vz1 + ctx * wx1 + cty * wy1 + ctz * wz1)
        if am != 0.0:
            # mass damping force −α m v_n and torque −α I ω_n, at the mid-step velocities
            fmx = -am * mi * 0.5 * (vx0 + vx1)
            fmy = -am * mi * 0.5 * (vy0 + vy1)
            fmz = -am * mi * 0.5 * (vz0 + vz1)
            tmx = -am * ii * 0.5 * (wx0 + wx1)
            tmy = -am * ii * 0.5 * (wy0 + wy1)
            tmz = -am * ii * 0.5 * (wz0 + wz1)
            bm += hdt * (fmx * vx0 + fmy * vy0 + fmz * vz0 + tmx * wx0 + tmy * wy0 + tmz * wz0)
            a_m += hdt * (fmx * vx1 + fmy * vy1 + fmz * vz1 + tmx * wx1 + tmy * wy1 + tmz * wz1)
        if al > 0.0:
            bl += hdt * (lfx * vx0 + lfy * vy0 + lfz * vz0 + ltx * wx0 + lty * wy0 + ltz * wz0)
            a_l += hdt * (lfx * vx1 + lfy * vy1 + lfz * vz1 + ltx * wx1 + lty * wy1 + ltz * wz1)
        if fluid:
            bf += hdt * (dfx * vx0 + dfy * vy0 + dfz * vz0)
            af += hdt * (dfx * vx1 + dfy * vy1 + dfz * vz1)
        if external:
            bx += hdt * (fext[i, 0] * vx0 + fext[i, 1] * vy0 + fext[i, 2] * vz0)
            ax_ += hdt * (fext[i, 0] * vx1 + fext[i, 1] * vy1 + fext[i, 2] * vz1)
        if store:
            _store_shares(
                pe[i],
                mi,
                ii,
                mg,
                x[i],
                image[i],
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
                fext[i],
                ewn,
                ewt,
                fpar,
                ipar,
            )
        x[i, 0] += vx1 * dt
        x[i, 1] += vy1 * dt
        x[i, 2] += vz1 * dt
        pg_next -= mg * (gx * (ux_ + vx1 * dt) + gy * (uy_ + vy1 * dt) + gz * (uz_ + vz1 * dt))
        ddx = x[i, 0] - xb[i, 0]
        ddy = x[i, 1] - xb[i, 1]
        ddz = x[i, 2] - xb[i, 2]
        if ddx * ddx + ddy * ddy + ddz * ddz > half_skin2:
            nfar += 1
        # a NaN or infinity anywhere makes the sum non-finite
        if not math.isfinite(x[i, 0] + x[i, 1] + x[i, 2] + vx1 + vy1 + vz1 + wx1 + wy1 + wz1):
            code = NONFINITE
        if code != OK:
            bad[i] = code
            nbad += 1
    red[R_KT] = kt_sum
    red[R_KR] = kr_sum
    red[R_PG] = pg_sum
    red[R_KPOS] = kpos
    red[R_EN] = e_n
    red[R_ET] = e_t
    red[R_DD] = d_dash
    red[R_DF] = d_fric
    red[R_BC] = bc
    red[R_BM] = bm
    red[R_BL] = bl
    red[R_BF] = bf
    red[R_AC] = ac
    red[R_AM] = a_m
    red[R_AL] = a_l
    red[R_AF] = af
    red[R_BX] = bx
    red[R_AX] = ax_
    red[R_PGNEXT] = pg_next
    red[R_FAR] = nfar
    red[R_BAD] = nbad


@njit(cache=True, parallel=True, error_model="numpy")
def particle_update(
    x,
    v,
    w,
    rad,
    mass,
    inertia,
    vol,
    fixed,
    mat,
    image,
    xb,
    ufl,
    fext,
    pe,
    pbuf,
    wtype,
    wip,
    wfp,
    wdata,
    woff,
    wlen,
    wslot,
    wnslot,
    wpp,
    wht,
    whr,
    whn,
    scratch,
    fpar,
    ipar,
    wcount,
    wfn,
    bad,
    red,
    wred,
    store,
):
    """Gather, walls, body forces, damping and integration of every particle (parallel).

    Chunk ``c``'s sums in ``red[c]``: kinetic (shadow) translational and rotational
    energy, gravitational energy, kinetic energy at the new half step, elastic normal and
    tangential energy, dashpot and friction work of the wall contacts, the first and second
    halves of the trapezoidal works of the contact, mass-damping, local-damping and fluid
    forces, the gravitational energy at the new positions, and the counts of particles
    beyond half the skin and in a bad state (``R_*`` indices). ``wred[c, wall]``: the force
    of the wall on the chunk's particles.
    """
    n = x.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        i0 = np.int64(c) * CHUNK
        _update_rows(
            i0,
            min(np.int64(n), i0 + CHUNK),
            x,
            v,
            w,
            rad,
            mass,
            inertia,
            vol,
            fixed,
            mat,
            image,
            xb,
            ufl,
            fext,
            pe,
            pbuf,
            wtype,
            wip,
            wfp,
            wdata,
            woff,
            wlen,
            wslot,
            wnslot,
            wpp,
            wht,
            whr,
            whn,
            scratch,
            fpar,
            ipar,
            wcount,
            wfn,
            bad,
            red[c],
            wred[c],
            store,
        )


@njit(cache=True, error_model="numpy")
def advance(
    nsteps,
    x,
    v,
    w,
    rad,
    mass,
    inertia,
    vol,
    density,
    fixed,
    mat,
    image,
    xb,
    ufl,
    fext,
    pe,
    order,
    ptr,
    nbr,
    psh,
    ht,
    hr,
    pst,
    pp,
    wtype,
    wip,
    wfp,
    wdata,
    woff,
    wlen,
    wslot,
    wnslot,
    wpp,
    wht,
    whr,
    whn,
    scratch,
    fpar,
    ipar,
    ebuf,
    wimp,
    winst,
    wpeak,
    wcount,
    wfn,
    bad,
    status,
    renum,
):
    """Run ``nsteps`` steps (see the module docstring).

    ``ipar``: 0–2 periodic flags, 3 dim, 4 fluid on, 5 rebuild flag (in/out),
    6 rebuild count (out), 7 step count (out), 8 use the parallel kernels,
    9 ``ebuf`` holds the second halves of the last step's works, 10 number of threads
    (per-thread force buffers), 11 renumber the particles in cell order at rebuilds,
    12 renumbering count (kept by the caller), 13 steps of the caller's chunk already
    taken before this call (the time stamp of the energies is ``fpar[19] + (ipar[13] +
    it) dt``), 14 add the external forces ``fext``.
    ``fpar``: 0 dt, 1–3 gravity, 4 mass damping
    α, 5 local damping, 6 skin, 7–9 box origin, 10–12 box lengths, 13 fluid density,
    14 fluid viscosity, 15 overlap limit (fraction of the radius), 16 energy growth limit,
    17 reference energy, 18 reference gravitational energy, 19 start time, 20 kinetic
    energy of the particles moving with the fluid.
    ``order[i]``: the particle id of row ``i``. ``renum``: the new row of every old row
    when the caller renumbered the particles since the last list was built (empty: none).

    ``wimp``, ``winst``: impulse (cumulative) and force of the particles on every wall at
    the last step; ``wpeak[wall, c]``: the largest force magnitude on the wall since
    column ``c`` was last reset by the caller.

    On a blow-up ``status`` gets ``(code, step, particle, other particle)`` and the run
    stops after that step. When spatial sorting finds the particles out of cell order at a
    rebuild, the call returns before that step with ``status[0] = RENUMBER`` and the cell
    order ``perm``: the caller permutes every per-particle array
    (:class:`runout.dem.state.ParticleState`) and calls again for the remaining steps with
    ``renum``. Returns the (possibly rebuilt) neighbour-list arrays, the requested
    renumbering and the cell grid of the last list built in the call,
    ``(ptr, nbr, psh, ht, hr, pst, perm, (box, nc, cell_start, cell_particles))``
    (``perm`` empty when none; the grid's arrays empty when no list was built).
    """
    n = x.shape[0]
    nw = wtype.shape[0]
    periodic = np.zeros(3, dtype=np.bool_)
    for a in range(3):
        periodic[a] = ipar[a] != 0
    lo = fpar[7:10].copy()
    length = fpar[10:13].copy()
    dt = fpar[0]
    skin = fpar[6]
    olim = fpar[15]
    status[0] = OK
    noperm = np.zeros(0, dtype=np.int64)
    # the cell grid of the last list built in this call (empty: none built)
    grid = (np.zeros((0, 3)), np.zeros(0, dtype=np.int64), noperm, noperm)
    par = ipar[8] != 0
    sort = ipar[11] != 0
    # per-thread force buffers (force, torque, contact count, Σ|F_n|), cleared by the gather
    pbuf = np.zeros((max(ipar[10], 1) if par else 1, n, NBUF))
    # periodic image shifts of the pairs (codes of scan_pairs)
    shtab = np.zeros((27, 3))
    for c in range(27):
        k = (c // 9 - 1, (c // 3) % 3 - 1, c % 3 - 1)
        for a in range(3):
            if periodic[a]:
                shtab[c, a] = -k[a] * length[a]
    nch = (n + CHUNK - 1) // CHUNK if par else (n + SCHUNK - 1) // SCHUNK
    redp = np.zeros((nch, NRP))
    redu = np.zeros((nch, NRU))
    wred = np.zeros((nch, nw, 3))
    tot = np.zeros(NRU)
    im = np.empty(n)
    ia = np.empty(n)
    _inverse_masses(mass, inertia, rad, fixed, im, ia)
    pg_img = _image_energy(mass, vol, fixed, image, fpar, ipar)
    for i in range(n):
        bad[i] = 0
    # flags read from an array: plain bool values (a literal True/False would make Numba
    # compile the kernels a second time for the literal type)
    flags = np.zeros(1, dtype=np.bool_)
    for a in range(pp.shape[0]):
        for b in range(pp.shape[1]):
            if pp[a, b, 6] > 0.0:
                flags[0] = True
    rolling = flags[0]
    for it in range(nsteps):
        store = it == nsteps - 1  # per-particle energy shares at the last step
        if ipar[5] != 0:
            nptr, nnbr, npsh, nht, nhr, npst, perm, ngrid = _rebuild(
                x,
                rad,
                fixed,
                image,
                xb,
                ptr,
                nbr,
                ht,
                hr,
                renum,
                lo,
                length,
                periodic,
                skin,
                sort,
                par,
            )
            if perm.shape[0] > 0:
                # renumbering needed: the caller permutes the particles and calls again
                status[0] = RENUMBER
                status[1] = ipar[7]
                status[2] = -1
                status[3] = -1
                return ptr, nbr, psh, ht, hr, pst, perm, grid
            ptr, nbr, psh, ht, hr, pst = nptr, nnbr, npsh, nht, nhr, npst
            grid = ngrid
            renum = noperm  # used up: later lists start from this one
            pg_img = _image_energy(mass, vol, fixed, image, fpar, ipar)
            ipar[5] = 0
            ipar[6] += 1
        if par:
            pair_forces(
                x,
                v,
                w,
                rad,
                im,
                ia,
                mat,
                ptr,
                nbr,
                psh,
                shtab,
                ht,
                hr,
                pbuf,
                pst,
                pp,
                dt,
                olim,
                rolling,
                redp,
            )
            particle_update(
                x,
                v,
                w,
                rad,
                mass,
                inertia,
                vol,
                fixed,
                mat,
                image,
                xb,
                ufl,
                fext,
                pe,
                pbuf,
                wtype,
                wip,
                wfp,
                wdata,
                woff,
                wlen,
                wslot,
                wnslot,
                wpp,
                wht,
                whr,
                whn,
                scratch,
                fpar,
                ipar,
                wcount,
                wfn,
                bad,
                redu,
                wred,
                store,
            )
        elif n > 0:
            # serial: rows of the half list and particle updates fused chunk by chunk —
            # particle i's force is complete once rows <= i are done (later rows only hold
            # pairs of higher particles), and it is not read again in this step, so it is
            # integrated while its data are still in the cache
            for ch in range(nch):
                c0 = np.int64(ch) * SCHUNK
                c1 = min(np.int64(n), c0 + SCHUNK)
                _pair_rows(
                    c0,
                    c1,
                    x,
                    v,
                    w,
                    rad,
                    im,
                    ia,
                    mat,
                    ptr,
                    nbr,
                    psh,
                    shtab,
                    ht,
                    hr,
                    pbuf[0],
                    pst,
                    pp,
                    dt,
                    olim,
                    rolling,
                    redp[ch],
                )
                _update_rows(
                    c0,
                    c1,
                    x,
                    v,
                    w,
                    rad,
                    mass,
                    inertia,
                    vol,
                    fixed,
                    mat,
                    image,
                    xb,
                    ufl,
                    fext,
                    pe,
                    pbuf,
                    wtype,
                    wip,
                    wfp,
                    wdata,
                    woff,
                    wlen,
                    wslot,
                    wnslot,
                    wpp,
                    wht,
                    whr,
                    whn,
                    scratch,
                    fpar,
                    ipar,
                    wcount,
                    wfn,
                    bad,
                    redu[ch],
                    wred[ch],
                    store,
                )
        # the chunks' sums, in chunk order (deterministic)
        e_n = 0.0
        e_t = 0.0
        d_dash = 0.0
        d_fric = 0.0
        nover = 0.0
        for c in range(NRU):
            tot[c] = 0.0
        for ch in range(nch):
            e_n += redp[ch, 0]
            e_t += redp[ch, 1]
            d_dash += redp[ch, 2]
            d_fric += redp[ch, 3]
            nover += redp[ch, 4]
            for c in range(NRU):
                tot[c] += redu[ch, c]
        en_w = tot[R_EN]
        et_w = tot[R_ET]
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
        # blow-up checks
        if tot[R_BAD] > 0 or nover > 0:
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
            return ptr, nbr, psh, ht, hr, pst, noperm, grid
        # energy available: initial kinetic + elastic, gravity released up to x_{n+1}
        pg_next = tot[R_PGNEXT] + pg_img
        avail = (
            fpar[17]
            + max(0.0, fpar[18] - pg_next)
            + abs(ebuf[E_WFLUID])
            + abs(ebuf[E_WEXT])
            + fpar[20]
        )
        if ebuf[E_POS] > fpar[16] * avail + 1e-300 and fpar[16] > 0.0:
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
            return ptr, nbr, psh, ht, hr, pst, noperm, grid
        if tot[R_FAR] > 0:
            ipar[5] = 1
        ipar[9] = 1
    return ptr, nbr, psh, ht, hr, pst, noperm, grid
