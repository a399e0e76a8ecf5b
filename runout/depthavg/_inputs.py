"""Material entering a run during the time loop: inflow hydrographs and entrainment."""

from __future__ import annotations

import math

from numba import njit

from runout.depthavg._accumulators import ACC_ENERGY_IN, ACC_INFLOW
from runout.depthavg._measures import bed_speed
from runout.depthavg._reconstruct import CORE


@njit(cache=True)
def inflow_rate(state, c2, inflow, g, dx, dy):
    """CFL rate of the inflow nodes (they may lie outside the measured cells)."""
    V, PX, PY = state
    nj, ni = inflow[0], inflow[1]
    lam = 0.0
    for m in range(nj.size):
        v = V[nj[m], ni[m]]
        if v > 0.0:
            cc = c2[nj[m], ni[m]]
            a = math.sqrt(g * cc * cc * v)
            lam = max(
                lam, (abs(PX[nj[m], ni[m]]) / v + a) / dx + (abs(PY[nj[m], ni[m]]) / v + a) / dy
            )
    return lam


# -- sources ---------------------------------------------------------------------------
@njit(cache=True)
def hydrograph_volume(times, q, n, t0, t1):
    """Exact ∫ Q dt over ``[t0, t1]`` of a piecewise-linear hydrograph (zero outside)."""
    total = 0.0
    for k in range(n - 1):
        a = max(t0, times[k])
        b = min(t1, times[k + 1])
        if b <= a:
            continue
        span = times[k + 1] - times[k]
        qa = q[k] + (q[k + 1] - q[k]) * (a - times[k]) / span
        qb = q[k] + (q[k + 1] - q[k]) * (b - times[k]) / span
        total += 0.5 * (qa + qb) * (b - a)
    return total


@njit(cache=True)
def add_inflows(V, z, c2, inflow, t0, t1, cell_area, zmin, acc):
    """Add the volume of each hydrograph over ``[t0, t1]`` evenly to its nodes."""
    nj, ni, offsets, times, q, lengths = inflow
    for k in range(lengths.size):
        vol = hydrograph_volume(times[k], q[k], lengths[k], t0, t1)
        if vol <= 0.0:
            continue
        count = offsets[k + 1] - offsets[k]
        dv = vol / (count * cell_area)
        for m in range(offsets[k], offsets[k + 1]):
            V[nj[m], ni[m]] += dv
            # potential energy the added volume brings: height above zmin plus the
            # pressure head of the column it joins (generously, the full depth)
            head = z[nj[m], ni[m]] - zmin + c2[nj[m], ni[m]] * V[nj[m], ni[m]]
            acc[ACC_ENERGY_IN] += 2.0 * dv * cell_area * head
        acc[ACC_INFLOW] += vol


@njit(cache=True)
def entrain(state, z, erodible, c2, cth, gx, gy, st, lo, hi, dt, coefficient, thr, zmin):
    """McDougall & Hungr (2005) growth ``dh/dt = E_s h |w|`` limited by the erodible layer.

    The eroded bed-normal thickness ``dh`` joins the flow at rest (volume per map
    area ``dh / cosθ``) and lowers the bed by the same vertical amount. Returns the
    entrained volume per unit map area summed over cells, and that volume times its
    height above ``zmin``.
    """
    V, PX, PY = state
    total = 0.0
    energy = 0.0
    for j in range(V.shape[0]):
        for i in range(lo[j], hi[j]):
            if st[j, i] != CORE or erodible[j, i] <= 0.0:
                continue
            h = V[j, i] * cth[j, i]
            if h < thr:
                continue
            w = bed_speed(V[j, i], PX[j, i], PY[j, i], gx[j, i], gy[j, i])
            dh = min(erodible[j, i], coefficient * h * w * dt)
            if dh <= 0.0:
                continue
            dv = dh / cth[j, i]
            V[j, i] += dv
            z[j, i] -= dv
            erodible[j, i] -= dh
            total += dv
            energy += 2.0 * dv * (z[j, i] - zmin + c2[j, i] * V[j, i])
    return total, energy
