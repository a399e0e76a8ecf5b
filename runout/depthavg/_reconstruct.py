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
linear between, and 1 on a flat bed where both forms agree. Films thinner than the
wet threshold count as dry there: they have no surface of their own. The weight is
further scaled down from Froude number 0.25 to 0 at 0.75, because the hydrostatic form
misplaces momentum at the thin margins of a moving layer. The dead band below
Fr = 0.25 keeps round-off motion in a lake from switching the form and feeding the
bed-parallel form's (small) imbalance at rest back into the velocity. Motion along an
axis towards a wall or a wet neighbour at rest is not a moving margin but held up, and
keeps the weight of its surface's shape: scaled by its speed, a cell sliding on a
flank against a deposit would present itself to the deposit as a layer parallel to
the flank, which the deposit's deeper face pushes back, so that no mass crosses while
the cell keeps sliding (a steady state of the scheme with a speed but no transport).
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


@njit(cache=True, forceinline=True, error_model="numpy")
def minmod3(a, b, theta):
    """Generalised minmod limiter of the one-sided differences ``a`` and ``b``.

    Branch-free (both signs computed, one selected), so that the loops over a row
    vectorise.
    """
    c = 0.5 * (a + b)
    up = min(theta * a, c, theta * b)
    down = max(theta * a, c, theta * b)
    limited = up if a > 0.0 else down
    return 0.0 if a * b <= 0.0 else limited


@njit(cache=True, forceinline=True, error_model="numpy")
def cell_velocity(V, P, cth, thr):
    """Velocity ``P/V`` of a cell, zero for films thinner than ``thr`` (bed-normal).

    Branch-free (the quotient is computed and discarded for films and dry cells).
    """
    film = V * cth < thr or V <= 0.0
    u = P / V
    return 0.0 if film else u


@njit(cache=True, error_model="numpy")
def _limited(q, qm, qp, theta):
    return minmod3(q - qm, qp - q, theta)


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, forceinline=True, error_model="numpy")
def _neighbour_surface(Wn, zn, sn, zc, Wc, eta):
    """Bed, depth and surface of a neighbour as the cell sees them (branch-free).

    A closed neighbour mirrors the cell; a dry neighbour above the cell's surface
    counts as level with it.
    """
    closed = sn == CLOSED
    surface = (zn + Wn) if Wn > 0.0 else min(zn, eta)
    return (zc if closed else zn), (Wc if closed else Wn), (eta if closed else surface)


@njit(cache=True, forceinline=True, error_model="numpy")
def hydrostatic_weight(
    Vc, zc, c2c, sc, speed2, ua, Vm, zm, c2m, cthm, sm, rest_m, Vp, zp, c2p, cthp, sp, rest_p,
    g, thr,
):  # fmt: skip
    """Weight ``β`` of the hydrostatic form of a cell along one axis.

    ``Vc, zc, c2c, sc`` are the cell's volume, bed, ``cos²θ`` and status, ``speed2``
    the square of its velocity (map axes), ``ua`` its velocity along the axis, and
    ``m``/``p`` the neighbours behind and ahead along the axis (volume, bed,
    ``cos²θ``, ``cosθ``, status, whether at rest); a neighbour thinner than ``thr``
    (bed-normal) counts as dry. 1 for a level surface of slow material, 0 for a
    surface parallel to the bed or a fast flow (see the module docstring); moving
    towards a closed neighbour or a wet one at rest, the cell keeps the weight of its
    surface's shape. A closed neighbour mirrors the cell; next to a dry neighbour
    above the cell's surface the ratio is the other side's alone. Branch-free, so
    that the loop over a row vectorises.
    """
    Wc = c2c * Vc
    eta = zc + Wc
    # a dry neighbour above the surface (a shoreline, or the upper edge of a layer on a
    # slope): the ratio is taken on the other side alone, so that a film on a slope
    # below a dry cell stays bed-parallel (with the two-sided ratio it would be counted
    # half level and feel a spurious push down the slope) while a lake's shoreline
    # stays level
    # (a film thinner than the wet threshold counts as dry: it has no surface of its
    # own, and a pond or deposit below the films a flow leaves on the slope above it
    # must see a shoreline there, not a surface running down the slope)
    dry_m = Vm * cthm < thr
    dry_p = Vp * cthp < thr
    above_m = dry_m and zm >= eta and sm != CLOSED
    above_p = dry_p and zp >= eta and sp != CLOSED
    zm, _, etam = _neighbour_surface(0.0 if dry_m else c2m * Vm, zm, sm, zc, Wc, eta)
    zp, _, etap = _neighbour_surface(0.0 if dry_p else c2p * Vp, zp, sp, zc, Wc, eta)
    bed_rise = abs(zp - zm)
    # (the dry side's surface is the cell's own, so only the bed rise changes)
    den = abs(zp - zc) if (above_m and not above_p and zp != zc) else bed_rise
    den = abs(zc - zm) if (above_p and not above_m and zm != zc) else den
    ratio = abs(etap - etam) / den
    beta = (PARALLEL_RATIO - ratio) / (PARALLEL_RATIO - LEVEL_RATIO)
    beta = min(1.0, max(0.0, beta))
    froude = math.sqrt(speed2 / (g * c2c * Wc))
    slow = (FROUDE_FAST - froude) / (FROUDE_FAST - FROUDE_SLOW)
    moving = beta * min(1.0, max(0.0, slow))
    # (motion against a wall or a deposit at rest is held up, not a moving margin: it
    # keeps the weight of its surface's shape)
    blocked_p = ua > 0.0 and (sp == CLOSED or (rest_p and not dry_p))
    blocked_m = ua < 0.0 and (sm == CLOSED or (rest_m and not dry_m))
    blocked = blocked_p or blocked_m
    beta = moving if (beta > 0.0 and speed2 != 0.0 and not blocked) else beta
    level = Wc <= 0.0 or sc == OPEN or bed_rise <= 0.0
    return 1.0 if level else beta


@njit(cache=True, forceinline=True, error_model="numpy")
def cell_slopes(C, M, P, thr, theta):
    """Limited differences of a cell along one axis (second order).

    ``C`` is the cell, ``M`` and ``P`` its neighbours behind and ahead along the axis,
    each the tuple (volume, bed, ``cos²θ``, ``cosθ``, status, velocity normal and
    tangential to the faces, hydrostatic weight). Returns the limited differences of the
    pressure depth (``cosθ`` times that of the bed-normal thickness), the surface and the
    two velocities (these two zero for films). A
    cell's slopes along an axis serve both of its faces on that axis, so they are
    computed once per cell. Branch-free, so that the loops over a row vectorise: a
    closed neighbour mirrors the cell (its velocity normal to the faces reversed), and
    a dry neighbour above the cell's surface counts as level with it.
    """
    Vc, zc, c2c, cthc, sc, un, ut, _ = C
    Vm, zm, c2m, cthm, sm, unm, utm, _ = M
    Vp, zp, c2p, cthp, sp, unp, utp, _ = P
    Wc = c2c * Vc
    eta = zc + Wc
    _, _, etam = _neighbour_surface(c2m * Vm, zm, sm, zc, Wc, eta)
    _, _, etap = _neighbour_surface(c2p * Vp, zp, sp, zc, Wc, eta)
    closed_m = sm == CLOSED
    closed_p = sp == CLOSED
    unm = -un if closed_m else unm
    utm = ut if closed_m else utm
    unp = -un if closed_p else unp
    utp = ut if closed_p else utp
    # the bed-parallel slope of the pressure depth from the bed-normal thickness, which a
    # layer carries unchanged across a change of slope (W = h cosθ is not: its jump at a
    # break would cut the outflow of the cell above it)
    hc = cthc * Vc
    hm = hc if closed_m else cthm * Vm
    hp = hc if closed_p else cthp * Vp
    dW = cthc * minmod3(hc - hm, hp - hc, theta)
    de = minmod3(eta - etam, etap - eta, theta)
    dun = minmod3(un - unm, unp - un, theta)
    dut = minmod3(ut - utm, utp - ut, theta)
    flat = Wc <= 0.0 or sc == OPEN
    film = flat or Vc * cthc < thr
    return (
        0.0 if flat else dW,
        0.0 if flat else de,
        0.0 if film else dun,
        0.0 if film else dut,
    )


@njit(cache=True, inline="always", error_model="numpy")
def face_state(Vc, zc, c2c, unc, utc, beta, slopes, zf, zs, side):
    """Face values of a cell on its face in direction ``side`` (±1) along an axis.

    The cell's volume ``V``, bed ``z``, pressure factor ``c2``, the velocities normal
    (``un``) and tangential (``ut``) to the face (zero for films), its hydrostatic
    weight ``beta`` and its limited differences along the axis (:func:`cell_slopes`;
    zeros at first order). ``zf`` is the continuous bed at the face, ``zs`` the
    hydrostatic face bed (the higher of the two cells' beds at the face). All
    arguments are scalars and there are no branches, so that the face loops vectorise.

    Returns
    -------
    W_f, z_eff, u_n, u_t : float
    """
    Wc = c2c * Vc
    dW, de, dun, dut = slopes
    half = 0.5 * side
    Wd = Wc + half * dW
    eta = zc + Wc + half * de
    un = unc + half * dun
    ut = utc + half * dut
    z_hydro = min(zs, eta)
    W_hydro = eta - z_hydro
    Wf = beta * W_hydro + (1.0 - beta) * Wd
    z_eff = beta * z_hydro + (1.0 - beta) * zf
    dry = Wc <= 0.0
    return (0.0 if dry else Wf), (zf if dry else z_eff), (0.0 if dry else un), (0.0 if dry else ut)
