"""Ensembles on dask.distributed, hazard maps, rheology comparisons and back-analysis.

>>> from runout.hazard import Ensemble
>>> ens = Ensemble("inclined_plane", sweep={"rheology.friction_angle": [18.0, 22.0]})
>>> len(ens), ens.parameter_names
(2, ['rheology.friction_angle'])
"""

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

__all__ = [
    "SWISS_DEBRIS_FLOW",
    "Condition",
    "Ensemble",
    "IntensityClass",
    "IntensityTable",
    "Scenario",
    "class_probability",
    "class_with_probability",
    "exceedance",
    "intensity",
    "open_ensemble",
    "quantiles",
    "read_manifest",
    "warm_cache",
    "zoning",
]
