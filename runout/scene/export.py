"""Export of a result's peak fields as GIS rasters (ESRI ASCII, or GeoTIFF with the geo extra)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from runout.fields import EXPORTABLE_FIELDS
from runout.scene.raster import Raster, write_raster

__all__ = ["EXPORTABLE", "check_fields", "export_rasters", "exportable_fields", "field_raster"]

EXPORTABLE = EXPORTABLE_FIELDS
"""Fields a result exports as rasters (:data:`runout.fields.EXPORTABLE_FIELDS`)."""


def exportable_fields(ds) -> list[str]:
    """The fields of a result that export as rasters: those without a time dimension."""
    return [str(name) for name, var in ds.data_vars.items() if var.dims == ("y", "x")]


def check_fields(ds, fields: Sequence[str]) -> None:
    """Check that every name in ``fields`` is a field of ``ds`` that exports as a raster.

    Raises
    ------
    ValueError
        Naming the first field that cannot be exported, why, and the fields that can.
    """
    can = exportable_fields(ds)
    for name in fields:
        if name in can:
            continue
        listed = f"the fields that can be exported are: {', '.join(can)}"
        if name not in ds:
            raise ValueError(f"no field {name!r} in the result; {listed}")
        dims = ", ".join(map(str, ds[name].dims))
        why = (
            "it is a snapshot field, one map per output time"
            if "time" in ds[name].dims and ds[name].dims[-2:] == ("y", "x")
            else "it is not a map of the grid"
        )
        raise ValueError(f"cannot export {name!r} ({dims}) as a raster: {why}; {listed}")


def field_raster(ds, field: str) -> Raster:
    """A field of a result (without a time dimension) as a :class:`Raster` (south row first)."""
    var = ds[field]
    if var.dims != ("y", "x"):
        raise ValueError(f"{field} has dimensions {var.dims}; only (y, x) fields export as rasters")
    x, y = ds["x"].values, ds["y"].values
    dx = float(x[1] - x[0])
    if y.size > 1 and not np.isclose(float(y[1] - y[0]), dx, rtol=1e-9):
        raise ValueError("rasters need square cells; this result's x and y spacings differ")
    crs = ds["crs"].attrs.get("crs_wkt") if "crs" in ds else None
    return Raster(np.asarray(var.values, dtype=float), dx, (float(x[0]), float(y[0])), crs)


def export_rasters(
    ds,
    folder: str | Path,
    fields: Sequence[str] = EXPORTABLE[:5],
    *,
    fmt: str = "asc",
    stem: str = "",
) -> list[Path]:
    """Write fields of a result as rasters ``<folder>/<stem><field>.<fmt>``.

    Parameters
    ----------
    ds : xarray.Dataset
        A result.
    folder : str or Path
        Where to write (created if needed).
    fields : sequence of str
        Fields without a time dimension (default: the peak fields and the deposit;
        :func:`exportable_fields` lists those of a result).
    fmt : {"asc", "tif"}
        ESRI ASCII, or GeoTIFF (needs rasterio: ``pip install 'runout[geo]'``).
    stem : str
        Prefix of the file names.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ValueError
        For an unknown format, or a field that the result does not have or that has a
        time dimension (the message lists the fields that can be exported); nothing is
        written then.
    """
    if fmt not in ("asc", "tif"):
        raise ValueError(f"fmt must be 'asc' or 'tif', got {fmt!r}")
    check_fields(ds, fields)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [write_raster(folder / f"{stem}{name}.{fmt}", field_raster(ds, name)) for name in fields]
