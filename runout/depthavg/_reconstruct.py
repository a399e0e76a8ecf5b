"""Face reconstruction of the cell states (first and second order).

Every cell offers each of its faces a pressure depth ``W_f``, an *effective face bed*
``z_eff`` for the half-cell source term ``½ g (W_f + W_c)(z_eff − z_c)``, and the
normal and tangential velocities. Two reconstructions are blended by the cell's
Froude number:

* **hydrostatic** (Audusse et al. 2004): the face bed is the higher of the two
  cells' beds ``z* = max(z_L, z_R)`` (of their limited linear beds at second order),
  ``W_f = max(0, η_f − z*)``, ``z_eff = min(z*, η_f)`` with the surface ``η = z + W``.
  The half-cell source then equals Audusse's pressure correction, so a lake at rest
  is kept exactly, shorelines included, and a dry cell never shows water at a face.
* **bed-parallel**: the face bed is the continuous bed ``z_f = (z_L + z_R)/2``,
  ``W_f = W_c``, ``z_eff = z_f``: exact for a layer sliding parallel to its bed, which
  the hydrostatic form resolves badly when the layer is thinner than the bed step
  between cells (Delestre et al. 2012) — the usual case of debris flows on steep
  terrain.

The weight of the hydrostatic form ``β`` follows the shape of the surface across the
cell: 1 where the surface is level (``|Δη| ≤ |Δz|/4``: a lake, a pond behind a dam),
0 where it runs parallel to the bed (``|Δη| ≥ 3|Δz|/4``: a layer flowing down a slope),
linear between, and 1 on a flat bed where both forms agree. It is further scaled
down from Froude number 0.25 to 0 at 0.75, because the hydrostatic form misplaces
momentum at the thin margins of a moving layer. The dead band below Fr = 0.25 keeps
round-off motion in a lake from switching the form and feeding the bed-parallel
form's (small) imbalance at rest back into the velocity.
Second order adds
slopes limited by a generalised minmod (θ ≤ 2, so depths stay non-negative); a dry
neighbour above the cell's surface counts as level with it for the surface slope, so
a shoreline at rest stays at rest.
"""

from __future__ import annotations

import math

from numba import njit

CORE = 0
OPEN = 1
LOOPED = 3
CLOSED = 4

LEVEL_RATIO = 0.25
"""Surface-to-bed slope ratio below which a cell is reconstructed hydrostatically only."""
PARALLEL_RATIO = 0.75
"""Surface-to-bed slope ratio above which a cell is reconstructed bed-parallel only."""
FROUDE_SLOW = 0.25
"""Below this Froude number the surface shape alone sets the weight."""
FROUDE_FAST = 0.75
"""Above this Froude number a cell is reconstructed bed-parallel only."""


@njit(cache=True)
def minmod3(a, b, theta):
    """Generalised minmod limiter of the one-sided differences ``a`` and ``b``."""
    if a * b <= 0.0:
        return 0.0
    c = 0.5 * (a + b)
    if a > 0.0:
        return min(theta * a, c, theta * b)
    return max(theta * a, c, theta * b)


@njit(cache=True)
def cell_velocity(V, P, cth, thr):
    """Velocity ``P/V`` of a cell, zero for films thinner than ``thr`` (bed-normal)."""
    if V * cth < thr or V <= 0.0:
        return 0.0
    return P / V


@njit(cache=True)
def _limited(q, qm, qp, theta):
    return minmod3(q - qm, qp - q, theta)


@njit(cache=True)
def bed_at_face(zc, sc, zm, sm, zp, sp, side):
    """Bed of a cell at its face on ``side`` (±1): linear, minmod-limited.

    ``zc, sc`` are the cell's bed and status, ``zm, sm`` and ``zp, sp`` those of its
    neighbours behind and ahead along the face direction. The bed is static, so it is
    reconstructed linearly at both orders: on a plane both cells then meet at the same
    face bed and the hydrostatic form feels the full slope however thin the layer (no
    Delestre et al. 2012 defect in wet areas).
    """
    if sc == OPEN:
        return zc
    if sm == CLOSED:
        zm = zc
    if sp == CLOSED:
        zp = zc
    return zc + 0.5 * side * _limited(zc, zm, zp, 1.0)


@njit(cache=True)
def reconstruct(
    Vc, Pnc, Ptc, zc, c2c, cthc, sc,
    Vm, Pnm, Ptm, zm, c2m, cthm, sm,
    Vp, Pnp, Ptp, zp, c2p, cthp, sp,
    zf, zs, side, order, g, thr, theta,
):  # fmt: skip
    """Face values of a cell on its face in direction ``side`` (±1) along an axis.

    The cell's volume ``V``, momenta ``Pn`` (normal to the face) and ``Pt``
    (tangential), bed ``z``, pressure factor ``c2``, ``cosθ`` and status come with
    suffix ``c``; those of its neighbours behind and ahead along the axis with ``m``
    and ``p``. ``zf`` is the continuous bed at the face, ``zs`` the hydrostatic face
    bed (the higher of the two cells' beds at the face). All arguments are scalars,
    so that the compiler inlines the function into the face loops without reference
    counting of arrays.

    Returns
    -------
    W_f, z_eff, u_n, u_t : float
    """
    Wc = c2c * Vc
    if Wc <= 0.0:
        return 0.0, zf, 0.0, 0.0
    un = cell_velocity(Vc, Pnc, cthc, thr)
    ut = cell_velocity(Vc, Ptc, cthc, thr)
    eta = zc + Wc
    # neighbours along the face direction (mirrored at walls; a dry neighbour above the
    # surface counts as level with it)
    if sc == OPEN:
        zm, zp, Wm, Wp, etam, etap = zc, zc, Wc, Wc, eta, eta
    else:
        if sm == CLOSED:
            zm, Wm, etam = zc, Wc, eta
        else:
            Wm = c2m * Vm
            etam = zm + Wm if Wm > 0.0 else min(zm, eta)
        if sp == CLOSED:
            zp, Wp, etap = zc, Wc, eta
        else:
            Wp = c2p * Vp
            etap = zp + Wp if Wp > 0.0 else min(zp, eta)
    # weight of the hydrostatic form: 1 for a level surface of slow material, 0 for a
    # surface parallel to the bed or for a fast flow
    bed_rise = abs(zp - zm)
    if bed_rise > 0.0:
        ratio = abs(etap - etam) / bed_rise
        beta = (PARALLEL_RATIO - ratio) / (PARALLEL_RATIO - LEVEL_RATIO)
        beta = min(1.0, max(0.0, beta))
        if beta > 0.0 and (un != 0.0 or ut != 0.0):
            froude = math.sqrt((un * un + ut * ut) / (g * c2c * Wc))
            slow = (FROUDE_FAST - froude) / (FROUDE_FAST - FROUDE_SLOW)
            beta *= min(1.0, max(0.0, slow))
    else:
        beta = 1.0
    Wd = Wc
    if order == 2 and sc != OPEN:
        if sm == CLOSED:
            unm, utm = -un, ut
        else:
            unm = cell_velocity(Vm, Pnm, cthm, thr)
            utm = cell_velocity(Vm, Ptm, cthm, thr)
        if sp == CLOSED:
            unp, utp = -un, ut
        else:
            unp = cell_velocity(Vp, Pnp, cthp, thr)
            utp = cell_velocity(Vp, Ptp, cthp, thr)
        half = 0.5 * side
        Wd = Wc + half * _limited(Wc, Wm, Wp, theta)
        eta = eta + half * _limited(eta, etam, etap, theta)
        if Vc * cthc >= thr:
            un = un + half * _limited(un, unm, unp, theta)
            ut = ut + half * _limited(ut, utm, utp, theta)
    z_hydro = min(zs, eta)
    W_hydro = eta - z_hydro
    Wf = beta * W_hydro + (1.0 - beta) * Wd
    z_eff = beta * z_hydro + (1.0 - beta) * zf
    return Wf, z_eff, un, ut
