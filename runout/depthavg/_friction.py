"""Basal resistance integrated implicitly: it can stop a cell but never reverses it.

The momentum ``P`` (map-projected, per unit map area and density) is first updated by
the fluxes and the bed slope, giving ``P*``; then the basal shear stress ``τ_b(h, |w|)``
of the rheology is integrated over the step along the direction ``e = P*/|P*|``.
``h`` is the bed-normal thickness and ``|w|`` the speed along the bed. Per unit map
area the horizontal friction force is ``τ_b / (cosθ · L)`` opposing the motion, with
``L = |w| / |u_map| = sqrt(1 + (∇z · e)²)``.

Along ``e`` the momentum ``p`` obeys ``dp/dt = a − s0 − R(p)``: ``a`` is the driving
rate of the explicit update, ``s0 = τ_b(h, 0)/(ρ cosθ L)`` the static part (yield
stress, Coulomb friction), acting only while the cell moves, and
``R(p) = (τ_b(h, |w(p)|) − τ_b(h, 0))/(ρ cosθ L)`` the rate-dependent part. It is
integrated with the two-stage, second-order, L-stable SDIRK method (γ = 1 − 1/√2),
each stage a monotone scalar equation ``q + γ dt R(q) = B`` solved by the Illinois
method on ``[0, B]``; a stage with ``B <= 0`` has come to rest. Hence steady states
are exact, stiff friction (thin viscous layers) stays stable without oscillation,
transients are second order in time, and a cell that was at rest stays at rest
unless the drive exceeds the static resistance.
"""

from __future__ import annotations

import math

from numba import njit

from runout.constants import GRAVITY
from runout.rheology.kernels import FRICTIONLESS, VOELLMY, basal_resistance

GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
MAX_ITERATIONS = 60
RELATIVE_TOLERANCE = 1e-13


@njit(cache=True, error_model="numpy")
def _stage(target, c, V, h, L, normal, tau0, weight, kind, params):
    """Solve ``q + c·R(q) = target`` for ``q`` in ``[0, target]`` (``target > 0``).

    Voellmy's ``R`` is quadratic in ``q`` and solved in closed form; the other models by
    the Illinois method.
    """
    if kind == VOELLMY:  # R(q) = ρ g (q L / V)² / ξ · weight
        a = c * weight * params[0] * GRAVITY * (L / V) ** 2 / params[2]
        return 2.0 * target / (1.0 + math.sqrt(1.0 + 4.0 * a * target))
    lo, glo = 0.0, -target
    hi = target
    ghi = c * weight * (basal_resistance(kind, params, h, hi / V * L, normal) - tau0)
    if ghi <= 0.0:  # no rate-dependent resistance
        return target
    side = 0
    q = target
    for _ in range(MAX_ITERATIONS):
        if math.isinf(ghi):
            q = 0.5 * (lo + hi)
        else:
            q = (lo * ghi - hi * glo) / (ghi - glo)
        gq = q + c * weight * (basal_resistance(kind, params, h, q / V * L, normal) - tau0) - target
        if abs(gq) <= RELATIVE_TOLERANCE * target or hi - lo <= RELATIVE_TOLERANCE * hi:
            break
        if gq > 0.0:
            hi, ghi = q, gq
            if side == 1:
                glo *= 0.5
            side = 1
        else:
            lo, glo = q, gq
            if side == -1:
                ghi *= 0.5
            side = -1
    return q


@njit(cache=True, error_model="numpy")
def apply_friction(V, Px0, Py0, Px, Py, cth, normal, gx, gy, dt, kind, params):
    """Momentum after basal resistance over ``dt``.

    Parameters
    ----------
    V : float
        Volume per unit map area (m) after the flux update (> 0).
    Px0, Py0 : float
        Momentum at the start of the step (m²/s).
    Px, Py : float
        Momentum after the explicit flux and bed-slope update (m²/s).
    cth : float
        Cosine of the bed slope.
    normal : float
        Bed-normal stress over ``ρ g h`` (``cosθ`` on a plane; with the centripetal
        part on curved beds). Where it is not positive the material is airborne: no
        basal resistance at all.
    gx, gy : float
        Bed gradient components.
    dt : float
        Time step (s).
    kind, params
        Numba form of the rheology.

    Returns
    -------
    Px, Py : float
        The new momentum; exactly zero when the cell is brought to (or stays at) rest.
    """
    if kind == FRICTIONLESS or normal <= 0.0:
        return Px, Py
    p = math.sqrt(Px * Px + Py * Py)
    if p == 0.0:
        return 0.0, 0.0
    ex = Px / p
    ey = Py / p
    h = V * cth
    slope_along = gx * ex + gy * ey
    L = math.sqrt(1.0 + slope_along * slope_along)
    weight = 1.0 / (params[0] * cth * L)
    tau0 = basal_resistance(kind, params, h, 0.0, normal)
    p0 = Px0 * ex + Py0 * ey
    drive = (p - p0) / dt - weight * tau0
    b1 = p0 + GAMMA * dt * drive
    if b1 <= 0.0:
        p1 = 0.0
    else:
        p1 = _stage(b1, GAMMA * dt, V, h, L, normal, tau0, weight, kind, params)
    k1 = (p1 - p0) / (GAMMA * dt)
    b2 = p0 + dt * (1.0 - GAMMA) * k1 + GAMMA * dt * drive
    if b2 <= 0.0:
        return 0.0, 0.0
    p2 = _stage(b2, GAMMA * dt, V, h, L, normal, tau0, weight, kind, params)
    return p2 * ex, p2 * ey
