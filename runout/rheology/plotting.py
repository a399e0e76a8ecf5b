"""Figure of normalised steady-flow profiles and basal closures (the seed's Annex III)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from runout.rheology._base import NoSteadyStateError, Rheology

__all__ = ["plot_profiles"]


_SYMBOLS = {
    "yield_stress": "τ_y",
    "viscosity": "μ",
    "coefficient": "α",
    "friction_angle": "φ",
    "cohesion": "c",
    "pore_pressure_ratio": "r_u",
    "consistency": "μ₁",
    "normal_consistency": "μ₂",
    "exponent": "η",
    "dispersive_coefficient": "ζ",
    "friction_coefficient": "μ",
    "turbulence_coefficient": "ξ",
}


def _label(model: Rheology) -> str:
    params = " ".join(
        f"{_SYMBOLS.get(k, k)}={v:.4g}"
        for k, v in model.parameters().items()
        if k != "density" and v != 0.0
    )
    return f"{model.name} {params}".strip()


def plot_profiles(
    models: Sequence[Rheology],
    depth: float,
    slope: float,
    path: str | Path,
    *,
    max_velocity: float | None = None,
    samples: int = 201,
) -> Path:
    """Draw steady-flow profiles and basal closures of several models on one figure.

    Left panel: normalised velocity ``u/u_s`` against normalised height ``y/h`` of
    steady uniform flow of depth ``depth`` on slope ``slope``. Right panel: the basal
    shear stress against the mean velocity for the same depth, with each model's
    steady point ``(Ū, ρ g h sinθ)`` marked. Models without a steady state (Coulomb,
    Frictionless) or that do not yield at this depth and slope appear only on the right.

    Parameters
    ----------
    models : sequence of Rheology
        The models to compare.
    depth : float
        Bed-normal depth (m).
    slope : float
        Slope angle (degrees).
    path : str or Path
        Output image file (format from the extension, e.g. ``.png``).
    max_velocity : float, optional
        Upper end of the mean-velocity axis; default 1.5 × the largest steady Ū.
    samples : int
        Points per curve.

    Returns
    -------
    Path
        The file written.
    """
    from matplotlib.figure import Figure

    if not models:
        raise ValueError("plot_profiles needs at least one model")
    path = Path(path)
    eta = np.linspace(0.0, 1.0, samples)
    # a Figure without pyplot: the caller's backend and pyplot's figures are left alone
    fig = Figure(figsize=(13, 5.5), layout="constrained")
    ax_u, ax_t = fig.subplots(1, 2)
    steady: dict[str, float] = {}
    for model in models:
        try:
            us = float(model.surface_velocity(depth, slope))
        except NoSteadyStateError:
            continue
        if us <= 0.0:
            continue
        u = model.velocity_profile(eta * depth, depth, slope)
        steady[model.name] = float(model.mean_velocity(depth, slope))
        ratio = steady[model.name] / us
        ax_u.plot(u / us, eta, label=f"{model.name}  (Ū/u_s = {ratio:.3f})")
    ax_u.set_xlabel("u / u_s")
    ax_u.set_ylabel("y / h")
    ax_u.set_xlim(0.0, 1.05)
    ax_u.set_ylim(0.0, 1.0)
    ax_u.set_title(f"Steady uniform flow, h = {depth:g} m, θ = {slope:g}°")
    ax_u.grid(alpha=0.3)
    ax_u.legend(fontsize=8, loc="upper left")

    top = max_velocity or 1.5 * max(steady.values(), default=10.0)
    speeds = np.linspace(0.0, top, samples)
    drive = None
    for model in models:
        tau = model.basal_shear_stress(depth, speeds, slope)
        (line,) = ax_t.plot(speeds, tau / 1e3, label=_label(model))
        if model.name in steady:
            drive = model.density * 9.81 * depth * np.sin(np.radians(slope))
            ax_t.plot(steady[model.name], drive / 1e3, "o", color=line.get_color())
    ax_t.set_xlabel("mean velocity Ū (m/s)")
    ax_t.set_ylabel("basal shear stress τ_b (kPa)")
    ax_t.set_title("Depth-averaged closure τ_b(h, Ū)  (● steady state)")
    ax_t.grid(alpha=0.3)
    ax_t.legend(fontsize=7, loc="lower right", framealpha=0.9)
    if drive is not None:
        ax_t.set_ylim(0.0, 3.0 * drive / 1e3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path
