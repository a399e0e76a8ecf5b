"""Approximate Riemann solver of the bed-normal shallow system (kept apart from time stepping).

At a face the two reconstructed states are given as the *pressure depth*
``W = cos²θ · V`` (``V`` is the volume per unit map area, ``W = h cosθ`` with ``h``
the bed-normal thickness), the velocity normal to the face ``u`` and the
tangential velocity ``v`` (map-projected components), and each side its cell's
``c2 = cos²θ`` so that ``V = W / c2`` (see :mod:`runout.depthavg.component` for the
equations). The system in the face normal direction is

    ∂t V + ∂n (V u) = 0,      ∂t (V u) + ∂n (V u² + g W² / 2) = sources,

with wave speeds ``u ± a``, ``a = sqrt(g c2 W)``.

The flux is HLL with Toro's two-rarefaction wave-speed estimates (and the exact
dry-front speeds ``u ± 2a`` next to a dry state), which keeps the depth
non-negative under the CFL condition and resolves wet/dry fronts without
special cases. The tangential momentum is upwinded with the mass flux.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def hll_flux(WL, uL, vL, WR, uR, vR, c2L, c2R, g):
    """Numerical flux across a face.

    Parameters
    ----------
    WL, WR : float
        Pressure depths ``W >= 0`` (m) left and right of the face.
    uL, uR : float
        Velocities normal to the face (m/s), positive from left to right.
    vL, vR : float
        Tangential velocities (m/s).
    c2L, c2R : float
        ``cos²θ`` of the two cells, so that ``V = W / c2`` on each side. The advected
        volume and the wave speed of a side are its own cell's: across a change of
        slope the upwind mass flux is then exactly ``V u`` of the upwind cell (with one
        face value a steep cell next to a flatter one would pass on only
        ``c2_steep / c2_flat`` of its outflow, and its material, held back while it
        accelerates, would gain energy on the spot). The numerical diffusion of mass
        takes the larger of the two, ``(WR − WL) / max(c2L, c2R)``, so that equal face
        depths (a lake at rest, whatever the slopes of its cells) exchange nothing.
    g : float
        Gravity (m/s²).
    Returns
    -------
    mass, momentum_normal, momentum_tangential : float
        Fluxes per unit face width (m²/s and m³/s²).
    """
    # Branch-free (every case computed, the right one selected), so that the face
    # loops vectorise; the selected values are those of the case-by-case formulas.
    dry_left = WL <= 0.0
    dry_right = WR <= 0.0
    aL = math.sqrt(g * c2L * (0.0 if dry_left else WL))
    aR = math.sqrt(g * c2R * (0.0 if dry_right else WR))
    a_star = max(0.0, 0.5 * (aL + aR) + 0.25 * (uL - uR))
    u_star = 0.5 * (uL + uR) + aL - aR
    sL_wet = min(uL - aL, u_star - a_star)
    sR_wet = max(uR + aR, u_star + a_star)
    # next to a dry state the exact dry-front speed
    sL = (uR - 2.0 * aR) if dry_left else ((uL - aL) if dry_right else sL_wet)
    sR = (uR + aR) if dry_left else ((uL + 2.0 * aL) if dry_right else sR_wet)
    rL = 1.0 / c2L
    rR = 1.0 / c2R
    mL = WL * rL * uL
    mR = WR * rR * uR
    pL = mL * uL + 0.5 * g * WL * WL
    pR = mR * uR + 0.5 * g * WR * WR
    inv = 1.0 / (sR - sL)  # used only where sL < 0 < sR
    mass_star = (sR * mL - sL * mR + sL * sR * ((WR - WL) * min(rL, rR))) * inv
    mom_star = (sR * pL - sL * pR + sL * sR * (mR - mL)) * inv
    mass = mL if sL >= 0.0 else (mR if sR <= 0.0 else mass_star)
    mom = pL if sL >= 0.0 else (pR if sR <= 0.0 else mom_star)
    tang = mass * (vL if mass > 0.0 else vR)
    both_dry = dry_left and dry_right
    return (0.0 if both_dry else mass), (0.0 if both_dry else mom), (0.0 if both_dry else tang)


@njit(cache=True, error_model="numpy")
def wall_flux(W, u, c2, g, wall_on_right):
    """Flux through a reflecting wall next to a cell of pressure depth ``W``.

    The wall is the mirror state (same depth, opposite normal velocity); the mass
    flux is exactly zero and the momentum flux is the HLL pressure of the mirror
    Riemann problem.
    """
    if W <= 0.0:
        return 0.0, 0.0, 0.0
    if wall_on_right:
        _, mom, _ = hll_flux(W, u, 0.0, W, -u, 0.0, c2, c2, g)
    else:
        _, mom, _ = hll_flux(W, -u, 0.0, W, u, 0.0, c2, c2, g)
    return 0.0, mom, 0.0
