"""The at-node fields of a run, described once.

Every part of runout that names, documents or writes a field takes it from
:data:`FIELDS`: the solver's landlab ``_info``, the result file's CF attributes, the
scene's ``[output]`` choices, the raster export and the flow-model protocol. The module
imports nothing heavy.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "EXPORTABLE_FIELDS",
    "FIELDS",
    "PEAK_FIELDS",
    "SNAPSHOT_FIELDS",
    "Field",
    "cf_attributes",
]


@dataclass(frozen=True)
class Field:
    """One at-node field.

    Attributes
    ----------
    units : str
        UDUNITS/CF form (``m s-1``); :attr:`landlab_units` is the landlab form.
    long_name : str
        The CF ``long_name`` in result files.
    doc : str
        The longer description of the solver's ``_info``.
    kind : str
        ``"input"`` (terrain and release), ``"snapshot"`` (evolves; may be streamed at
        every snapshot) or ``"peak"`` (a map without a time dimension).
    standard_name : str
        The CF standard name, where one exists.
    """

    units: str
    long_name: str
    doc: str
    kind: str
    standard_name: str = ""

    @property
    def landlab_units(self) -> str:
        """The units as landlab's ``_info`` writes them (``m/s``)."""
        return self.units.replace(" s-1", "/s")


FIELDS: dict[str, Field] = {
    "topographic__elevation": Field(
        "m", "terrain elevation", "Bed elevation", "input", "surface_altitude"
    ),
    "release__thickness": Field(
        "m", "release thickness (bed-normal)", "Thickness released at the start", "input"
    ),
    "flow__thickness": Field(
        "m", "flow thickness (bed-normal)", "Flow thickness measured normal to the bed",
        "snapshot",
    ),
    "flow__speed": Field(
        "m s-1", "flow speed along the bed", "Depth-averaged speed along the bed", "snapshot"
    ),
    "flow__velocity_x": Field(
        "m s-1", "flow velocity, x (east) component",
        "Map x component of the depth-averaged bed-parallel velocity", "snapshot",
    ),
    "flow__velocity_y": Field(
        "m s-1", "flow velocity, y (north) component",
        "Map y component of the depth-averaged bed-parallel velocity", "snapshot",
    ),
    "flow__thickness_max": Field(
        "m", "peak flow thickness (bed-normal)", "Peak flow thickness", "peak"
    ),
    "flow__speed_max": Field(
        "m s-1", "peak flow speed",
        "Peak speed along the bed where the thickness reached the arrival threshold", "peak",
    ),
    "flow__pressure_max": Field(
        "Pa", "peak flow pressure (rho v^2)",
        "Peak dynamic pressure rho v^2 where the thickness reached the arrival threshold",
        "peak",
    ),
    "flow__arrival_time": Field(
        "s", "arrival time of the flow front", "First time the thickness exceeds the threshold",
        "peak",
    ),
    "deposit__thickness": Field(
        "m", "deposit thickness (bed-normal)", "Thickness of the material left at the end",
        "peak",
    ),
    "erodible__thickness": Field(
        "m", "erodible layer thickness (bed-normal)",
        "Bed-normal thickness of the erodible layer", "input",
    ),
}  # fmt: skip
"""Every at-node field of a run, by its landlab name."""

SNAPSHOT_FIELDS = tuple(name for name, f in FIELDS.items() if f.kind == "snapshot")
"""Fields that evolve and that ``[output] fields`` may stream at every snapshot."""

PEAK_FIELDS = tuple(name for name, f in FIELDS.items() if f.kind == "peak")
"""Maps without a time dimension, always in the result (peaks, arrival, deposit)."""

EXPORTABLE_FIELDS = (*PEAK_FIELDS, "topographic__elevation")
"""Fields a result exports as rasters."""


def cf_attributes(name: str) -> dict[str, str]:
    """The CF attributes (``units``, ``long_name``, ``standard_name``) of a field."""
    f = FIELDS[name]
    attrs = {"units": f.units, "long_name": f.long_name}
    if f.standard_name:
        attrs["standard_name"] = f.standard_name
    return attrs
