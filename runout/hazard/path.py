"""Runout along a thalweg path, as AvaFrame's AIMEC measures it.

Every cell of a result is placed on the path: its along-path coordinate ``s`` (the
distance along the polyline, measured horizontally from its first point, of the
closest point of the path) and its offset ``d`` from the path. The cells within
``width / 2`` of the path form the cross-sections; in bins of ``s`` one cell long,
the cross-section maximum of a peak field gives its profile along the path, and the
runout coordinate is the largest ``s`` whose cross-section maximum exceeds the
threshold.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["PathProfile", "along_path", "read_path"]


@dataclass(frozen=True)
class PathProfile:
    """A peak field along a path.

    Attributes
    ----------
    s : ndarray
        Along-path coordinates of the bin centres (m, horizontal, from the first point).
    maximum : ndarray
        Cross-section maximum of the field in each bin (NaN where no cell lies).
    runout : float
        The largest ``s`` (bin end) whose cross-section maximum exceeds the threshold;
        NaN if none does.
    x, y : ndarray
        Map position of each bin centre on the path.
    field, threshold, width : str, float, float
        What was measured.
    """

    s: NDArray[np.float64]
    maximum: NDArray[np.float64]
    runout: float
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    field: str
    threshold: float
    width: float


def read_path(path: str | Path) -> NDArray[np.float64]:
    """The first polyline of a JSON file of ``lines`` (or ``[[x, y], ...]``), (n, 2)."""
    doc = json.loads(Path(path).read_text())
    line = doc["lines"][0] if isinstance(doc, dict) else doc
    points = np.asarray(line, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise ValueError(f"{path}: a path needs at least two [x, y] points")
    return points


def _project(px, py, line):
    """Along-path coordinate and distance to the path of points ``(px, py)``."""
    a, b = line[:-1], line[1:]
    seg = b - a
    length = np.hypot(seg[:, 0], seg[:, 1])
    if np.any(length <= 0.0):
        raise ValueError("a path must not repeat a point")
    start = np.concatenate([[0.0], np.cumsum(length)])[:-1]
    best_d = np.full(px.shape, np.inf)
    best_s = np.zeros(px.shape)
    for k in range(len(seg)):
        t = ((px - a[k, 0]) * seg[k, 0] + (py - a[k, 1]) * seg[k, 1]) / length[k] ** 2
        t = np.clip(t, 0.0, 1.0)
        d = np.hypot(px - (a[k, 0] + t * seg[k, 0]), py - (a[k, 1] + t * seg[k, 1]))
        closer = d < best_d
        best_d[closer] = d[closer]
        best_s[closer] = start[k] + t[closer] * length[k]
    return best_s, best_d, float(length.sum())


def along_path(
    ds,
    path: Sequence[Sequence[float]] | NDArray | str | Path,
    field: str = "flow__pressure_max",
    threshold: float = 1e3,
    width: float = 600.0,
    spacing: float | None = None,
) -> PathProfile:
    """The cross-section maximum of a peak field along a path, and the runout there.

    Parameters
    ----------
    ds : xarray.Dataset
        A result (``x``, ``y`` coordinates and the field without a time dimension).
    path : (n, 2) points, or a JSON file of lines
        The thalweg, from the top down.
    field : str
        A peak field (``flow__pressure_max``, ``flow__thickness_max``, ...).
    threshold : float
        The runout is where the cross-section maximum last exceeds this (strictly).
    width : float
        Width (m) of the cross-sections (AIMEC's default domain width, 600 m).
    spacing : float, optional
        Bin length along the path (m); default the grid spacing.

    Returns
    -------
    PathProfile
    """
    line = read_path(path) if isinstance(path, str | Path) else np.asarray(path, dtype=float)
    if line.ndim != 2 or line.shape[1] != 2 or len(line) < 2:
        raise ValueError("path: at least two [x, y] points")
    if not width > 0.0:
        raise ValueError(f"width must be > 0 m, got {width!r}")
    if field not in ds or "time" in ds[field].dims:
        raise ValueError(f"{field!r} is not a peak field of this result")
    x, y = ds["x"].values, ds["y"].values
    step = float(spacing) if spacing else float(abs(x[1] - x[0]))
    X, Y = np.meshgrid(x, y)
    values = ds[field].values
    s, d, total = _project(X.ravel(), Y.ravel(), line)
    inside = d <= 0.5 * width
    nbins = max(1, int(np.ceil(total / step)))
    bins = np.minimum((s / step).astype(np.int64), nbins - 1)
    maximum = np.full(nbins, np.nan)
    v = values.ravel()
    keep = inside & np.isfinite(v)
    np.fmax.at(maximum, bins[keep], v[keep])
    centres = (np.arange(nbins) + 0.5) * step
    over = np.flatnonzero(maximum > threshold)
    runout = float(min((over[-1] + 1) * step, total)) if over.size else float("nan")
    cx, cy = _point_at(line, np.minimum(centres, total))
    return PathProfile(centres, maximum, runout, cx, cy, field, float(threshold), float(width))


def _point_at(line, s):
    """Map points at along-path coordinates ``s``."""
    seg = np.diff(line, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    return np.interp(s, cum, line[:, 0]), np.interp(s, cum, line[:, 1])
