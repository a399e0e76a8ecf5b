"""Maps and sections of a result: what ``runout plot`` draws.

:func:`plot_map` draws a field over the hillshaded terrain (matplotlib
:class:`~matplotlib.colors.LightSource`, light from the north-west), north up, with a
colour bar in the field's units (as tall as the map, or below a wide one), a scale bar,
a north arrow, and the outlines of the release and of the deposit (the legend below the
map, off the flow). :func:`plot_section` draws a longitudinal section of the
terrain, the peak flow surface and the deposit between two points.

Result files store rows south first; here they are flipped once, before shading and
drawing, so row 0 of every image is the north edge.

The figures are :class:`matplotlib.figure.Figure` objects made without pyplot, so
drawing a map never changes the caller's matplotlib backend nor leaves figures open in
pyplot; show one in a notebook by returning it, or save it with ``path=``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAP_FIELDS", "plot_map", "plot_section"]

MAP_FIELDS = {
    "flow__thickness_max": ("YlGnBu", 1.0),
    "flow__speed_max": ("YlOrRd", 1.0),
    "flow__pressure_max": ("magma_r", 1e-3),
    "flow__arrival_time": ("viridis", 1.0),
    "deposit__thickness": ("YlOrBr", 1.0),
    "flow__thickness": ("YlGnBu", 1.0),
    "flow__speed": ("YlOrRd", 1.0),
    "flow__velocity_x": ("RdBu_r", 1.0),
    "flow__velocity_y": ("RdBu_r", 1.0),
}
"""Colour map and display scale of each field (pressure is shown in kPa)."""


def _dataset(result):
    if isinstance(result, str | Path):
        from runout.scene.results import open_result

        return open_result(result)
    return result


def _spacing(ds) -> tuple[float, float]:
    x, y = ds["x"].values, ds["y"].values
    dx = float(x[1] - x[0]) if x.size > 1 else 1.0
    dy = float(y[1] - y[0]) if y.size > 1 else dx
    return dx, dy


def _nice_length(target: float) -> float:
    if target <= 0:
        return 1.0
    exponent = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10**exponent <= target:
            return m * 10**exponent
    return 10**exponent


def _snapshot(var, time: float):
    """The snapshot of ``var`` nearest ``time``; an error outside the snapshots' times."""
    times = np.asarray(var["time"].values, dtype=float)
    if times.size == 0:
        raise ValueError(f"{var.name} has no snapshots")
    first, last = float(times.min()), float(times.max())
    slack = 1e-9 * max(1.0, abs(last))
    if not first - slack <= time <= last + slack:
        raise ValueError(
            f"time {time:g} s is outside the snapshots of {var.name}, which run from "
            f"t = {first:g} s to t = {last:g} s ({times.size} snapshots)"
        )
    return var.sel(time=time, method="nearest")


def _field_values(ds, field: str, time: float | None) -> tuple[NDArray, str]:
    if field not in ds:
        choices = [v for v in ds.data_vars if ds[v].dims[-2:] == ("y", "x")]
        raise KeyError(f"no field {field!r} in the result; it has: {', '.join(choices)}")
    var = ds[field]
    if "time" in var.dims:
        snap = var.isel(time=-1) if time is None else _snapshot(var, time)
        label = f"t = {float(snap['time']):.1f} s"
        return np.asarray(snap.values, dtype=float), label
    if time is not None:
        raise ValueError(f"{field} has no time dimension (it is a peak field); drop --time")
    return np.asarray(var.values, dtype=float), ""


SHADE_RANGE = (0.25, 1.0)
"""Grey levels of the hillshade: fully shadowed slopes to fully lit ones."""


def _hillshade(z: NDArray, dx: float, dy: float) -> NDArray:
    """Lambertian illumination of ``z`` (row 0 the north edge), light from the north-west.

    Unlike :meth:`matplotlib.colors.LightSource.hillshade`, the intensity is not stretched
    to the range of the map (which turns the steepest slope of a map black whatever its
    angle), but taken as it is, cos of the angle between the light and the bed normal,
    and mapped into :data:`SHADE_RANGE`: flat ground (the light 45° high) is 0.78 grey,
    a 31° slope facing east 0.51, one facing south-east 0.43, and a slope in full shadow
    0.25, never black.
    """
    from matplotlib.colors import LightSource
    from scipy import ndimage

    missing = ~np.isfinite(z)
    filled = z
    if missing.all():
        filled = np.zeros_like(z)
    elif missing.any():  # the nearest value: no artificial cliffs at the edge of the data
        index = ndimage.distance_transform_edt(missing, return_distances=False, return_indices=True)
        filled = z[tuple(index)]
    filled = np.asarray(filled, dtype=float)
    # row 0 is north: a step down the rows is a step south (-y)
    dz_dy = -np.gradient(filled, dy, axis=0) if z.shape[0] > 1 else np.zeros_like(filled)
    dz_dx = np.gradient(filled, dx, axis=1) if z.shape[1] > 1 else np.zeros_like(filled)
    normal = np.stack([-dz_dx, -dz_dy, np.ones_like(filled)], axis=-1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    light = LightSource(azdeg=315.0, altdeg=45.0).direction
    intensity = np.clip(normal @ light, 0.0, 1.0)
    low, high = SHADE_RANGE
    shade = low + (high - low) * intensity
    return np.where(np.isfinite(z), shade, np.nan)


WIDE_MAP = 0.4
"""Maps less high than this fraction of their width get a horizontal colour bar below."""


def _colour_bar(fig, ax, image, below: bool):
    """A colour bar in an inset of the map's axes, as long as the map is as drawn.

    Insets follow the axes' box after the equal aspect has shrunk it, so the bar matches
    the map's height (to its right) or width (below it, clear of the x axis labels).
    """
    if not below:
        return fig.colorbar(image, cax=ax.inset_axes((1.02, 0.0, 0.025, 1.0)))
    from matplotlib.transforms import ScaledTranslation, blended_transform_factory

    # x in axes fractions, y in inches from the bottom of the axes
    inches_from_bottom = fig.dpi_scale_trans + ScaledTranslation(0.0, 0.0, ax.transAxes)
    transform = blended_transform_factory(ax.transAxes, inches_from_bottom)
    cax = ax.inset_axes((0.0, -0.72, 1.0, 0.12), transform=transform)
    return fig.colorbar(image, cax=cax, orientation="horizontal")


def _north_arrow(ax) -> None:
    """A north arrow in the top right corner, its N beside it (never on the arrow)."""
    tip = (0.965, 0.96)
    ax.annotate(
        "",
        xy=tip,
        xycoords="axes fraction",
        xytext=(0.0, -24.0),
        textcoords="offset points",
        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5, "shrinkA": 0, "shrinkB": 0},
    )
    ax.annotate(
        "N",
        xy=tip,
        xycoords="axes fraction",
        xytext=(-12.0, -14.0),
        textcoords="offset points",
        ha="right",
        va="center",
        fontsize=11,
        fontweight="bold",
    )


def plot_map(
    result,
    field: str = "flow__thickness_max",
    *,
    time: float | None = None,
    path: str | Path | None = None,
    threshold: float | None = None,
    deposit_threshold: float = 0.2,
    title: str | None = None,
    dpi: int = 150,
):
    """Draw ``field`` over the hillshaded terrain, north up.

    Parameters
    ----------
    result : xarray.Dataset or path
        A result (from :func:`runout.run` or :func:`runout.open_result`), or its file.
    field : str
        A peak field (``flow__thickness_max``, ``flow__speed_max``, ``flow__pressure_max``,
        ``flow__arrival_time``, ``deposit__thickness``) or a snapshot field.
    time : float, optional
        For snapshot fields, the time (s): the nearest snapshot, within the times of the
        snapshots (a time before the first or after the last is an error). Default: the
        last snapshot.
    path : str or Path, optional
        Image file to write (format from the suffix).
    threshold : float, optional
        Values at or below it are not drawn. Default: the run's arrival threshold for
        thicknesses, 0 for the others; peak fields are drawn only where the flow arrived.
    deposit_threshold : float
        Thickness (m) of the deposit outline.
    title : str, optional
        Title; default the scene name and the field.
    dpi : int
        Resolution of the written image.

    Returns
    -------
    matplotlib.figure.Figure
        Made without pyplot (the caller's backend is left as it is).

    Raises
    ------
    KeyError
        If the result has no such field.
    ValueError
        If ``time`` is given for a field without snapshots, or lies outside the
        snapshots' times.
    """
    from matplotlib.colors import Normalize, PowerNorm
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    ds = _dataset(result)
    values, when = _field_values(ds, field, time)
    dx, dy = _spacing(ds)
    x, y = ds["x"].values, ds["y"].values
    z = np.asarray(ds["topographic__elevation"].values, dtype=float)
    cmap, scale = MAP_FIELDS.get(field, ("viridis", 1.0))
    units = ds[field].attrs.get("units", "")
    long_name = ds[field].attrs.get("long_name", field)
    if scale == 1e-3 and units == "Pa":
        units = "kPa"
    arrival = float(ds.attrs.get("run_arrival_threshold", 0.01))
    if threshold is None:
        threshold = arrival if field.endswith("thickness") or "thickness_" in field else 0.0
    hide = ~np.isfinite(values) | (values <= threshold)
    if field in ("flow__velocity_x", "flow__velocity_y"):
        hide = ~np.isfinite(values) | (values == 0.0)
    if "time" not in ds[field].dims and "flow__arrival_time" in ds:
        hide |= ~np.isfinite(ds["flow__arrival_time"].values)
    shown = np.ma.array(values * scale, mask=hide)

    extent = (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)
    width, height = extent[1] - extent[0], extent[3] - extent[2]
    thin = z.shape[0] <= 3
    aspect = 0.25 if thin else min(max(height / width, 0.05), 2.5)
    # a wide map gets its colour bar below it, a squarer one to its right
    below = aspect < WIDE_MAP
    fig_height = 2.0 + 8.0 * aspect if below else min(1.8 + 6.8 * aspect, 10.5)
    fig = Figure(figsize=(9.0, fig_height), layout="constrained")
    ax = fig.subplots()
    if below:  # spare height goes below the colour bar, between it and the legend
        ax.set_anchor("N")
    # north up: flip the south-first rows once, before shading (LightSource takes row 0 as
    # the north edge, so the light comes from the north-west) and for the images
    ax.imshow(
        _hillshade(np.flipud(z), dx, dy),
        cmap="gray",
        vmin=0.0,
        vmax=1.0,
        extent=extent,
        origin="upper",
        interpolation="nearest",
        aspect="auto" if thin else "equal",
    )
    # thicknesses span centimetres to metres: a square-root scale shows both
    norm = PowerNorm(0.5, vmin=0.0) if "thickness" in field else Normalize()
    image = ax.imshow(
        np.flipud(shown),
        cmap=cmap,
        norm=norm,
        extent=extent,
        origin="upper",
        interpolation="nearest",
        alpha=0.9,
        aspect="auto" if thin else "equal",
    )
    colorbar = _colour_bar(fig, ax, image, below)
    colorbar.set_label(f"{long_name} ({units})" if units else long_name)
    handles = []

    if "release__thickness" in ds and not thin:
        release = np.nan_to_num(ds["release__thickness"].values) > 0.0
        if release.any():
            ax.contour(x, y, release.astype(float), levels=[0.5], colors="k", linewidths=1.2)
            handles.append(Line2D([], [], color="k", lw=1.2, label="release"))
    if "deposit__thickness" in ds and not thin:
        deposit = np.nan_to_num(ds["deposit__thickness"].values) > deposit_threshold
        if deposit.any():
            ax.contour(
                x,
                y,
                deposit.astype(float),
                levels=[0.5],
                colors="w",
                linewidths=1.0,
                linestyles="--",
            )
            handles.append(
                Line2D(
                    [], [], color="w", lw=1.0, ls="--", label=f"deposit > {deposit_threshold:g} m"
                )
            )
    if handles:  # below the map, outside it: it never hides the flow
        legend = fig.legend(
            handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8
        )
        legend.get_frame().set_facecolor("0.6")
    bar = _nice_length(width / 5.0)
    label = f"{bar / 1000:g} km" if bar >= 1000 else f"{bar:g} m"
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData,
            bar,
            label,
            "lower left",
            pad=0.4,
            color="k",
            frameon=True,
            size_vertical=height / 150.0,
        )
    )
    _north_arrow(ax)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    name = ds.attrs.get("title", "")
    ax.set_title(
        title if title is not None else " — ".join(p for p in (name, long_name, when) if p)
    )
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.1)  # the inset bar too
    return fig


def _map_extent(ds) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of the cells around the nodes: what a map shows."""
    dx, dy = _spacing(ds)
    x, y = ds["x"].values, ds["y"].values
    return (
        float(np.min(x)) - abs(dx) / 2,
        float(np.max(x)) + abs(dx) / 2,
        float(np.min(y)) - abs(dy) / 2,
        float(np.max(y)) + abs(dy) / 2,
    )


def _check_inside(ds, start: tuple[float, float], end: tuple[float, float]) -> None:
    """Refuse a section whose end points lie outside the grid's cells (the map's extent)."""
    xmin, xmax, ymin, ymax = _map_extent(ds)
    slack = 1e-9 * max(1.0, abs(xmax) + abs(ymax))
    outside = [
        f"({px:g}, {py:g})"
        for px, py in (start, end)
        if not (xmin - slack <= px <= xmax + slack and ymin - slack <= py <= ymax + slack)
    ]
    if outside:
        raise ValueError(
            f"the section's end point{'s' if len(outside) > 1 else ''} {' and '.join(outside)} "
            f"{'lie' if len(outside) > 1 else 'lies'} outside the grid, which spans "
            f"x {xmin:g} to {xmax:g} m and y {ymin:g} to {ymax:g} m (the edges of its cells, "
            "as the map shows them)"
        )


def _sampler(ds, values):
    from scipy.interpolate import RegularGridInterpolator

    return RegularGridInterpolator(
        (ds["y"].values, ds["x"].values), values, bounds_error=False, fill_value=np.nan
    )


def plot_section(
    result,
    start: tuple[float, float],
    end: tuple[float, float],
    *,
    time: float | None = None,
    path: str | Path | None = None,
    dpi: int = 150,
):
    """A longitudinal section from ``start`` to ``end``: terrain, peak flow and deposit.

    The bed-normal thicknesses are drawn vertically as ``h / cos θ`` (θ the local slope),
    above the terrain in the upper panel and as thicknesses in the lower panel.

    Parameters
    ----------
    result : xarray.Dataset or path
        A result or its file.
    start, end : (float, float)
        End points of the section (map coordinates, m), both on the grid (within the
        edges of its cells, the extent of :func:`plot_map`); a point outside it is an
        error.
    time : float, optional
        Also draw the flow thickness of the snapshot nearest this time (s), which must
        lie between the first and the last snapshot.
    path : str or Path, optional
        Image file to write.
    dpi : int
        Resolution of the written image.

    Returns
    -------
    matplotlib.figure.Figure
        Made without pyplot (the caller's backend is left as it is).

    Raises
    ------
    ValueError
        If an end point lies outside the grid, the two coincide, or ``time`` lies
        outside the snapshots' times.
    KeyError
        If ``time`` is given and the result has no ``flow__thickness`` snapshots.
    """
    from matplotlib.figure import Figure

    ds = _dataset(result)
    dx, dy = _spacing(ds)
    z = np.asarray(ds["topographic__elevation"].values, dtype=float)
    length = math.hypot(end[0] - start[0], end[1] - start[1])
    if length <= 0.0:
        raise ValueError("the section's start and end points are the same")
    _check_inside(ds, start, end)
    n = max(int(length / (0.5 * min(dx, dy))) + 1, 50)
    s = np.linspace(0.0, length, n)
    px = start[0] + (end[0] - start[0]) * s / length
    py = start[1] + (end[1] - start[1]) * s / length
    # within the outer half cell, the values of the outermost nodes
    x, y = ds["x"].values, ds["y"].values
    points = np.column_stack([np.clip(py, np.min(y), np.max(y)), np.clip(px, np.min(x), np.max(x))])
    zs = _sampler(ds, z)(points)
    if np.isnan(zs).all():
        raise ValueError("the section lies outside the terrain")
    if z.shape[0] > 1:
        gy, gx = np.gradient(np.nan_to_num(z, nan=np.nanmean(z)), dy, dx)
    else:
        gy, gx = np.zeros_like(z), np.gradient(z, dx, axis=1)
    secant = _sampler(ds, np.sqrt(1.0 + gx**2 + gy**2))(points)  # 1 / cos θ
    curves = {}
    for name, label in (("flow__thickness_max", "peak flow"), ("deposit__thickness", "deposit")):
        if name in ds:
            curves[label] = _sampler(ds, np.nan_to_num(ds[name].values))(points) * secant
    if time is not None:
        if "flow__thickness" not in ds:
            raise KeyError("the result has no flow__thickness snapshots")
        snap = _snapshot(ds["flow__thickness"], time)
        label = f"flow at t = {float(snap['time']):.1f} s"
        curves[label] = _sampler(ds, np.nan_to_num(snap.values))(points) * secant
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    base = np.nanmin(zs) - 0.05 * (np.nanmax(zs) - np.nanmin(zs) + 1.0)
    top.fill_between(s, base, zs, color="0.8", label="terrain")
    top.plot(s, zs, color="0.3", lw=1.0)
    colours = {"peak flow": "tab:blue", "deposit": "tab:brown"}
    for label, h in curves.items():
        colour = colours.get(label, "tab:red")
        top.plot(s, np.where(h > 0, zs + h, np.nan), color=colour, lw=1.2, label=label)
        bottom.plot(s, h, color=colour, lw=1.2, label=label)
    top.set_ylabel("elevation (m)")
    top.legend(loc="upper right", fontsize=8)
    top.set_title(
        f"section ({start[0]:.0f}, {start[1]:.0f}) → ({end[0]:.0f}, {end[1]:.0f}), {length:.0f} m"
    )
    bottom.set_xlabel("distance along the section (m)")
    bottom.set_ylabel("thickness, vertical (m)")
    bottom.legend(loc="upper right", fontsize=8)
    for a in (top, bottom):
        a.grid(alpha=0.3)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
    return fig
