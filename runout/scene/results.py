"""Result files: CF-1.8 netCDF written as the run goes, read back with xarray.

Layout of a result file (see also ``runout info``):

* dimensions ``time`` (unlimited), ``y``, ``x``; coordinates at the node positions in
  map units. ``y`` is **ascending** (south first, as landlab stores rows), which CF
  allows and GDAL/QGIS read correctly; every image and GeoTIFF runout writes is
  flipped to north-up.
* ``topographic__elevation`` and ``release__thickness`` (y, x); the snapshot fields
  chosen in ``[output] fields`` (time, y, x), one chunk per time step, zlib-compressed;
  the peak fields ``flow__thickness_max``, ``flow__speed_max``, ``flow__pressure_max``,
  ``flow__arrival_time`` and ``deposit__thickness`` (y, x); the mass-balance record
  ``volume_*`` (time). Nodes without data in the DEM are NaN.
* ``crs`` (grid mapping with ``crs_wkt`` and ``spatial_ref``) when the CRS is known.
* global attributes: ``Conventions``, the scene text, a hash of the resolved
  configuration, the rheology and its parameters, the package version, the run time,
  the run ``status`` and its summary.

:class:`ResultWriter` appends one snapshot at a time and syncs the file after each, and
writes the peak fields at every snapshot too, so a run that crashes or is interrupted
leaves a valid file holding everything up to that moment; only one snapshot is ever
held in memory.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from runout.fields import FIELDS, PEAK_FIELDS, cf_attributes

__all__ = ["FIELD_ATTRS", "MASS_BALANCE", "ResultWriter", "open_result"]

FIELD_ATTRS: dict[str, dict[str, str]] = {name: cf_attributes(name) for name in FIELDS}
"""CF attributes of the fields of a result file (from :data:`runout.fields.FIELDS`)."""

PEAKS = tuple(name for name in PEAK_FIELDS if name != "deposit__thickness")

MASS_BALANCE = {
    "volume_in_domain": ("in_domain", "volume of material in the domain"),
    "volume_moving": (None, "volume of material in motion"),
    "volume_released": ("released", "volume released at the start"),
    "volume_inflow": ("inflow", "volume delivered by inflow hydrographs so far"),
    "volume_outflow": ("outflow", "volume that left through open boundaries so far"),
    "volume_entrained": ("entrained", "volume entrained from the bed so far"),
    "volume_imbalance": (
        "imbalance",
        "mass-balance error: in_domain - (released + inflow + entrained - outflow)",
    ),
}
"""Mass-balance variables (time series, m³): name → (key of ``flow.mass_balance()``, long name)."""


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _attr(value: Any):
    """A netCDF-storable attribute value."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | float | str | np.number):
        return value
    return json.dumps(value, default=str)


ZONE_SUMMARIES = {
    "particles": ("1", "number of grains in the zone"),
    "solid_volume": ("m3", "solid volume of the zone's grains"),
    "kinetic_energy": ("J", "kinetic energy of the zone's grains (translation and rotation)"),
    "pending_volume": ("m3", "bulk volume captured by the zone and not yet born as grains"),
}
"""The per-zone summaries a coupled run's result holds over time (``zone__*``)."""


class ResultWriter:
    """Stream a run into a CF netCDF file with netCDF4.

    Parameters
    ----------
    path : str or Path
        The file (overwritten).
    grid : landlab.RasterModelGrid
        The run's grid; fields are read from ``grid.at_node``.
    nodata : ndarray of bool
        At-node: no data in the DEM (written as NaN).
    fields : sequence of str
        Snapshot fields (at-node names).
    crs_wkt : str, optional
        The CRS, written as the ``crs`` grid mapping.
    attrs : mapping, optional
        Global attributes (non-scalar values stored as JSON text).
    precision : {"double", "single"}
        Floating-point type of the fields.
    compression : int
        zlib level 0–9 (0: none).
    """

    def __init__(
        self,
        path: str | Path,
        grid,
        nodata: NDArray[np.bool_],
        fields: tuple[str, ...] = ("flow__thickness", "flow__speed"),
        *,
        crs_wkt: str | None = None,
        attrs: Mapping[str, Any] | None = None,
        precision: str = "double",
        compression: int = 4,
    ):
        import netCDF4

        self.path = Path(path)
        self.grid = grid
        self.shape = grid.shape
        self.mask = np.asarray(nodata, dtype=bool).reshape(self.shape)
        self.fields = tuple(fields)
        self.dtype = "f8" if precision == "double" else "f4"
        self._opts = {"zlib": compression > 0, "complevel": max(compression, 1), "shuffle": True}
        self.count = 0
        self.last_time: float | None = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.nc = netCDF4.Dataset(self.path, "w", format="NETCDF4")
        nc = self.nc
        ny, nx = self.shape
        nc.createDimension("time", None)
        nc.createDimension("y", ny)
        nc.createDimension("x", nx)
        x = nc.createVariable("x", "f8", ("x",))
        x[:] = grid.x_of_node[:nx]
        x.setncatts(
            {
                "units": "m",
                "long_name": "x coordinate (easting)",
                "axis": "X",
                "standard_name": "projection_x_coordinate",
            }
        )
        y = nc.createVariable("y", "f8", ("y",))
        y[:] = grid.y_of_node[::nx]
        y.setncatts(
            {
                "units": "m",
                "long_name": "y coordinate (northing)",
                "axis": "Y",
                "standard_name": "projection_y_coordinate",
                "comment": "ascending: row 0 is the southernmost",
            }
        )
        t = nc.createVariable("time", "f8", ("time",))
        t.setncatts({"units": "s", "long_name": "time since release", "axis": "T"})
        self.grid_mapping = None
        if crs_wkt:
            crs = nc.createVariable("crs", "i4")
            crs.setncatts(_grid_mapping_attrs(crs_wkt))
            self.grid_mapping = "crs"
        for name in self.fields:
            self._variable(name, ("time", "y", "x"), chunks=(1, ny, nx))
        for name in (*PEAKS, "deposit__thickness"):
            self._variable(name, ("y", "x"))
        for name, (_, long_name) in MASS_BALANCE.items():
            v = nc.createVariable(name, "f8", ("time",), fill_value=np.nan)
            v.setncatts({"units": "m3", "long_name": long_name})
        self._static("topographic__elevation", grid.at_node["topographic__elevation"])
        if "flow__thickness" in grid.at_node:
            self._static("release__thickness", grid.at_node["flow__thickness"])
        self.nc["deposit__thickness"].setncattr(
            "comment", "written when the run ends; NaN in the file of an interrupted run"
        )
        nc.setncatts({"Conventions": "CF-1.8", "status": "running", "date_created": _now()})
        if attrs:
            self.set_attrs(attrs)
        nc.sync()

    # -- variables ------------------------------------------------------------------------
    def _variable(self, name, dims, chunks=None):
        v = self.nc.createVariable(
            name, self.dtype, dims, fill_value=np.nan, chunksizes=chunks, **self._opts
        )
        v.setncatts(FIELD_ATTRS.get(name, {"long_name": name}))
        if self.grid_mapping:
            v.setncattr("grid_mapping", self.grid_mapping)
        return v

    def _values(self, values) -> NDArray:
        a = np.array(values, dtype=float).reshape(self.shape)
        a[self.mask] = np.nan
        return a

    def _static(self, name, values):
        if name not in self.nc.variables:
            self._variable(name, ("y", "x"))
        self.nc[name][:, :] = self._values(values)

    def set_attrs(self, attrs: Mapping[str, Any]) -> None:
        """Set global attributes (non-scalar values as JSON text)."""
        self.nc.setncatts({k: _attr(v) for k, v in attrs.items() if v is not None})

    # -- writing --------------------------------------------------------------------------
    def write_snapshot(self, flow) -> None:
        """Append the state of ``flow`` at ``flow.time``, update the peak fields, sync."""
        at = self.grid.at_node
        i = self.count
        self.nc["time"][i] = float(flow.time)
        for name in self.fields:
            if name in at:
                self.nc[name][i, :, :] = self._values(at[name])
        balance = dict(flow.mass_balance())
        for name, (key, _) in MASS_BALANCE.items():
            value = flow.moving_volume() if key is None else balance.get(key, np.nan)
            self.nc[name][i] = float(value)
        self.write_peaks()
        names = getattr(flow, "structure_names", None)
        if names:
            self._write_structures(i, names, *flow.structure_forces())
        zones = getattr(flow, "zone_names", None)
        if zones:
            self._write_zones(i, zones, flow.zone_summaries())
        self.count += 1
        self.last_time = float(flow.time)
        self.nc.sync()

    def _write_zones(self, i: int, names, summary: Mapping[str, NDArray]) -> None:
        """The DEM zones' grains of a coupled run at snapshot ``i``."""
        nc = self.nc
        if "zone" not in nc.dimensions:
            nc.createDimension("zone", len(names))
            v = nc.createVariable("zone", str, ("zone",))
            for k, name in enumerate(names):
                v[k] = name
            v.setncattr("long_name", "DEM zone")
            for key, (units, long_name) in ZONE_SUMMARIES.items():
                z = nc.createVariable(f"zone__{key}", "f8", ("time", "zone"), fill_value=np.nan)
                z.setncatts({"units": units, "long_name": long_name})
        for key in ZONE_SUMMARIES:
            nc[f"zone__{key}"][i, :] = summary[key]

    def _write_structures(self, i: int, names, mean: NDArray, peak: NDArray) -> None:
        """The forces on the structures of a coupled run at snapshot ``i``."""
        nc = self.nc
        if "structure__force" not in nc.variables:
            nc.createDimension("structure", len(names))
            nc.createDimension("axis", 3)
            v = nc.createVariable("structure", str, ("structure",))
            for k, name in enumerate(names):
                v[k] = name
            v.setncattr("long_name", "structure (zone/structure)")
            a = nc.createVariable("axis", str, ("axis",))
            for k, name in enumerate(("x", "y", "z")):
                a[k] = name
            f = nc.createVariable("structure__force", "f8", ("time", "structure", "axis"),
                                  fill_value=np.nan)  # fmt: skip
            f.setncatts({"units": "N", "long_name": "mean force of the grains on the structure "
                         "over the interval ending at this time (from the impulse)"})  # fmt: skip
            p = nc.createVariable("structure__force_peak", "f8", ("time", "structure"),
                                  fill_value=np.nan)  # fmt: skip
            p.setncatts({"units": "N", "long_name": "largest force magnitude on the structure "
                         "within the interval ending at this time"})  # fmt: skip
            self._force_peak = np.zeros(len(names))
        nc["structure__force"][i, :, :] = mean
        nc["structure__force_peak"][i, :] = peak
        self._force_peak = np.maximum(self._force_peak, peak)
        nc.setncattr("structure_force_peak_N", self._force_peak.tolist())

    def write_peaks(self, deposit: bool = False) -> None:
        """Write the peak fields present on the grid (and the deposit if asked)."""
        at = self.grid.at_node
        for name in PEAKS + (("deposit__thickness",) if deposit else ()):
            if name in at:
                self.nc[name][:, :] = self._values(at[name])

    def finish(
        self, status: str = "complete", attrs: Mapping[str, Any] | None = None, deposit: bool = True
    ) -> None:
        """Write the final peak fields and deposit, the status and attributes, and close."""
        if not self.nc.isopen():
            return
        try:
            self.write_peaks(deposit=deposit)
        finally:
            self.set_attrs({"status": status, "date_finished": _now(), **(attrs or {})})
            self.close()

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self.nc.isopen():
            self.nc.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and self.nc.isopen():
            self.finish(status=f"interrupted: {exc_type.__name__}: {exc}", deposit=False)
        self.close()


def _grid_mapping_attrs(crs_wkt: str) -> dict[str, str]:
    """CF grid-mapping attributes; with pyproj the full CF form, else the WKT only."""
    attrs = {"crs_wkt": crs_wkt, "spatial_ref": crs_wkt}
    try:  # pragma: no cover - pyproj is optional
        import pyproj

        cf = pyproj.CRS.from_wkt(crs_wkt).to_cf()
        attrs.update({k: v for k, v in cf.items() if isinstance(v, str | int | float)})
    except Exception:  # without pyproj: GDAL and QGIS read crs_wkt / spatial_ref
        pass
    return attrs


def open_result(path: str | Path):
    """Open a result file as an :class:`xarray.Dataset` (lazily; ``.load()`` to read all).

    Parameters
    ----------
    path : str or Path
        A netCDF file written by :func:`runout.run` or ``runout run``.

    Returns
    -------
    xarray.Dataset
        Dimensions ``time, y, x`` (y ascending, south first), times in s since release.
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such result file")
    return xr.open_dataset(path, decode_timedelta=False)
