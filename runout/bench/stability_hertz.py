"""Stability map of the DEM's Hertz contact over (impact speed, time step).

A glass sphere (``GLASS`` of :mod:`runout.bench.cases`: E = 48 GPa, ν = 0.2; R = 1 cm,
ρ = 2800 kg/m³, no gravity, no friction) hits a rigid plane (E = 1e30 Pa) normally at
``v`` = 0.01 … 30 m/s, as in :func:`runout.bench.cases.hertz_impact_trial`, with the time
step a multiple of a *speed-dependent* limit derived here. ``allow_unstable=True`` lets
the step exceed the solver's own critical step.

The limit. For ``F = (4/3) E* √R* δ^{3/2}`` the tangent stiffness is
``k = dF/dδ = 2 E* √(R* δ)``, largest at the deepest overlap ``δ_max``; the
central-difference (velocity Verlet) scheme is stable for ``dt < 2/ω`` with
``ω = √(k_max/m*)``. Elastic: energy conservation gives
``δ_max = (15 m* v² / (16 E* √R*))^{2/5}``, hence ``ω = √(15/8) v/δ_max`` and
``dt_lim = 2 δ_max / (√(15/8) v)``; the exact contact time is
``t_c = 2 I δ_max / v`` with ``I = ∫₀¹ (1 − x^{5/2})^{-1/2} dx = 1.4716``, so
``dt_lim / t_c = 1 / (I √(15/8)) = 0.4963`` at every speed — a fixed fraction of
``t_c = 2.868 (m*² / (R* E*² v))^{1/5}`` (Hertz's 2.87). With Tsuji damping
``F = k_H δ^{3/2} − α √(m* k_H) δ^{1/4} v_n`` the local damping ratio is
``ζ = c / (2 √(m* k)) = α / √6`` at every overlap, the limit
``2/ω (√(1 + ζ²) − ζ)``, and ``δ_max`` and ``t_c`` come from integrating the impact
ODE (the scaled problem is speed-independent too). The solver's global critical step
for Hertz contacts is instead the Rayleigh step ``π R √(ρ/G) / (0.1631 ν + 0.8766)``
(:meth:`runout.dem.Simulation.critical_time_step`), independent of the speed.

The resolution limit. Stable is not accurate here: the leapfrog's rebound gains energy
roughly as ``(ω_max dt)²``, and ``e² − e_exact²`` passes +0.02 of the impact's energy at
``ω_max dt`` = 0.38–0.40 for restitution 0.7 (the worst measured; 0.6–0.7 elastic, where
the stability limit is 2) — so the solver also holds every Hertz contact to
``ω dt ≤ 4.030/N`` at its overlap, ``N`` = ``hertz_steps_per_contact`` (default 12,
``dt ≤ t_c/12`` for the elastic impact; see :mod:`runout.dem._critical`), and stops the
run past it. That is ``dt_res = 4.030 / (N ω_max)``, drawn on the map; before this check
the runs between it and about 0.9 × the stability limit finished silently wrong (48 of
224: e = 1.013–1.033 elastic, 0.523–0.674 against 0.5 damped).

A run is *detected-unstable* if it raised :class:`runout.dem.InstabilityError`;
*silently-wrong* if it finished but broke one of these checks:

finite
    positions and velocities finite.
tunnelling
    the centre never goes below the plane, and the contact ends within
    ``20 t_c + 50 dt``.
energy
    the rebound's kinetic energy at most 2 % of the impact's above the exact one:
    ``e² ≤ e_exact² + 0.02`` (elastic: ``e ≤ 1.01``, energy created beyond that).
contact time
    the measured contact time (the overlap's zero crossing, interpolated linearly)
    within a factor 1.25 of the exact one.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from runout.dem._critical import (
    HERTZ_OMEGA_CONTACT_TIME,
    HERTZ_STEPS_PER_CONTACT,
    HERTZ_TIME_INTEGRAL,
)

__all__ = ["HERTZ_LIMIT_FRACTION", "draw_hertz_map", "hertz_limits", "hertz_stability_map"]

RADIUS, DENSITY = 0.01, 2800.0
DEFAULT_STEPS = HERTZ_STEPS_PER_CONTACT
ENERGY_TOLERANCE = 0.02  # of the impact's kinetic energy
CONTACT_TIME_FACTOR = 1.25
_I = HERTZ_TIME_INTEGRAL  # ∫₀¹ (1 − x^{5/2})^{-1/2} dx (checked by quad in hertz_limits' test)
#: the elastic limit over the exact contact time, 1 / (I √(15/8))
HERTZ_LIMIT_FRACTION = 1.0 / (_I * math.sqrt(15.0 / 8.0))


def _estar() -> float:
    from runout.bench.cases import GLASS

    return GLASS["youngs_modulus"] / (1.0 - GLASS["poisson_ratio"] ** 2)


def _mass() -> float:
    return DENSITY * 4.0 / 3.0 * math.pi * RADIUS**3


@cache
def _scaled_impact(restitution: float) -> tuple[float, float, float]:
    """The Tsuji-damped impact in units of the elastic ``δ_max`` and ``δ_max / v``.

    Returns the scaled deepest overlap, contact time and restitution of
    ``m δ'' = −max(k_H δ^{3/2} + α √(m k_H) δ^{1/4} δ', 0)``.
    """
    from scipy.integrate import solve_ivp

    from runout.dem import HertzMindlin
    from runout.dem.materials import tsuji_alpha

    HertzMindlin(youngs_modulus=1.0, restitution=restitution)  # validates it
    alpha = tsuji_alpha(restitution)
    # scaled: δ = δ_max,el x, t = (δ_max,el / v) s; elastic x'' = −(5/4) x^{3/2}
    c = 1.25

    def rhs(_s, y):
        x, xd = max(y[0], 0.0), y[1]
        f = c * x**1.5 + alpha * math.sqrt(c) * x**0.25 * xd
        return [xd, -max(f, 0.0)]

    def leave(_s, y):
        return y[0]

    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 20.0), [0.0, 1.0], events=leave, rtol=1e-11, atol=1e-13,
                    dense_output=True, max_step=1e-3)  # fmt: skip
    s_end = float(sol.t_events[0][0])
    xs = sol.sol(np.linspace(0.0, s_end, 4001))[0]
    return float(xs.max()), s_end, float(-sol.y_events[0][0][1])


def hertz_limits(speed: float, restitution: float = 1.0) -> dict[str, float]:
    """The derived stability limit of a sphere's Hertz impact on a rigid plane.

    Parameters
    ----------
    speed : float
        Impact speed (m/s).
    restitution : float
        Nominal restitution of the Tsuji damping (1: elastic).

    Returns
    -------
    dict
        ``delta_max`` (m), ``k_max`` (N/m), ``zeta`` (the local damping ratio ``α/√6``),
        ``dt_limit`` (s), ``dt_resolution`` (s, the solver's resolution limit at its
        default ``hertz_steps_per_contact``), ``contact_time`` (s, exact: the ODE),
        ``contact_time_hertz``
        (s, ``2.87 (m²/(R E*² v))^{1/5}``), ``restitution_exact``, ``rayleigh`` (s,
        the solver's critical step).
    """
    from runout.bench.cases import GLASS
    from runout.dem.materials import tsuji_alpha

    m, estar = _mass(), _estar()
    d_el = (15.0 * m * speed**2 / (16.0 * estar * math.sqrt(RADIUS))) ** 0.4
    x_max, s_c, e = _scaled_impact(restitution) if restitution < 1.0 else (1.0, 2.0 * _I, 1.0)
    dmax = x_max * d_el
    kmax = 2.0 * estar * math.sqrt(RADIUS * dmax)
    zeta = tsuji_alpha(restitution) / math.sqrt(6.0)
    dt_limit = 2.0 / math.sqrt(kmax / m) * (math.sqrt(1.0 + zeta * zeta) - zeta)
    g = GLASS["youngs_modulus"] / (2.0 * (1.0 + GLASS["poisson_ratio"]))
    nu = GLASS["poisson_ratio"]
    return {
        "delta_max": dmax,
        "k_max": kmax,
        "zeta": zeta,
        "dt_limit": dt_limit,
        "dt_resolution": HERTZ_OMEGA_CONTACT_TIME / (DEFAULT_STEPS * math.sqrt(kmax / m)),
        "contact_time": s_c * d_el / speed,
        "contact_time_hertz": 2.87 * (m * m / (RADIUS * estar**2 * speed)) ** 0.2,
        "restitution_exact": e,
        "rayleigh": math.pi * RADIUS * math.sqrt(DENSITY / g) / (0.1631 * nu + 0.8766),
    }


def _impact(speed: float, restitution: float):
    from runout.bench.cases import GLASS, _impact_state
    from runout.dem import HertzMindlin

    mat = HertzMindlin(restitution=restitution, **GLASS)
    rigid = HertzMindlin(youngs_modulus=1e30, poisson_ratio=0.2, restitution=restitution,
                         friction=0.0)  # fmt: skip
    return _impact_state(mat, pair=False, v0=speed, radius=RADIUS, density=DENSITY,
                         wall_material=rigid)["sim"]  # fmt: skip


def classify_hertz_impact(speed: float, fraction: float | None, restitution: float = 1.0) -> dict:
    """One impact at ``dt = fraction × dt_limit(speed)`` (None: the solver's Rayleigh step).

    Returns
    -------
    dict
        ``speed, restitution, dt, dt_source, dt_over_limit, dt_over_contact_time,
        dt_over_rayleigh, rebound`` (measured e), ``contact_time_ratio`` (measured over
        exact), ``min_height`` (lowest centre height over R), ``steps, status, note``.
    """
    from runout.dem import InstabilityError

    lim = hertz_limits(speed, restitution)
    sim = _impact(speed, restitution)
    dt = lim["rayleigh"] if fraction is None else fraction * lim["dt_limit"]
    sim.dt = dt
    row: dict[str, Any] = {"method": "dem", "speed": speed, "restitution": restitution,
                           "dt": dt, "dt_source": "rayleigh" if fraction is None else "limit",
                           "dt_over_limit": dt / lim["dt_limit"],
                           "dt_over_contact_time": dt / lim["contact_time"],
                           "dt_over_rayleigh": dt / lim["rayleigh"],
                           "rebound": math.nan, "contact_time_ratio": math.nan,
                           "min_height": math.nan, "steps": 0}  # fmt: skip
    max_steps = int(20.0 * lim["contact_time"] / dt) + 50
    prev, steps, zmin, t_exit = 0.0, 0, math.inf, math.nan
    try:
        while steps < max_steps:
            sim.step(1)
            steps += 1
            z = float(sim.positions[0, 2])
            zmin = min(zmin, z)
            if not z >= 0.0:  # the centre below the plane (or NaN): stop here
                break
            d = RADIUS - z
            if d <= 0.0 and steps > 1:
                t_exit = sim.time - dt * (-d) / (prev - d)
                sim.step(2)  # the velocity no longer holds half of the last contact force
                steps += 2
                break
            prev = d
    except InstabilityError as exc:
        row.update(steps=exc.step, min_height=zmin / RADIUS)
        return row | {"status": "detected-unstable", "note": str(exc).split(". ")[0]}
    e = float(sim.velocities[0, 2]) / speed
    row.update(rebound=e, contact_time_ratio=t_exit / lim["contact_time"],
               min_height=zmin / RADIUS, steps=steps)  # fmt: skip
    bad = []
    if not (np.all(np.isfinite(sim.positions)) and np.all(np.isfinite(sim.velocities))):
        bad.append("non-finite state")
    if not zmin >= 0.0:
        bad.append(f"tunnelled: the centre reached {zmin / RADIUS:.3g} R below the plane")
    elif not math.isfinite(t_exit):
        bad.append(f"the contact did not end within {max_steps} steps")
    e_exact = lim["restitution_exact"]
    if math.isfinite(e) and not e * e <= e_exact**2 + ENERGY_TOLERANCE:
        bad.append(f"restitution {e:.4g} above the exact {e_exact:.4g} (rebound energy "
                   f"{e * e - e_exact**2:+.3g} of the impact's): energy created")  # fmt: skip
    ratio = row["contact_time_ratio"]
    if math.isfinite(ratio) and not 1.0 / CONTACT_TIME_FACTOR <= ratio <= CONTACT_TIME_FACTOR:
        bad.append(f"contact time {ratio:.3g} × the exact one")
    return row | {"status": "silently-wrong" if bad else "stable", "note": "; ".join(bad)}


def hertz_stability_map(speeds=None, fractions=None, restitutions=None, quick: bool = True):
    """Classes of the Hertz impact over (impact speed, dt / derived limit).

    Parameters
    ----------
    speeds : sequence of float, optional
        Impact speeds (m/s).
    fractions : sequence of float, optional
        Time steps as multiples of :func:`hertz_limits`' ``dt_limit``; every speed is also
        run at the solver's Rayleigh step.
    restitutions : sequence of float, optional
        Default: elastic only (quick), elastic and 0.5 (full).
    quick : bool
        The coarse ladders.

    Returns
    -------
    list of dict
        One row per run (see :func:`classify_hertz_impact`).
    """
    if speeds is None:
        speeds = (0.01, 0.1, 1.0, 10.0, 30.0) if quick else (0.01, 0.03, 0.1, 0.3, 1.0, 3.0,
                                                             10.0, 30.0)  # fmt: skip
    if fractions is None:
        fractions = (0.1, 0.25, 0.5, 0.9, 1.1, 1.5, 2.0, 3.0)
        if not quick:
            fractions = (0.05, 0.1, 0.25, 0.4, 0.5, 0.75, 0.9, 1.0, 1.1, 1.5, 2.0, 3.0, 5.0)
    if restitutions is None:
        restitutions = (1.0,) if quick else (1.0, 0.5)
    return [
        classify_hertz_impact(v, f, e)
        for e in restitutions
        for v in speeds
        for f in (*fractions, None)
    ]


def draw_hertz_map(rows: list[dict], path: str | Path) -> list[Path]:
    """Classes over (impact speed, dt / t_c), log axes, with the derived limit and the
    Rayleigh step; one panel per restitution. PNG and SVG."""
    from runout.bench.chart import _figure, _save
    from runout.bench.stability import _COLOURS, _MARKERS

    restitutions = sorted({r["restitution"] for r in rows}, reverse=True)
    fig, axes = _figure(len(restitutions), width=7.5, height=4.6)
    fig.subplots_adjust(left=0.08 / len(restitutions) + 0.02, right=1.0 - 0.3 / len(restitutions),
                        wspace=0.25)  # fmt: skip
    speeds = np.geomspace(min(r["speed"] for r in rows), max(r["speed"] for r in rows), 100)
    for ax, e in zip(axes, restitutions, strict=True):
        mine = [r for r in rows if r["restitution"] == e]
        for status in _COLOURS:
            sel = [r for r in mine if r["status"] == status]
            if sel:
                y = [r["dt_over_contact_time"] for r in sel]
                ax.scatter([r["speed"] for r in sel], y, s=40, marker=_MARKERS[status],
                           c=_COLOURS[status], label=status)  # fmt: skip
        lims = [hertz_limits(v, e) for v in speeds]
        ax.plot(speeds, [lm["dt_limit"] / lm["contact_time"] for lm in lims], "k-", lw=1.2,
                label="derived limit, 2/ω(k_max)")  # fmt: skip
        ax.plot(speeds, [lm["rayleigh"] / lm["contact_time"] for lm in lims], "k--", lw=1.0,
                label="solver's critical step (Rayleigh)")  # fmt: skip
        ax.plot(speeds, [lm["dt_resolution"] / lm["contact_time"] for lm in lims], "k:",
                lw=1.2, label=f"resolution limit ({DEFAULT_STEPS:g} steps)")  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("impact speed (m/s)")
        ax.set_ylabel("dt / exact contact time")
        ax.set_title(f"restitution {e:g}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle("DEM Hertz impact on a plane: stability over (impact speed, dt)")
    return _save(fig, path)
