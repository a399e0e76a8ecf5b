"""``runout info``: a readable account of what a result file (or a raster) holds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from runout.scene.summary import RunSummary, format_summary

__all__ = ["describe_raster", "describe_result"]


def _coordinate(value: float) -> str:
    """A map coordinate to the millimetre, without trailing zeros."""
    return f"{value:.3f}".rstrip("0").rstrip(".")


def describe_raster(path: str | Path) -> str:
    """Describe a raster (a DEM, say): size, cell size, extent, value range, CRS.

    Parameters
    ----------
    path : str or Path
        An ESRI ASCII grid or a GeoTIFF.

    Returns
    -------
    str

    Raises
    ------
    runout.scene.raster.RasterError, FileNotFoundError, ImportError
        As :func:`runout.scene.raster.read_raster`.
    """
    from runout.scene.raster import read_raster

    path = Path(path)
    raster = read_raster(path)
    rows, cols = raster.shape
    half = raster.spacing / 2
    x, y = raster.x, raster.y
    values = raster.values
    missing = int(np.count_nonzero(~np.isfinite(values)))
    if missing == values.size:
        values_line = "no data at all"
    else:
        values_line = f"{np.nanmin(values):g} to {np.nanmax(values):g} m"
    crs = "not known"
    if raster.crs_wkt:
        wkt = raster.crs_wkt
        crs = wkt.split('"')[1] if '"' in wkt else wkt[:60]
    lines = [
        f"{path}  ({path.stat().st_size / 1e6:.1f} MB): a raster, not a result file "
        "(runout info describes the .nc files that runout run writes)",
        f"grid         {rows} rows x {cols} columns, cells of {raster.spacing:g} m",
        f"extent       x {_coordinate(x[0] - half)} to {_coordinate(x[-1] + half)} m, "
        f"y {_coordinate(y[0] - half)} to {_coordinate(y[-1] + half)} m (cell edges)",
        f"values       elevation {values_line}"
        + (f"; {missing} cell{'s' if missing != 1 else ''} without data" if missing else ""),
        f"crs          {crs}",
        f'to run on it: a scene with [terrain] path = "{path.name}" (see runout examples, '
        "dem_file)",
    ]
    return "\n".join(lines)


def describe_result(ds, path: Path | None = None) -> str:
    """Describe a result: grid, CRS, snapshots, variables, run settings, summary.

    Parameters
    ----------
    ds : xarray.Dataset
        An opened result file.
    path : Path, optional
        Its file, for the heading.
    """
    a = ds.attrs
    x, y = ds["x"].values, ds["y"].values
    dx = float(x[1] - x[0]) if x.size > 1 else float("nan")
    dy = float(y[1] - y[0]) if y.size > 1 else dx
    lines = []
    if path is not None:
        lines.append(f"{path}  ({path.stat().st_size / 1e6:.1f} MB)")
    lines.append(
        f"scene        {a.get('title', '?')}" + (f" — {a['summary']}" if "summary" in a else "")
    )
    lines.append(f"status       {a.get('status', '?')}")
    lines.append(
        f"grid         {y.size} rows x {x.size} columns, spacing {dx:g} m"
        + (f" x {dy:g} m" if not np.isclose(dx, dy) else "")
        + f"; x {x[0]:.2f} to {x[-1]:.2f}, y {y[0]:.2f} to {y[-1]:.2f} (node centres, y ascending)"
    )
    crs = a.get("crs")
    if "crs" in ds.variables:
        wkt = ds["crs"].attrs.get("crs_wkt", "")
        name = wkt.split('"')[1] if '"' in wkt else wkt[:60]
        lines.append(f"crs          {crs or name}")
    else:
        lines.append(f"crs          {crs or 'not known'}")
    if "time" in ds.dims and ds.sizes["time"]:
        t = ds["time"].values
        lines.append(f"snapshots    {t.size}, t = {t[0]:g} to {t[-1]:g} s")
    else:
        lines.append("snapshots    none")
    if "rheology" in a:
        params = json.loads(a.get("rheology_parameters", "{}"))
        text = ", ".join(f"{k} = {v:g}" for k, v in params.items())
        lines.append(f"rheology     {a['rheology']} ({text})")
    settings = [
        f"{k[4:]} = {a[k]}"
        for k in (
            "run_end_time",
            "run_output_interval",
            "run_cfl",
            "run_order",
            "run_arrival_threshold",
        )
        if k in a
    ]
    if settings:
        lines.append("run          " + ", ".join(settings))
    for key, label in (
        ("runout_version", "runout"),
        ("config_hash", "config hash"),
        ("date_created", "created"),
        ("scene_file", "scene file"),
    ):
        if key in a:
            lines.append(f"{label:<12} {a[key]}")
    lines.append("variables")
    for name, var in ds.data_vars.items():
        if name == "crs":
            continue
        units = var.attrs.get("units", "")
        dims = ", ".join(var.dims)
        lines.append(f"  {name:<24} ({dims}) {units:<6} {var.attrs.get('long_name', '')}")
    summary = RunSummary.from_attrs(a)
    if summary is not None:
        lines.append("summary")
        lines.extend("  " + line for line in format_summary(summary).splitlines())
    return "\n".join(lines)
