"""Stability limits of the central-difference (leapfrog) scheme for one contact.

One function for the linear spring–dashpot limit, used both by the global critical step
(:meth:`runout.dem.simulation.Simulation.critical_time_step`, over the lightest effective
masses) and by the per-contact check of the kernels (slot 14 of the contact-parameter
vector, :mod:`runout.dem.materials`), and the linearised limit of the Hertz contact.

Damped oscillator
-----------------
``m ẍ + c ẋ + k x = 0`` with the central-difference update of
:mod:`runout.dem.engine` (the dashpot on the lagging half-step velocity) is stable for
``ω dt ≤ 2 (√(1 + ζ²) − ζ)``, ``ω = √(k/m)``, ``ζ = c/(2 √(k m))``.

Linear contact
--------------
Normal mode ``ω_n = √(k_n/m*)`` with the damping ratio ``ζ_n`` of the contact; tangential
mode ``ω_t = √(3.5 k_t/m*)`` (a sphere rolling against the spring: the effective mass of
the contact point is ``m*/(1 + m* R²/I) = (2/7) m*``), undamped. The limit is
``dt_c = √m* · s`` with ``s`` the limit for a unit effective mass, so that a contact of
effective mass ``m*`` is past its limit when ``dt² · (1/s²) > m*``: slot 14 of a linear
contact holds ``K = 1/s²`` (one multiplication and one comparison per contact and step).

Hertz contact
-------------
``F = (4/3) E* √R* δ^{3/2} − η δ^{1/4} v_n`` with ``η = α √(m* k_H)``,
``k_H = (4/3) E* √R*`` (:mod:`runout.dem.contacts`). Linearised about the current overlap:
tangent stiffness ``k = dF/dδ = 2 E* √(R* δ)`` and dashpot ``c = α √(m* k_H) δ^{1/4}``, so
``ζ = c/(2 √(k m*)) = α √((4/3) E* √R*) δ^{1/4} / (2 √(2 E* √R*) δ^{1/4}) = α/√6``,
independent of the overlap. The contact is past the damped-oscillator limit when
``dt² · 2 E* √(R* δ)/m* > 4 g²``, ``g = √(1 + ζ²) − ζ``, i.e. when
``dt² · K √(R* δ) > m*`` with ``K = E*/(2 g²)`` in slot 14. (The Mindlin tangential mode
is not checked, as :meth:`critical_time_step` uses the Rayleigh step for Hertz
contacts.)
"""

from __future__ import annotations

import math

__all__ = ["damped_limit", "hertz_damping_ratio", "linear_critical_step", "step_coefficient"]


def damped_limit(zeta: float) -> float:
    """``ω dt / 2`` at the stability limit of a damped oscillator: ``√(1 + ζ²) − ζ``."""
    return math.sqrt(1.0 + zeta * zeta) - zeta


def hertz_damping_ratio(alpha: float) -> float:
    """Damping ratio of the linearised Hertz–Tsuji contact, ``α/√6`` (module docstring)."""
    return alpha / math.sqrt(6.0)


def linear_critical_step(k: float, kt: float, zeta: float, meff: float) -> float:
    """Critical step of a linear contact of effective mass ``meff``.

    ``min(2/ω_n (√(1 + ζ²) − ζ), 2/ω_t)`` with ``ω_n = √(k/m*)``, ``ω_t = √(3.5 k_t/m*)``
    (no tangential mode when ``k_t = 0``).
    """
    w = math.sqrt(k / meff)
    dt_n = 2.0 / w * damped_limit(zeta)
    dt_t = 2.0 / math.sqrt(3.5 * kt / meff) if kt > 0 else math.inf
    return min(dt_n, dt_t)


def step_coefficient(law_linear: bool, p1: float, p2: float, p3: float) -> float:
    """Slot 14 of a contact-parameter vector: ``K`` of the per-contact step check.

    Linear (``p1, p2, p3 = k_n, k_t, ζ_n``): ``1/s²`` with ``s`` the critical step of a
    unit effective mass (:func:`linear_critical_step`); the contact is past its limit when
    ``dt² K > m*``. Hertz (``p1 = E*``, ``p3 = α``): ``E*/(2 g²)``,
    ``g = √(1 + ζ²) − ζ`` with ``ζ = α/√6``; past its limit when ``dt² K √(R* δ) > m*``.
    """
    if law_linear:
        if p1 <= 0.0:
            return 0.0
        s = linear_critical_step(p1, p2, p3, 1.0)
        return 1.0 / (s * s)
    g = damped_limit(hertz_damping_ratio(p3))
    return p1 / (2.0 * g * g)
