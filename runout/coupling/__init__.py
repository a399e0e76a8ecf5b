"""Continuum–DEM coupling: DEM zones inside a depth-averaged run.

The depth-averaged solver runs the whole scene; inside each :class:`Zone` (a check dam,
a row of piers, a boulder front) the material becomes DEM grains, and it returns to the
continuum when it leaves the zone. A zone sleeps, costing nothing and compiling nothing
of :mod:`runout.dem`, until the flow reaches its margin. :class:`CoupledFlow` drives the
continuum and the zones through the :class:`runout.flowmodel.FlowModel` protocol.

Example
-------
>>> from runout.coupling import CoupledFlow, Zone
>>> zone = Zone(polygon=[(40, 0), (60, 0), (60, 20), (40, 20)], grain_diameter=0.5)
>>> coupled = CoupledFlow(flow, [zone])              # doctest: +SKIP
>>> coupled.run_until(60.0)                          # doctest: +SKIP
"""

from runout.coupling.calibration import (
    FrictionCalibration,
    SlidingLayer,
    calibrate_friction,
    sliding_layer_friction,
)
from runout.coupling.coupled import DENSITY_TOLERANCE, CoupledFlow
from runout.coupling.suggest import ZoneSuggestion, suggest_zones
from runout.coupling.zone import RANDOM_CLOSE_PACKING, Zone, ZoneCells, default_grain_material

__all__ = [
    "DENSITY_TOLERANCE",
    "RANDOM_CLOSE_PACKING",
    "CoupledFlow",
    "FrictionCalibration",
    "SlidingLayer",
    "Zone",
    "ZoneCells",
    "ZoneSuggestion",
    "calibrate_friction",
    "default_grain_material",
    "sliding_layer_friction",
    "suggest_zones",
]
