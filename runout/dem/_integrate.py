"""The particle update: gather, walls, body forces, damping and integration of a chunk.

:func:`_update_rows` runs particles ``i0 <= i < i1``: each *gathers* its pair forces from
the per-thread buffers (and clears them), adds its wall and obstacle contacts (history slot
matching, contact and rolling laws), gravity and buoyancy, the fluid drag, the external
forces and local damping, and takes the central-difference step with mass-proportional
damping (see :mod:`runout.dem.engine`); the chunk's energy sums, wall forces and blow-up
counts go to its rows of the reduction arrays. The serial path of
:func:`runout.dem.engine.advance` calls it chunk by chunk, the parallel one through
:func:`runout.dem.engine.particle_update`. (The wall contacts stay in this kernel: as a
function of their own, called per particle, they cost a third of its time.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from runout.dem._layout import (
    F_ELIM,
    NBUF,
    NONFINITE,
    NPE,
    NRU,
    NWA,
    OK,
    OVERLAP,
    PE_AC,
    PE_AF,
    PE_AL,
    PE_AM,
    PE_AX,
    PE_BC,
    PE_BF,
    PE_BL,
    PE_BM,
    PE_BX,
    PE_EWN,
    PE_EWT,
    PE_KR,
    PE_KT,
    PE_PG,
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
    R_EI,
    R_EN,
    R_EREF,
    R_ESTEPS,
    R_ET,
    R_EW,
    R_EWALL,
    R_FAR,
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
from runout.dem._reductions import _energy_shares
from runout.dem.contacts import contact_law, rolling_law, rotate_spring
from runout.dem.walls import wall_contacts


@njit(cache=True, error_model="numpy")
def _update_rows(i0, i1, state, pbuf, walls, fpar, ipar, wcount, wfn, bad, red, wred, store):
    """Gather, walls, body forces, damping and integration of particles ``i0 <= i < i1``.

    The chunk's sums go to ``red[0:NRU]`` and its wall forces to ``wred[wall]`` (see
    :func:`particle_update`); ``wcount[i]``, ``wfn[i]``: number of wall contacts of
    particle ``i`` and the sum of their ``|F_n|``. With ``store``, every particle's share
    of the energy sums goes to ``pe[i]`` (``PE_*`` columns), for the open-system ledger.
    ``state``, ``walls``: the particle and the wall arrays
    (:func:`runout.dem.engine.advance`).

    The wall contacts get the per-contact checks of the pairs
    (:func:`runout.dem._pairs._pair_rows`), with the particle's mass as ``m*``: the step
    check, and the energy audit in ``wha[row]`` (``PS_*`` columns), whose last interval,
    when the contact has opened, is ``½ F_{n−1} v_n dt`` with the normal of its last step
    (the wall gives no overlap once apart). The chunk's first offenders and largest ratios
    go to ``red[R_NSTEP:]``; ``fpar[F_ELIM]`` is the energy limit (0: no stop).
    """
    x, v, w, rad, mass, inertia, vol, _density, fixed, mat, image, xb, ufl, fext, pe, _order = state
    wtype, wip, wfp, wdata, woff, wlen, wslot, wnslot, wpp, wht, whr, whn, wha, scratch = walls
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
    elim = fpar[F_ELIM]
    dt2 = dt * dt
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
    nstep = 0
    s_i = -1
    s_w = -1
    s_q = 0.0
    nen = 0
    e_i = -1
    e_w = -1
    e_work = 0.0
    e_ref = 0.0
    e_steps = 0.0
    worst = -np.inf
    qmax = 0.0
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
                        for a in range(NWA):
                            wha[ib + s, a] = 0.0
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
                cfx, cfy, cfz, cx, cy, cz, fn, afn, kt, en, et, dd, df, hx, hy, hz, kst = (
                    contact_law(
                        wpp[mt, wi, 0],
                        wpp[mt, wi, 1],
                        wpp[mt, wi, 2],
                        wpp[mt, wi, 5],
                        wpp[mt, wi, 9],
                        wpp[mt, wi, 10],
                        wpp[mt, wi, 11],
                        wpp[mt, wi, 12],
                        wpp[mt, wi, 13],
                        wpp[mt, wi, 14],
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
                )
                # the per-contact checks (as for the pairs, m* = m_i)
                qs = dt2 * kst / mi
                if qs > qmax:
                    qmax = qs
                if qs > 1.0:
                    if nstep == 0:
                        s_i = np.int64(i)
                        s_w = wi
                        s_q = qs
                    nstep += 1
                if wha[row, 4] > 0.0:
                    wk = wha[row, 2] + 0.5 * (wha[row, 1] + fn) * (wha[row, 0] - delta)
                    er = max(wha[row, 3], en)
                    nsteps_c = wha[row, 4] + 1.0
                else:
                    vn = vx * nx + vy * ny + vz * nz
                    wk = 0.5 * fn * vn * dt
                    er = max(0.5 * mi * vn * vn, en)
                    dp = delta + vn * dt
                    if dp > 0.0:
                        dp = min(dp / delta, 1.0)
                        wk -= en * dp * dp
                    nsteps_c = 1.0
                wha[row, 0] = delta
                wha[row, 1] = fn
                wha[row, 2] = wk
                wha[row, 3] = er
                wha[row, 4] = nsteps_c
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
                    hq = ib + so + q
                    if wha[hq, 4] > 0.0:
                        # the contact opened in this step: the last interval of its work,
                        # with the normal of its last step
                        vn = v[i, 0] * whn[hq, 0] + v[i, 1] * whn[hq, 1] + v[i, 2] * whn[hq, 2]
                        wk = wha[hq, 2] + 0.5 * wha[hq, 1] * vn * dt
                        er = max(wha[hq, 3], 0.25 * mi * vn * vn)  # half the outgoing
                        ratio = wk / er
                        if ratio > worst and er < np.inf:
                            worst = ratio
                        if elim > 0.0 and wk > elim * er:
                            if nen == 0:
                                e_i = np.int64(i)
                                e_w = wi
                                e_work = wk
                                e_ref = er
                                e_steps = wha[hq, 4]
                            nen += 1
                        for a in range(NWA):
                            wha[hq, a] = 0.0
                    for a in range(3):
                        wht[hq, a] = 0.0
                        whr[hq, a] = 0.0
                        whn[hq, a] = 0.0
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
            # gravitational energy before the drift, periodic images included
            pgi = -mg * (gx * ux_ + gy * uy_ + gz * uz_)
            for a in range(3):
                if ipar[a] != 0:
                    pgi -= mg * fpar[1 + a] * image[i, a] * fpar[10 + a]
            sh = _energy_shares(
                mi,
                ii,
                pgi,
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
                fext[i, 0],
                fext[i, 1],
                fext[i, 2],
                ewn,
                ewt,
                dt,
                am,
            )
            pe[i, PE_KT] = sh[0]
            pe[i, PE_KR] = sh[1]
            pe[i, PE_PG] = sh[2]
            pe[i, PE_EWN] = sh[3]
            pe[i, PE_EWT] = sh[4]
            pe[i, PE_BC] = sh[5]
            pe[i, PE_BM] = sh[6]
            pe[i, PE_BL] = sh[7]
            pe[i, PE_BF] = sh[8]
            pe[i, PE_BX] = sh[9]
            pe[i, PE_AC] = sh[10]
            pe[i, PE_AM] = sh[11]
            pe[i, PE_AL] = sh[12]
            pe[i, PE_AF] = sh[13]
            pe[i, PE_AX] = sh[14]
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
    red[R_NSTEP] = nstep
    red[R_SI] = s_i
    red[R_SW] = s_w
    red[R_SQ] = s_q
    red[R_NEN] = nen
    red[R_EI] = e_i
    red[R_EWALL] = e_w
    red[R_EW] = e_work
    red[R_EREF] = e_ref
    red[R_ESTEPS] = e_steps
    red[R_WORST] = worst
    red[R_QMAX] = qmax
