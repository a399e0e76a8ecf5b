"""Raster files in and out: ESRI ASCII grids (landlab's reader) and GeoTIFF (rasterio, optional).

A :class:`Raster` holds node values south row first, as landlab does, with NaN where
the file has no data, and the map coordinates of the south-west node (a cell centre of
the file). Images and GeoTIFFs are north row first: the flips happen here and in
:mod:`runout.scene.maps`, nowhere else.
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "GEOTIFF_SUFFIXES",
    "Raster",
    "RasterError",
    "crs_to_wkt",
    "read_raster",
    "require_rasterio",
    "write_esri_ascii",
    "write_geotiff",
    "write_raster",
]

GEOTIFF_SUFFIXES = (".tif", ".tiff")
ESRI_NODATA = -9999.0


class RasterError(ValueError):
    """A raster file that cannot be read (the message names the file and the problem)."""


@dataclass(frozen=True)
class Raster:
    """Values on a regular grid of square cells.

    Attributes
    ----------
    values : ndarray, shape (nrows, ncols)
        Values at the cell centres (the grid's nodes), row 0 the southernmost, NaN where
        there is no data.
    spacing : float
        Cell size (m).
    xy_of_lower_left : (float, float)
        Map coordinates of the south-west cell centre.
    crs_wkt : str or None
        Coordinate reference system as WKT, when the file carries one.
    """

    values: NDArray[np.float64]
    spacing: float
    xy_of_lower_left: tuple[float, float]
    crs_wkt: str | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(nrows, ncols)``."""
        return self.values.shape  # type: ignore[return-value]

    @property
    def x(self) -> NDArray[np.float64]:
        """Map x of the columns (m)."""
        return self.xy_of_lower_left[0] + self.spacing * np.arange(self.shape[1])

    @property
    def y(self) -> NDArray[np.float64]:
        """Map y of the rows, south first (m)."""
        return self.xy_of_lower_left[1] + self.spacing * np.arange(self.shape[0])

    def same_geometry(self, other: Raster, rtol: float = 1e-9) -> bool:
        """Whether ``other`` has the same shape, cell size and position."""
        if self.shape != other.shape:
            return False
        tol = rtol * max(1.0, abs(self.spacing)) + 1e-6 * self.spacing
        return (
            abs(self.spacing - other.spacing) <= rtol * self.spacing
            and abs(self.xy_of_lower_left[0] - other.xy_of_lower_left[0]) <= tol
            and abs(self.xy_of_lower_left[1] - other.xy_of_lower_left[1]) <= tol
        )

    def describe_geometry(self) -> str:
        """``nrows x ncols, cell size, lower-left centre`` for messages."""
        x0, y0 = self.xy_of_lower_left
        return (
            f"{self.shape[0]} rows x {self.shape[1]} columns of {self.spacing:g} m, "
            f"lower-left cell centre ({x0:.3f}, {y0:.3f})"
        )


def require_rasterio(what: str = "GeoTIFF files"):
    """Import rasterio or raise an ImportError saying how to get it."""
    try:
        import rasterio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            f"{what} need rasterio, which the 'geo' extra installs: pip install 'runout[geo]'"
        ) from exc
    return rasterio


def crs_to_wkt(text: str, strict: bool = False) -> str | None:
    """WKT of a CRS given as ``"EPSG:31287"``, WKT or PROJ text.

    ``None`` without rasterio, or (unless ``strict``) when the text is not a CRS.
    PROJ's own complaint about a bad CRS is kept off stderr (inside a rasterio
    environment GDAL reports errors to rasterio, not to the terminal): the caller's
    message says what went wrong.
    """
    try:
        import rasterio
        from rasterio.crs import CRS
        from rasterio.errors import CRSError
    except ImportError:
        return None
    try:
        with rasterio.Env():
            return CRS.from_user_input(text).to_wkt()
    except CRSError:
        if strict:
            raise ValueError(f"not a coordinate reference system: {text!r}") from None
        return None


def _read_esri_ascii(path: Path) -> Raster:
    from landlab.io import esri_ascii

    with open(path, encoding="utf-8", errors="strict") as stream:
        header_lines = []
        for line in stream:
            words = line.split()
            if not words or not words[0][0].isalpha():
                break
            header_lines.append(line)
        if not header_lines:
            raise RasterError(f"{path}: not an ESRI ASCII grid (no header)")
        info = esri_ascii.parse("".join(header_lines))
        stream.seek(0)
        grid = esri_ascii.load(stream, at="node", name="values")
    values = grid.at_node["values"].reshape(grid.shape).astype(float)
    nodata = info.get("nodata_value")
    if nodata is not None:
        values[values == float(nodata)] = np.nan
    values[~np.isfinite(values)] = np.nan
    crs = None
    prj = path.with_suffix(".prj")
    if prj.is_file():
        text = prj.read_text(errors="replace").strip()
        crs = crs_to_wkt(text) or text or None
    return Raster(values, float(grid.dx), tuple(map(float, grid.xy_of_lower_left)), crs)


def _read_geotiff(path: Path) -> Raster:
    rasterio = require_rasterio()
    with rasterio.open(path) as src:
        t = src.transform
        if t.b != 0.0 or t.d != 0.0:
            raise RasterError(f"{path}: rotated rasters are not supported")
        if not (t.a > 0.0 and t.e < 0.0):
            raise RasterError(f"{path}: expected a north-up raster (positive x, negative y step)")
        if not math.isclose(t.a, -t.e, rel_tol=1e-9):
            raise RasterError(f"{path}: cells must be square, got {t.a:g} x {-t.e:g}")
        band = src.read(1, masked=True).astype(float)
        values = np.flipud(band.filled(np.nan))
        crs = src.crs.to_wkt() if src.crs else None
        x0 = t.c + 0.5 * t.a
        y0 = t.f + t.e * (src.height - 0.5)
    values[~np.isfinite(values)] = np.nan
    return Raster(values, float(t.a), (float(x0), float(y0)), crs)


def read_raster(path: str | Path) -> Raster:
    """Read an ESRI ASCII grid (``.asc``, ``.txt``) or a GeoTIFF (``.tif``; needs rasterio).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    Raster

    Raises
    ------
    RasterError
        If the file is not a readable raster (bad header, wrong number of values, ...).
    FileNotFoundError
        If it does not exist.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    cached = _READ.pop(key, None)
    if cached is None:
        cached = _read_file(path)
    _READ[key] = cached  # the most recent last
    while len(_READ) > _READ_KEEP:
        _READ.pop(next(iter(_READ)))
    return dataclasses.replace(cached, values=cached.values.copy())


_READ_KEEP = 4
_READ: dict[tuple[str, int, int], Raster] = {}
"""The rasters read last (by resolved path, modification time and size; at most
``_READ_KEEP``): a process that runs many scenarios on one DEM (an ensemble's worker)
parses the file once; every caller gets its own copy of the values."""


def _read_file(path: Path) -> Raster:
    try:
        if path.suffix.lower() in GEOTIFF_SUFFIXES:
            raster = _read_geotiff(path)
        else:
            raster = _read_esri_ascii(path)
    except (RasterError, ImportError):
        raise
    except Exception as exc:
        raise RasterError(
            f"{path}: cannot read it as a raster ({type(exc).__name__}: {exc})"
        ) from exc
    if raster.shape[0] < 1 or raster.shape[1] < 1:
        raise RasterError(f"{path}: empty raster")
    return raster


def write_esri_ascii(path: str | Path, raster: Raster, nodata: float = ESRI_NODATA) -> Path:
    """Write an ESRI ASCII grid (``XLLCENTER`` header, north row first, NaN as ``nodata``).

    Values are written with 17 significant digits, so a grid read, written and read
    again is identical. A ``.prj`` file with the WKT is written next to it when the
    raster has a CRS.
    """
    path = Path(path)
    values = np.where(np.isfinite(raster.values), raster.values, nodata)
    x0, y0 = (float(v) for v in raster.xy_of_lower_left)
    buffer = io.StringIO()
    buffer.write(
        f"NCOLS {raster.shape[1]}\nNROWS {raster.shape[0]}\n"
        f"XLLCENTER {x0!r}\nYLLCENTER {y0!r}\nCELLSIZE {float(raster.spacing)!r}\n"
        f"NODATA_VALUE {float(nodata)!r}\n"
    )
    np.savetxt(buffer, np.flipud(values), fmt="%.17g")
    path.write_text(buffer.getvalue())
    if raster.crs_wkt:
        path.with_suffix(".prj").write_text(raster.crs_wkt)
    return path


def write_geotiff(path: str | Path, raster: Raster) -> Path:
    """Write a single-band float32 GeoTIFF, north row first, NaN as nodata (needs rasterio)."""
    rasterio = require_rasterio()
    from rasterio.crs import CRS
    from rasterio.transform import Affine

    path = Path(path)
    x0, y0 = raster.xy_of_lower_left
    s = raster.spacing
    transform = Affine(s, 0.0, x0 - 0.5 * s, 0.0, -s, y0 + (raster.shape[0] - 0.5) * s)
    crs = CRS.from_wkt(raster.crs_wkt) if raster.crs_wkt else None
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=raster.shape[0],
        width=raster.shape[1],
        count=1,
        dtype="float32",
        crs=crs,
        transform=transform,
        nodata=np.nan,
        compress="deflate",
    ) as dst:
        dst.write(np.flipud(raster.values).astype(np.float32), 1)
    return path


def write_raster(path: str | Path, raster: Raster) -> Path:
    """Write ``raster`` as GeoTIFF or ESRI ASCII, by the file's suffix."""
    path = Path(path)
    if path.suffix.lower() in GEOTIFF_SUFFIXES:
        return write_geotiff(path, raster)
    return write_esri_ascii(path, raster)
