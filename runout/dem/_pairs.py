"""Pair contact forces: every pair of the half Verlet list once, into per-thread buffers.

:func:`pair_forces` runs the rows ``i`` of the half list in parallel chunks; the serial
path of :func:`runout.dem.engine.advance` calls :func:`_pair_rows` chunk by chunk, fused
with the particle update. A pair's force and torques are added to ``i`` and ``j`` in the
buffer of the thread that computes it (no two threads write the same memory).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from runout.dem._layout import (
    CHUNK,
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
)
from runout.dem.contacts import FASTMATH, contact_law, rolling_law, rotate_spring_dx

__all__ = ["pair_forces"]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _pair_rows(i0, i1, state, im, ia, pairs, shtab, fb, pp, dt, olim, elim, rolling, red):
    """Forces of the pairs of rows ``i0 <= i < i1`` of the half list.

    Sums into the force buffer ``fb[i]`` (force, torque) and the chunk's totals
    ``red[0:5]``; ``pst[k] = (overlap, normal force)`` of pair ``k`` and its energy
    audit ``pau[k] = (W, E_ref, steps)`` (``PS_*``, ``PA_*`` columns). The branch vector
    of pair ``k`` is ``x_i − x_j + shtab[psh[k]]`` (its periodic image, fixed between
    rebuilds:
    :func:`runout.dem.neighbours.scan_pairs`). ``state``, ``pairs``: the particle and the
    pair arrays (:func:`runout.dem.engine.advance`).

    Per-contact checks (the chunk's first offender of each in ``red[P_*]``):

    * step: a contact is past its own critical step when ``q = dt² kst / m* > 1``
      (``kst`` from :func:`runout.dem.contacts.contact_law`, :mod:`runout.dem._critical`;
      ``q = (dt/dt_c)²``);
    * energy audit: the work of the normal force on the particles over the contact's life,
      ``W = Σ ½ (F_{n−1} + F_n)(δ_{n−1} − δ_n)`` (the trapezoid on the change of the
      overlap, which for a head-on contact is the relative displacement along the normal
      ``v_n dt``: the contact's exact share of the change of the leapfrog's half-step
      kinetic energy; on the overlap, the elastic part telescopes exactly and a grazing
      contact, whose normal turns within a step, is not mistaken for an active one),
      from the interval before its first step (``F = 0`` and the overlap ``δ_p`` of the
      positions a step before, ``x − v dt``) to the interval in which it opened
      (``F_n = 0``, ``δ_n = R_i + R_j − r < 0``). A passive contact does no positive net
      work; when it opens with ``W > elim · E_ref`` it created energy. ``E_ref`` is the
      largest of the incoming ``½ m* v_n²``, the largest elastic energy of the contact
      and half the outgoing ``½ m* v_n²`` at the opening. (The last term: a contact
      kicked open within a step by another contact, as in dense flows, releases its
      spring over the whole, larger, separation of that step, an exit error of
      ``½ F_n |δ_{n+1}|`` that is small beside the motion it was kicked with but not
      beside the little it stored. Halved, it never weakens the check of a binary
      impact: it exceeds ``E_in`` only when ``K_out > 2 E_in``, i.e. ``W > E_in``, and
      then ``W > ¼ K_out`` holds.) A
      contact found already overlapping at its first step (``δ_p > 0``: particles added
      or started in contact) is credited with the
      elastic energy it held then, ``E_n (δ_p/δ)²`` (exact for the linear law), which it
      may give back. ``elim = 0`` disables the audit's stop (the largest ratio is still kept).
    """
    x, v, w, rad, mat = state[0], state[1], state[2], state[3], state[9]  # KERNEL_FIELDS
    ptr, nbr, psh, ht, hr, pst, pau = pairs
    e_n = 0.0
    e_t = 0.0
    d_dash = 0.0
    d_fric = 0.0
    nbad = 0
    dt2 = dt * dt
    nstep = 0
    s_i = -1
    s_j = -1
    s_q = 0.0
    nen = 0
    e_i = -1
    e_j = -1
    e_w = 0.0
    e_ref = 0.0
    e_steps = 0.0
    worst = -np.inf
    qmax = 0.0
    # unsigned indices throughout: Numba then omits the negative-index wraparound test of
    # every array access (a fifth of the kernel's time)
    one = np.uint64(1)
    for i in range(np.uint64(i0), np.uint64(i1)):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        vi0 = v[i, 0]
        vi1 = v[i, 1]
        vi2 = v[i, 2]
        wi0 = w[i, 0]
        wi1 = w[i, 1]
        wi2 = w[i, 2]
        ri = rad[i]
        imi = im[i]
        iai = ia[i]
        mi_ = np.uint64(mat[i])
        sfx = 0.0
        sfy = 0.0
        sfz = 0.0
        stx = 0.0
        sty = 0.0
        stz = 0.0
        for k in range(np.uint64(ptr[i]), np.uint64(ptr[i + one])):
            j = np.uint64(nbr[k])
            c = np.uint64(psh[k])
            dx = xi0 - x[j, 0]
            dy = xi1 - x[j, 1]
            dz = xi2 - x[j, 2]
            if c != np.uint64(13):  # a periodic image (rare: the branch is cheaper than the add)
                dx += shtab[c, 0]
                dy += shtab[c, 1]
                dz += shtab[c, 2]
            rj = rad[j]
            rs = ri + rj
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rs * rs:
                d0 = pst[k, 0]
                if d0 > 0.0:
                    # the contact opened in this step: the last interval of its work
                    r = math.sqrt(r2)
                    wk = pau[k, 0] + 0.5 * pst[k, 1] * (d0 - (rs - r))
                    vn = ((vi0 - v[j, 0]) * dx + (vi1 - v[j, 1]) * dy + (vi2 - v[j, 2]) * dz) / r
                    # at the opening, half the normal kinetic energy the pair leaves with
                    er = max(pau[k, 1], 0.25 * vn * vn / (imi + im[j]))
                    ratio = wk / er
                    if ratio > worst and er < np.inf:  # (inf: voided by a move by hand)
                        worst = ratio
                    if elim > 0.0 and wk > elim * er:
                        if nen == 0:
                            e_i = np.int64(i)
                            e_j = np.int64(j)
                            e_w = wk
                            e_ref = er
                            e_steps = pau[k, 2]
                        nen += 1
                    # its history is cleared (an open pair's, cleared when it opened or
                    # made so by the list build, is zero already: not written again)
                    pst[k, 0] = 0.0
                    pst[k, 1] = 0.0
                    pau[k, 0] = 0.0
                    pau[k, 1] = 0.0
                    pau[k, 2] = 0.0
                    ht[k, 0] = 0.0
                    ht[k, 1] = 0.0
                    ht[k, 2] = 0.0
                    if rolling:
                        hr[k, 0] = 0.0
                        hr[k, 1] = 0.0
                        hr[k, 2] = 0.0
                continue
            # the square root and the two divisions below are independent of each other
            q = 1.0 / r2
            r = math.sqrt(r2)
            inv = r * q
            # the tangential spring, rotated with the contact (needs no unit normal)
            hx, hy, hz = rotate_spring_dx(ht[k, 0], ht[k, 1], ht[k, 2], dx, dy, dz, r2, q)
            nx = dx * inv
            ny = dy * inv
            nz = dz * inv
            delta = rs - r
            # m* = 1/(1/m_i + 1/m_j) and R* = R_i R_j/(R_i + R_j) with one division
            # (1/m = 0 for a fixed particle)
            si = imi + im[j]
            dinv = 1.0 / (rs * si)
            meff = rs * dinv
            rstar = ri * rj * si * dinv
            sm = math.sqrt(meff)
            # relative velocity of the contact points: (v_i − v_j) − (R_i ω_i + R_j ω_j) × n
            sx = ri * wi0 + rj * w[j, 0]
            sy = ri * wi1 + rj * w[j, 1]
            sz = ri * wi2 + rj * w[j, 2]
            vx = vi0 - v[j, 0] - (sy * nz - sz * ny)
            vy = vi1 - v[j, 1] - (sz * nx - sx * nz)
            vz = vi2 - v[j, 2] - (sx * ny - sy * nx)
            mj_ = np.uint64(mat[j])
            fx, fy, fz, cx, cy, cz, fn, afn, kt, en, et, dd, df, hx, hy, hz, kst = contact_law(
                pp[mi_, mj_, 0],
                pp[mi_, mj_, 1],
                pp[mi_, mj_, 2],
                pp[mi_, mj_, 5],
                pp[mi_, mj_, 9],
                pp[mi_, mj_, 10],
                pp[mi_, mj_, 11],
                pp[mi_, mj_, 12],
                pp[mi_, mj_, 13],
                pp[mi_, mj_, 14],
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
            )
            ht[k, 0] = hx
            ht[k, 1] = hy
            ht[k, 2] = hz
            mx = 0.0
            my = 0.0
            mz = 0.0
            if rolling and pp[mi_, mj_, 6] > 0.0:
                mx, my, mz, er, ddr, dfr, ax, ay, az = rolling_law(
                    hr[k, 0],
                    hr[k, 1],
                    hr[k, 2],
                    nx,
                    ny,
                    nz,
                    wi0 - w[j, 0],
                    wi1 - w[j, 1],
                    wi2 - w[j, 2],
                    kt,
                    rstar,
                    1.0 / (iai + ia[j]),
                    afn,
                    pp[mi_, mj_, 6],
                    pp[mi_, mj_, 7],
                    pp[mi_, mj_, 8],
                    dt,
                )
                hr[k, 0] = ax
                hr[k, 1] = ay
                hr[k, 2] = az
                et += er
                dd += ddr
                df += dfr
            # accumulate: i in registers, j into this thread's buffer
            sfx += fx
            sfy += fy
            sfz += fz
            stx += mx - ri * cx
            sty += my - ri * cy
            stz += mz - ri * cz
            fb[j, 0] -= fx
            fb[j, 1] -= fy
            fb[j, 2] -= fz
            fb[j, 3] -= rj * cx + mx
            fb[j, 4] -= rj * cy + my
            fb[j, 5] -= rj * cz + mz
            # the per-contact checks: the step, (dt/dt_c)² = dt² kst/m*, and the energy audit
            q = dt2 * kst * si
            if q > qmax:
                qmax = q
            if q > 1.0:
                if nstep == 0:
                    s_i = np.int64(i)
                    s_j = np.int64(j)
                    s_q = q
                nstep += 1
            d0 = pst[k, 0]
            if d0 > 0.0:
                wk = pau[k, 0] + 0.5 * (pst[k, 1] + fn) * (d0 - delta)
                er = max(pau[k, 1], en)
                ns = pau[k, 2] + 1.0
            else:
                # its first step: the interval before it, from the overlap a step before
                # (the positions then are x − v dt: exact, also when the normal turns
                # within the step as in a grazing contact)
                vn = vx * nx + vy * ny + vz * nz
                ex = dx - (vi0 - v[j, 0]) * dt
                ey = dy - (vi1 - v[j, 1]) * dt
                ez = dz - (vi2 - v[j, 2]) * dt
                dp = rs - math.sqrt(ex * ex + ey * ey + ez * ez)
                wk = 0.5 * fn * (dp - delta)
                er = max(0.5 * meff * vn * vn, en)
                if dp > 0.0:
                    # found in contact (added, or at the first step): the elastic energy it
                    # held then (½ k δ² for the linear law) was stored before
                    dp = min(dp / delta, 1.0)
                    wk -= en * dp * dp
                ns = 1.0
            pst[k, 0] = delta
            pst[k, 1] = fn
            pau[k, 0] = wk
            pau[k, 1] = er
            pau[k, 2] = ns
            e_n += en
            e_t += et
            d_dash += dd
            d_fric += df
            if delta > olim * min(ri, rj):
                nbad += 1
        fb[i, 0] += sfx
        fb[i, 1] += sfy
        fb[i, 2] += sfz
        fb[i, 3] += stx
        fb[i, 4] += sty
        fb[i, 5] += stz
    red[0] = e_n
    red[1] = e_t
    red[2] = d_dash
    red[3] = d_fric
    red[4] = nbad
    red[P_NSTEP] = nstep
    red[P_SI] = s_i
    red[P_SJ] = s_j
    red[P_SQ] = s_q
    red[P_NEN] = nen
    red[P_EI] = e_i
    red[P_EJ] = e_j
    red[P_EW] = e_w
    red[P_EREF] = e_ref
    red[P_ESTEPS] = e_steps
    red[P_WORST] = worst
    red[P_QMAX] = qmax


@njit(cache=True, parallel=True, error_model="numpy")
def pair_forces(state, im, ia, pairs, shtab, pbuf, pp, dt, olim, elim, rolling, red):
    """Forces of all listed pairs, accumulated into the per-thread buffers ``pbuf[t, i]``.

    Parallel over chunks of ``CHUNK`` rows. ``pst[k]``: overlap and normal force of pair
    ``k`` (0 for open pairs, whose history is cleared); ``shtab[psh[k]]``: its periodic
    image shift. Chunk ``c``'s sums go to ``red[c, 0:5]``: elastic
    normal and tangential energy, dashpot and friction work, and the number of overlaps
    above ``olim`` times the smaller radius; its per-contact checks to ``red[c, P_*]``
    (:func:`_pair_rows`, ``elim`` the contact energy limit). ``im``, ``ia``: inverse mass
    and inverse rolling inertia ``1/(I + m R²)`` of every particle, 0 for fixed ones.
    """
    n = state[0].shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        i0 = np.int64(c) * CHUNK
        i1 = min(np.int64(n), i0 + CHUNK)
        _pair_rows(
            i0,
            i1,
            state,
            im,
            ia,
            pairs,
            shtab,
            pbuf[numba.get_thread_id()],
            pp,
            dt,
            olim,
            elim,
            rolling,
            red[c],
        )
