"""Analytic cases for the coupled runs.

:func:`reflected_jump` — a steady stream against a wall: the bore reflected from the wall,
its speed, the depth behind it and the thrust on the wall.

Derivation
----------
A stream of bed-normal thickness ``h`` and speed ``u`` (bulk density ``ρ``, width ``w``)
runs down a bed of inclination ``θ`` onto a wall normal to the bed. Once the impact has
settled, a bore moves upstream at speed ``c``; behind it the material is at rest against
the wall, of thickness ``h₂``. The bore is taken thin (the weight along the slope and the
basal friction over its length are neglected) and the stress normal to a section is
``K`` times the bed-normal one, ``σ = K ρ g cosθ (h − ζ)`` at a distance ``ζ`` from the
bed, so that a section carries the thrust ``½ K ρ g cosθ h²`` per unit width (``K = 1``:
hydrostatic; the continuum's pressure is hydrostatic).

In the bore's frame the flow is steady: the material arrives at ``u + c`` and leaves at
``c``. Mass::

    h (u + c) = h₂ c                                  →  c = h u / (h₂ − h)

Momentum (the momentum flux ``ρ q (u + c)`` in, ``ρ q c`` out, with ``q = h (u + c)``)::

    ½ K ρ g cosθ (h₂² − h²) = ρ h (u + c) u

Eliminating ``c`` with ``r = h₂ / h`` and the Froude number ``Fr² = u² / (g h cosθ)``::

    (r − 1)² (r + 1) = (2 Fr² / K) r,   i.e.   r³ − r² − (1 + 2 Fr² / K) r + 1 = 0,

a cubic with exactly one root ``r > 1`` (it is ``−2 Fr²/K < 0`` at ``r = 1``, convex for
``r > 1/3`` and grows without bound). The wall carries the thrust of the deposit at rest;
on a level bed (``θ = 0``), or on a slope whose basal resistance holds the deposit's
weight along it (``tanθ`` no larger than the deposit's basal friction), that is::

    F / w = ½ K ρ g cosθ h₂² = ρ h u (u + c) + ½ K ρ g cosθ h²

(the second form is the momentum balance of the material between a section upstream of
the bore and the wall: the momentum flux and thrust arriving, plus the momentum ``ρ h u``
per unit length the growing deposit takes out of the stream at the rate ``c``). On a
slope steeper than the deposit's friction the wall also carries the excess of its
weight, which grows with the deposit's length: not a steady force, not covered here.

The dynamic coefficient ``α = F / (ρ u² h w)`` is then::

    α = K r² / (2 Fr²) = 1 + 1 / (r − 1) + K / (2 Fr²),

falling from ``∞`` (a slow, deep stream: the hydrostatic part dominates) to ``1`` (the
momentum flux alone) as ``Fr`` grows; for ``K = 1`` it is 4.81 at ``Fr = 0.5``, 2.35 at
``Fr = 1``, 1.53 at ``Fr = 2`` and 1.31 at ``Fr = 3``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from runout.constants import GRAVITY

__all__ = ["ReflectedJump", "jump_depth_ratio", "reflected_jump"]


class ReflectedJump(NamedTuple):
    """The result of :func:`reflected_jump`."""

    h2: float
    """Bed-normal thickness of the deposit behind the bore (m)."""
    c: float
    """Speed of the bore upstream (m/s)."""
    force_per_width: float
    """Force on the wall per unit width (N/m), normal to the wall."""
    alpha: float
    """The dynamic coefficient ``F / (ρ u² h w)``."""


def jump_depth_ratio(froude: float, earth_pressure: float = 1.0) -> float:
    """The root ``r = h₂ / h > 1`` of ``(r − 1)² (r + 1) = (2 Fr² / K) r``.

    Parameters
    ----------
    froude : float
        ``Fr = u / sqrt(g h cosθ)`` of the incoming stream, > 0.
    earth_pressure : float
        ``K`` > 0.

    Returns
    -------
    float
        ``h₂ / h``.
    """
    if not (math.isfinite(froude) and froude > 0.0):
        raise ValueError(f"froude must be a positive number, got {froude!r}")
    if not (math.isfinite(earth_pressure) and earth_pressure > 0.0):
        raise ValueError(f"earth_pressure must be a positive number, got {earth_pressure!r}")
    b = 2.0 * froude**2 / earth_pressure
    roots = np.roots([1.0, -1.0, -(1.0 + b), 1.0])
    real = roots[np.abs(roots.imag) <= 1e-9 * np.abs(roots).max()].real
    r = float(real.max())
    # one Newton step polishes the root of the companion matrix
    f = r**3 - r**2 - (1.0 + b) * r + 1.0
    r -= f / (3.0 * r**2 - 2.0 * r - (1.0 + b))
    return r


def reflected_jump(
    h: float,
    u: float,
    slope: float = 0.0,
    earth_pressure: float = 1.0,
    density: float = 1.0,
    gravity: float = GRAVITY,
) -> ReflectedJump:
    """The bore reflected from a wall by a steady stream (see the module's derivation).

    Parameters
    ----------
    h : float
        Bed-normal thickness of the incoming stream (m), > 0.
    u : float
        Its speed towards the wall (m/s), > 0.
    slope : float
        Bed inclination θ (degrees), in [0, 90).
    earth_pressure : float
        ``K``: the ratio of the stress normal to a section to the bed-normal stress (1:
        hydrostatic).
    density : float
        Bulk density ρ (kg/m³) the force is given for (1: the force per unit density).
    gravity : float
        g (m/s²).

    Returns
    -------
    ReflectedJump
        ``(h2, c, force_per_width, alpha)``: the deposit's thickness (m), the bore's speed
        upstream (m/s), the wall's force per unit width ``½ K ρ g cosθ h₂²`` (N/m) and
        ``α = F / (ρ u² h w)``.

    Examples
    --------
    >>> jump = reflected_jump(1.0, math.sqrt(9.81))     # Fr = 1, K = 1
    >>> round(jump.h2, 4), round(jump.alpha, 4)
    (2.1701, 2.3546)
    """
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"h must be a positive thickness in m, got {h!r}")
    if not (math.isfinite(u) and u > 0.0):
        raise ValueError(f"u must be a positive speed in m/s, got {u!r}")
    if not (math.isfinite(slope) and 0.0 <= slope < 90.0):
        raise ValueError(f"slope must be in [0, 90) degrees, got {slope!r}")
    g_n = gravity * math.cos(math.radians(slope))
    froude = u / math.sqrt(g_n * h)
    r = jump_depth_ratio(froude, earth_pressure)
    h2 = r * h
    c = h * u / (h2 - h)
    force = 0.5 * earth_pressure * density * g_n * h2**2
    alpha = force / (density * u**2 * h)
    return ReflectedJump(h2, c, force, alpha)
