"""Wall and obstacle contacts of one particle: contact forces, rolling and history slots.

:func:`particle_walls` runs the contacts of one particle with every wall
(:func:`runout.dem.walls.wall_contacts`), matches each contact to its history slot (the
same slot for a single-contact wall, else the stored normal closest to the contact's),
applies the contact and rolling laws and adds the forces to the particle's sums, the
chunk's wall forces and energy sums, in the order the particle update needs them.
"""

from __future__ import annotations

import math

from numba import njit

from runout.dem._layout import OK, OVERLAP
from runout.dem.contacts import contact_law, rolling_law, rotate_spring
from runout.dem.walls import wall_contacts

__all__ = ["particle_walls"]


@njit(cache=True, error_model="numpy")
def particle_walls(
    i,
    ib,
    x,
    v,
    w,
    ri,
    mi,
    ii,
    mat,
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
    dt,
    olim,
    wred,
    fx,
    fy,
    fz,
    tx,
    ty,
    tz,
    e_n,
    e_t,
    d_dash,
    d_fric,
):
    """The wall contacts of particle ``i`` (first wall-history row ``ib``), added on.

    ``fx … tz``: the particle's force and torque so far, ``e_n … d_fric``: the chunk's
    elastic energies and dashpot and friction work so far, all returned with this
    particle's wall contacts added (in the same order as the contacts are found);
    ``wred[wall]`` gets the contact forces. Also returns the elastic energies ``ewn``,
    ``ewt`` of this particle's wall contacts, their number, the sum of their ``|F_n|``
    and ``OVERLAP`` when one is deeper than ``olim`` times the radius (else ``OK``).
    """
    nw = wtype.shape[0]
    cnt = 0
    sfn = 0.0
    ewn = 0.0
    ewt = 0.0
    code = OK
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
    return fx, fy, fz, tx, ty, tz, e_n, e_t, d_dash, d_fric, ewn, ewt, cnt, sfn, code
