"""Figures of hazard maps and comparisons (matplotlib's object-oriented API, no pyplot)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["plot_hazard_map", "plot_side_by_side"]


def _extent(ds) -> tuple[float, float, float, float]:
    x, y = np.asarray(ds["x"].values), np.asarray(ds["y"].values)
    dx = float(x[1] - x[0]) if x.size > 1 else 1.0
    dy = float(y[1] - y[0]) if y.size > 1 else dx
    return (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)


def _shade(ax, ds) -> None:
    from runout.scene.maps import _hillshade

    z = np.asarray(ds["topographic__elevation"].values, dtype=float)
    x, y = np.asarray(ds["x"].values), np.asarray(ds["y"].values)
    dx = float(x[1] - x[0]) if x.size > 1 else 1.0
    dy = float(y[1] - y[0]) if y.size > 1 else dx
    shade = _hillshade(z[::-1], dx, dy)  # row 0 north
    ax.imshow(shade, cmap="gray", vmin=0, vmax=1, extent=_extent(ds), origin="upper")


def plot_hazard_map(
    ds,
    values,
    *,
    label: str,
    title: str,
    legend: str,
    path: str | Path | None = None,
    cmap: str = "magma_r",
    vmin: float | None = None,
    vmax: float | None = None,
    dpi: int = 150,
):
    """A map over the hillshaded terrain (north up), with a text legend box.

    Parameters
    ----------
    ds : xarray.Dataset
        Holds ``x``, ``y`` and ``topographic__elevation``.
    values : xarray.DataArray or ndarray
        ``(y, x)``, y ascending; cells <= 0 or NaN are transparent.
    label, title, legend : str
        Colour-bar label, title, and the legend text (e.g. the number of scenarios and
        failures).
    path : str or Path, optional
        Image file to write.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    v = np.asarray(values, dtype=float)
    shown = np.ma.masked_where(~np.isfinite(v) | (v <= 0), v)
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax = fig.subplots()
    _shade(ax, ds)
    image = ax.imshow(
        shown, cmap=cmap, vmin=vmin, vmax=vmax, extent=_extent(ds), origin="lower", alpha=0.85
    )
    fig.colorbar(image, ax=ax, label=label, shrink=0.8)
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.text(
        0.01,
        0.99,
        legend,
        transform=ax.transAxes,
        va="top",
        ha="left",
        fontsize=9,
        bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
    )
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
    return fig


def plot_side_by_side(
    results: Sequence,
    labels: Sequence[str],
    field: str,
    *,
    path: str | Path | None = None,
    dpi: int = 120,
):
    """One map of ``field`` per result, on a shared colour scale, side by side.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    values = [np.asarray(r[field].values, dtype=float) for r in results]
    finite = [v[np.isfinite(v)] for v in values]
    vmax = max((float(f.max()) for f in finite if f.size), default=1.0) or 1.0
    n = len(results)
    fig = Figure(figsize=(4.2 * n, 4.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, sharex=True, sharey=True))
    image = None
    for ax, r, v, label in zip(axes, results, values, labels, strict=True):
        _shade(ax, r)
        shown = np.ma.masked_where(~np.isfinite(v) | (v <= 0), v)
        image = ax.imshow(shown, cmap="viridis", vmin=0, vmax=vmax, extent=_extent(r),
                          origin="lower", alpha=0.9)  # fmt: skip
        ax.set_title(label, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    units = results[0][field].attrs.get("units", "")
    fig.colorbar(image, ax=list(axes), label=f"{field} ({units})", shrink=0.8)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
    return fig
