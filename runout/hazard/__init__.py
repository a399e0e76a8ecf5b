"""Ensembles on dask.distributed, hazard maps, rheology comparisons and back-analysis.

>>> from runout.hazard import Ensemble
>>> ens = Ensemble("inclined_plane", sweep={"rheology.friction_angle": [18.0, 22.0]})
>>> len(ens), ens.parameter_names
(2, ['rheology.friction_angle'])
"""

from runout.hazard.calibrate import CalibrationResult, Observation, calibrate, metrics
from runout.hazard.compare import compare
from runout.hazard.ensemble import Ensemble, Scenario, open_ensemble, read_manifest, warm_cache
from runout.hazard.maps import (
    SWISS_DEBRIS_FLOW,
    Condition,
    IntensityClass,
    IntensityTable,
    class_probability,
    class_with_probability,
    exceedance,
    intensity,
    quantiles,
    zoning,
)
from runout.hazard.path import PathProfile, along_path, read_path

__all__ = [
    "SWISS_DEBRIS_FLOW",
    "CalibrationResult",
    "Condition",
    "Ensemble",
    "IntensityClass",
    "IntensityTable",
    "Observation",
    "PathProfile",
    "Scenario",
    "along_path",
    "calibrate",
    "class_probability",
    "class_with_probability",
    "compare",
    "exceedance",
    "intensity",
    "metrics",
    "open_ensemble",
    "quantiles",
    "read_manifest",
    "read_path",
    "warm_cache",
    "zoning",
]
