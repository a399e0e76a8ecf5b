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

Hertz resolution
----------------
Stable is not accurate for a Hertz contact: its stiffness rises from zero at the onset,
and a contact resolved in a few steps gains energy well inside the stability limit. An
elastic impact at ``v`` reaches ``δ_max = (15 m* v² / (16 E* √R*))^{2/5}``, where
``ω_max = √(15/8) v/δ_max``, and lasts ``t_c = 2 I δ_max / v``,
``I = ∫₀¹ (1 − x^{5/2})^{-1/2} dx = 1.4716``: ``ω_max t_c = 2 I √(15/8) = 4.030`` at
every speed (4.03–4.16 with Tsuji damping down to e = 0.5). The check therefore also
stops a Hertz contact whose ``ω dt``, with ``ω² = 2 E* √(R* δ)/m*`` at its overlap, exceeds
``4.030/N``, ``N`` the fewest steps an elastic impact may take (``hertz_steps_per_contact``
of :class:`~runout.dem.simulation.Simulation`; LIGGGHTS's ``check/timestep/gran`` warns at
a tenth of the Hertz time, ``N = 10``). Measured on a sphere's normal impact on a rigid
plane (0.1, 3 and 30 m/s, restitution 0.1 … 1; :mod:`runout.bench.stability_hertz`), the
rebound's energy error ``e² − e_exact²`` grows roughly as ``(ω_max dt)²``, largest near e = 0.7:
+0.0178 at ``ω_max dt = 0.36``, +0.0225 at 0.403 (``N = 10``); just inside the default
``N = 12`` (``ω dt ≤ 0.336``) it is at most +0.0173 (e = 0.7; 0.01–30 m/s, e = 0.1 … 1),
below the map's 0.02. The coefficient ``K`` is then the larger
of the stability one and ``2 E* / c²``, ``c = 4.030/N`` (the contact is past when
``ω dt > c``, i.e. ``dt² · 2 E*/c² · √(R* δ) > m*``).
"""

from __future__ import annotations

import math

__all__ = [
    "HERTZ_OMEGA_CONTACT_TIME",
    "HERTZ_STEPS_PER_CONTACT",
    "HERTZ_TIME_INTEGRAL",
    "damped_limit",
    "hertz_damping_ratio",
    "hertz_resolution_limit",
    "linear_critical_step",
    "step_coefficient",
]

#: ``∫₀¹ (1 − x^{5/2})^{-1/2} dx``: the elastic Hertz impact's contact time is
#: ``2 I δ_max / v``
HERTZ_TIME_INTEGRAL = 1.47163759
#: ``ω_max t_c`` of an elastic Hertz impact, ``2 I √(15/8)`` (module docstring)
HERTZ_OMEGA_CONTACT_TIME = 2.0 * HERTZ_TIME_INTEGRAL * math.sqrt(15.0 / 8.0)
#: the default fewest steps of an elastic Hertz impact (``Simulation(hertz_steps_per_contact)``)
HERTZ_STEPS_PER_CONTACT = 12.0


def damped_limit(zeta: float) -> float:
    """``ω dt / 2`` at the stability limit of a damped oscillator: ``√(1 + ζ²) − ζ``."""
    return math.sqrt(1.0 + zeta * zeta) - zeta


def hertz_damping_ratio(alpha: float) -> float:
    """Damping ratio of the linearised Hertz–Tsuji contact, ``α/√6`` (module docstring)."""
    return alpha / math.sqrt(6.0)


def hertz_resolution_limit(steps: float) -> float:
    """The largest ``ω dt`` of a Hertz contact resolved in ``steps`` steps per elastic
    impact, ``4.030/steps`` (module docstring); ``inf`` for ``steps = 0`` (no limit)."""
    return HERTZ_OMEGA_CONTACT_TIME / steps if steps > 0 else math.inf


def linear_critical_step(k: float, kt: float, zeta: float, meff: float) -> float:
    """Critical step of a linear contact of effective mass ``meff``.

    ``min(2/ω_n (√(1 + ζ²) − ζ), 2/ω_t)`` with ``ω_n = √(k/m*)``, ``ω_t = √(3.5 k_t/m*)``
    (no tangential mode when ``k_t = 0``).
    """
    w = math.sqrt(k / meff)
    dt_n = 2.0 / w * damped_limit(zeta)
    dt_t = 2.0 / math.sqrt(3.5 * kt / meff) if kt > 0 else math.inf
    return min(dt_n, dt_t)


def step_coefficient(
    law_linear: bool, p1: float, p2: float, p3: float, hertz_steps: float = 0.0
) -> float:
    """Slot 14 of a contact-parameter vector: ``K`` of the per-contact step check.

    Linear (``p1, p2, p3 = k_n, k_t, ζ_n``): ``1/s²`` with ``s`` the critical step of a
    unit effective mass (:func:`linear_critical_step`); the contact is past its limit when
    ``dt² K > m*``. Hertz (``p1 = E*``, ``p3 = α``): ``E*/(2 g²)``,
    ``g = √(1 + ζ²) − ζ`` with ``ζ = α/√6``, or ``2 E*/c²`` with
    ``c =`` :func:`hertz_resolution_limit` ``(hertz_steps)`` if larger; past its limit when
    ``dt² K √(R* δ) > m*``.
    """
    if law_linear:
        if p1 <= 0.0:
            return 0.0
        s = linear_critical_step(p1, p2, p3, 1.0)
        return 1.0 / (s * s)
    g = damped_limit(hertz_damping_ratio(p3))
    k = p1 / (2.0 * g * g)
    c = hertz_resolution_limit(hertz_steps)
    return max(k, 2.0 * p1 / (c * c)) if math.isfinite(c) else k
