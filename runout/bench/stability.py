"""Stability maps: where each method is stable, fails loudly, or fails silently.

Every run is classed *stable*, *detected-unstable* (it raised the solver's
``InstabilityError``) or *silently-wrong* (it finished but broke a checkable property:
mass, positivity, an energy bound, a symmetry or a known exact value).

Depth-averaged: the 2-D radial dam break (:func:`runout.bench.cases.radial_dam_break_trial`)
over (Courant number, order), past 1 with a forced ``fixed_dt``. The Courant number is
that of the first step, from the wave speed of the resting column:
``C = dt · 2 √(g h0) / dx``, the solver's rate ``(|u|+a)/dx + (|v|+a)/dy``; the largest
one reached during the run is tabled too. Theoretical limits: the first-order scheme
(a forward-Euler step with positivity-preserving fluxes) is stable for ``C ≤ 1`` of that
rate; for the second-order one (MUSCL and SSP-RK2, whose stages are forward-Euler steps)
the guaranteed bound for a piecewise-linear reconstruction is ``C ≤ ½`` (each cell's
two edge values carry half its mass), and its linear stability limit is 1.

DEM: a sphere resting on a plane under gravity (a linear spring–dashpot contact),
released from 1.1 times its static overlap, over (dt / critical dt, damping ratio ζ).
The exact stability limit of the central-difference scheme for the damped oscillator
is ``dt_c = 2/ω (√(1 + ζ²) − ζ)`` with ``ω = √(k/m)``. Past it the DEM's per-contact step
check stops the run at the contact's first step (``InstabilityError``, reason ``"contact
past its critical step"``: the contact's own linearised oscillator, its effective mass and
damping ratio, is past the limit), so these runs are *detected-unstable*; before that
check, just past the limit (1.02 ×, ζ = 0.3 and 0.6) the oscillation grew 17 to 20-fold
in 2000 steps under the global energy-growth limit and the runs were *silently-wrong*.

Two more maps live in their own modules and are written here too: the depth-averaged
release over (bed slope, rheology) with the solver's defaults
(:mod:`runout.bench.stability_slopes`) and the DEM Hertz impact over (impact speed,
dt / a speed-dependent limit) (:mod:`runout.bench.stability_hertz`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from runout.bench.cases import radial_dam_break_trial
from runout.bench.run import machine_attributes, run_trial, write_table

__all__ = [
    "DEPTHAVG_LIMITS",
    "MAP_STEMS",
    "dem_stability_map",
    "depthavg_stability_map",
    "hertz_stability_map",
    "resting_sphere",
    "slope_stability_map",
    "write_stability_maps",
]

#: the file stems of the maps, in the order :func:`write_stability_maps` returns them
MAP_STEMS = ("stability_depthavg", "stability_dem", "stability_slopes", "stability_hertz")

#: theoretical Courant limits by order (see the module docstring)
DEPTHAVG_LIMITS = {1: 1.0, 2: 0.5}
_COLOURS = {"stable": "tab:green", "detected-unstable": "tab:orange", "silently-wrong": "tab:red"}
_MARKERS = {"stable": "o", "detected-unstable": "X", "silently-wrong": "^"}


def depthavg_stability_map(courants=None, orders=(1, 2), quick: bool = True) -> list[dict]:
    """Classes of the radial dam break over (Courant number, order).

    Returns
    -------
    list of dict
        One row per run: order, courant (the first step's), courant_max (reached),
        limit (theoretical), status, note.
    """
    if courants is None:
        courants = (0.5, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0)
        if not quick:
            courants = (0.25, 0.5, 0.75, 0.9, 1.0, 1.05, 1.1, 1.25, 1.5, 1.75, 2.0, 3.0)
    rows = []
    for order in orders:
        for c in courants:
            r = run_trial(radial_dam_break_trial(order, c), repeat=1)
            rows.append({"method": "depthavg", "order": order, "courant": c,
                         "courant_max": r["courant"], "limit": DEPTHAVG_LIMITS[order],
                         "status": r["status"], "note": r["note"]})  # fmt: skip
    return rows


K, R, RHO = 1e4, 0.01, 2500.0


def resting_sphere(fraction: float, zeta: float):
    """A sphere on a plane at ``dt = fraction × critical``, from 1.1 × its static overlap.

    Returns the simulation, the equilibrium height of its centre, the initial amplitude
    and ``ω dt / 2``.
    """
    from runout.dem import LinearSpringDashpot, Plane, Simulation

    mat = LinearSpringDashpot(normal_stiffness=K, damping_ratio=zeta, friction=0.5)
    m = RHO * 4.0 / 3.0 * math.pi * R**3
    d_eq = m * 9.81 / K
    sim = Simulation(dim=3, allow_unstable=True)
    sim.add_particles([[0.0, 0.0, R - 1.1 * d_eq]], R, density=RHO, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.dt = fraction * sim.critical_time_step()
    half_w_dt = 0.5 * math.sqrt(K / m) * sim.dt
    return sim, R - d_eq, 0.1 * d_eq, half_w_dt


def _classify_sphere(fraction: float, zeta: float, steps: int) -> dict:
    from runout.dem import InstabilityError

    sim, z_eq, amp0, half_w_dt = resting_sphere(fraction, zeta)
    row: dict[str, Any] = {"method": "dem", "damping_ratio": zeta, "dt_over_critical": fraction,
                           "dt_omega_over_2": half_w_dt,
                           "limit_omega_dt_over_2": math.sqrt(1 + zeta**2) - zeta}  # fmt: skip
    peak = 0.0
    try:
        for _ in range(steps // 100):
            sim.step(100)
            peak = max(peak, abs(float(sim.positions[0, 2]) - z_eq))
    except InstabilityError as exc:
        return row | {"status": "detected-unstable", "note": str(exc).split(". ")[0]}
    bad = []
    if not np.all(np.isfinite(sim.positions)):
        bad.append("non-finite positions")
    # the leapfrog orbit of an undamped oscillator started at rest: |x| ≤ A/√(1 − (ωdt/2)²);
    # damping only shrinks it; past ωdt/2 = 1 no bound holds but a tenfold growth is wrong
    bound = 1.01 * amp0 / math.sqrt(1.0 - half_w_dt**2) if half_w_dt < 1.0 else 10.0 * amp0
    if not peak <= bound:
        bad.append(f"amplitude {peak / amp0:.3g} × the initial one, above the bound")
    status = "silently-wrong" if bad else "stable"
    return row | {"status": status, "note": "; ".join(bad), "amplitude_ratio": peak / amp0}


def dem_stability_map(fractions=None, zetas=None, quick: bool = True, steps: int = 2000):
    """Classes of the resting sphere over (dt / critical dt, damping ratio)."""
    if fractions is None:
        fractions = (0.5, 0.9, 0.98, 1.02, 1.1, 1.5, 2.0)
        if not quick:
            fractions = (0.25, 0.5, 0.75, 0.9, 0.95, 0.98, 1.02, 1.05, 1.1, 1.25, 1.5, 2.0)
    if zetas is None:
        zetas = (0.0, 0.1, 0.3, 0.6, 1.0) if quick else (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
    return [_classify_sphere(f, z, steps) for z in zetas for f in fractions]


def _draw_depthavg(rows: list[dict], path: Path) -> list[Path]:
    from runout.bench.chart import _figure, _save

    fig, (ax,) = _figure(1, width=7.0, height=3.6)
    for status in _COLOURS:
        sel = [r for r in rows if r["status"] == status]
        if sel:
            ax.scatter([r["courant"] for r in sel], [r["order"] for r in sel], s=70,
                       marker=_MARKERS[status], c=_COLOURS[status], label=status)  # fmt: skip
    for order, limit in DEPTHAVG_LIMITS.items():
        ax.plot([limit, limit], [order - 0.3, order + 0.3], "k--", lw=1)
        text = f"limit {limit:g}" + (" (positivity)" if order == 2 else "")
        ax.annotate(text, (limit, order + 0.3), fontsize=7, ha="center", va="bottom")
    ax.plot([1.0, 1.0], [1.7, 2.3], "k:", lw=1)
    ax.annotate("linear limit 1", (1.0, 2.3), fontsize=7, ha="center", va="bottom")
    ax.set_yticks(sorted(DEPTHAVG_LIMITS))
    ax.set_ylim(0.4, 2.8)
    ax.set_xlabel("Courant number of the first step, dt · 2√(g h0) / dx (forced fixed_dt)")
    ax.set_ylabel("order")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, alpha=0.3)
    fig.suptitle("depth-averaged radial dam break: stability over (Courant number, order)")
    return _save(fig, path)


def _draw_dem(rows: list[dict], path: Path) -> list[Path]:
    from runout.bench.chart import _figure, _save

    fig, (ax,) = _figure(1, width=6.5, height=4.6)
    for status in _COLOURS:
        sel = [r for r in rows if r["status"] == status]
        if sel:
            ax.scatter([r["damping_ratio"] for r in sel], [r["dt_omega_over_2"] for r in sel],
                       s=40, marker=_MARKERS[status], c=_COLOURS[status], label=status)  # fmt: skip
    z = np.linspace(0.0, max(r["damping_ratio"] for r in rows), 200)
    ax.plot(z, np.sqrt(1 + z * z) - z, "k-", lw=1.2, label="analytic limit √(1 + ζ²) − ζ")
    ax.set_xlabel("damping ratio ζ")
    ax.set_ylabel("dt in units of 2/ω  (ω dt / 2)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.suptitle("DEM linear contact: stability over (dt / critical dt, damping ratio)")
    return _save(fig, path)


def slope_stability_map(*args: Any, **kwargs: Any) -> list[dict]:
    """:func:`runout.bench.stability_slopes.slope_stability_map` (imported on call)."""
    from runout.bench.stability_slopes import slope_stability_map as run

    return run(*args, **kwargs)


def hertz_stability_map(*args: Any, **kwargs: Any) -> list[dict]:
    """:func:`runout.bench.stability_hertz.hertz_stability_map` (imported on call)."""
    from runout.bench.stability_hertz import hertz_stability_map as run

    return run(*args, **kwargs)


def write_stability_maps(directory: str | Path, quick: bool = True):
    """Run the four maps; write their tables (CSV, netCDF) and figures (PNG, SVG).

    Parameters
    ----------
    directory : str or Path
        Where the files go, named by :data:`MAP_STEMS`.
    quick : bool
        The coarse ladders.

    Returns
    -------
    tuple of xarray.Dataset
        The depth-averaged (Courant, order), DEM (dt, damping), depth-averaged
        (slope, rheology) and DEM Hertz (speed, dt) maps, each with a ``row`` dimension.
    """
    import pandas as pd
    import xarray as xr

    from runout.bench.stability_hertz import draw_hertz_map
    from runout.bench.stability_slopes import draw_slope_map

    directory = Path(directory)
    out = []
    for name, rows, draw in zip(
        MAP_STEMS,
        (
            depthavg_stability_map(quick=quick),
            dem_stability_map(quick=quick),
            slope_stability_map(quick=quick),
            hertz_stability_map(quick=quick),
        ),
        (_draw_depthavg, _draw_dem, draw_slope_map, draw_hertz_map),
        strict=True,
    ):
        frame = pd.DataFrame(rows)
        frame["note"] = frame["note"].fillna("").astype(str)
        ds = xr.Dataset.from_dataframe(frame.rename_axis("row"))
        ds.attrs.update(machine_attributes())
        write_table(ds, directory, name)
        draw(rows, directory / f"{name}.png")
        out.append(ds)
    return tuple(out)
