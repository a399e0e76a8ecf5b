"""Hazard maps from an ensemble: exceedance, quantiles, intensity classes, zoning.

Every function takes an :class:`~runout.hazard.Ensemble` (its completed scenarios, via
:meth:`~runout.hazard.Ensemble.open`) or a Dataset with a ``scenario`` dimension. A
scenario counts when its ``status`` is ``complete``; the others (and those recorded as
failed in the Dataset's ``scenarios_failed`` attribute) are left out of every fraction
and counted in the result's attributes.

A fraction of scenarios is not an annual probability. For a zoning map (intensity ×
return period, as the Swiss and Austrian matrices are) give each scenario its return
period: :func:`zoning`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "SWISS_DEBRIS_FLOW",
    "Condition",
    "IntensityClass",
    "IntensityTable",
    "class_probability",
    "class_with_probability",
    "exceedance",
    "intensity",
    "quantiles",
    "zoning",
]


# -- the scenarios that count -----------------------------------------------------------
def _dataset(ensemble: Any):
    if hasattr(ensemble, "open") and hasattr(ensemble, "scenarios"):
        return ensemble.open()
    if hasattr(ensemble, "dims") and "scenario" in ensemble.dims:
        return ensemble
    raise TypeError("expected an Ensemble or a Dataset with a 'scenario' dimension")


def _successful(ds) -> tuple[NDArray[np.bool_], int]:
    """Which scenarios count, and how many failed (in the Dataset or left out of it)."""
    n = ds.sizes["scenario"]
    if "status" in ds:
        ok = np.array([str(s) == "complete" for s in ds["status"].values])
    else:
        ok = np.ones(n, dtype=bool)
    failed = int((~ok).sum()) + int(ds.attrs.get("scenarios_failed", 0))
    return ok, failed


def _weights(ds, weights: Any, ok: NDArray[np.bool_]) -> NDArray[np.float64]:
    n = ds.sizes["scenario"]
    if weights is None:
        w = np.ones(n)
    elif isinstance(weights, str):
        w = np.asarray(ds[weights].values, dtype=float)
    elif isinstance(weights, Mapping):
        names = [str(s) for s in ds["scenario"].values]
        missing = [s for s, good in zip(names, ok, strict=True) if good and s not in weights]
        if missing:
            raise ValueError(f"weights: no weight for scenario(s) {', '.join(missing)}")
        w = np.array([float(weights.get(s, 0.0)) for s in names])
    else:
        w = np.asarray(weights, dtype=float)
    if w.shape != (n,):
        raise ValueError(f"weights: one per scenario ({n}), got shape {w.shape}")
    if np.any(w[ok] < 0) or not np.all(np.isfinite(w[ok])):
        raise ValueError("weights must be finite and >= 0")
    w = np.where(ok, w, 0.0)
    if w.sum() <= 0:
        raise ValueError("no successful scenario has a weight > 0")
    return w


def _values(ds, field: str, ok) -> NDArray[np.float64]:
    if field not in ds:
        fields = [str(v) for v in ds.data_vars if ds[v].dims[-2:] == ("y", "x")]
        raise KeyError(f"no field {field!r}; the maps are {', '.join(fields)}")
    return np.asarray(ds[field].isel(scenario=np.flatnonzero(ok)).values, dtype=float)


def _terrain_mask(ds) -> NDArray[np.bool_]:
    if "topographic__elevation" in ds:
        return np.isfinite(np.asarray(ds["topographic__elevation"].values, dtype=float))
    return np.ones((ds.sizes["y"], ds.sizes["x"]), dtype=bool)


def _map(ds, values, name: str, attrs: dict[str, Any]):
    import xarray as xr

    out = xr.DataArray(
        np.where(_terrain_mask(ds), values, np.nan),
        dims=("y", "x"),
        coords={"y": ds["y"], "x": ds["x"]},
        name=name,
        attrs=attrs,
    )
    return out


def _count_attrs(ds, ok, failed: int) -> dict[str, Any]:
    return {"scenarios": int(ok.sum()), "scenarios_failed": failed}


# -- exceedance ---------------------------------------------------------------------------
def exceedance(ensemble: Any, field: str, threshold: float, weights: Any = None):
    """Per cell, the (weighted) fraction of successful scenarios with ``field > threshold``.

    Parameters
    ----------
    ensemble : Ensemble or xarray.Dataset
        The scenarios (a Dataset with a ``scenario`` dimension, e.g. from
        :meth:`Ensemble.open`).
    field : str
        A peak field, e.g. ``flow__pressure_max`` or ``flow__thickness_max``.
    threshold : float
        In the field's units. The comparison is strict: a cell exceeds it when the
        value is greater than the threshold; NaN (never reached) never exceeds it.
    weights : sequence, mapping, str, optional
        Scenario weights: one per scenario, a ``{scenario: weight}`` mapping, or the
        name of a variable along ``scenario``; default equal weights.

    Returns
    -------
    xarray.DataArray
        ``(y, x)`` fractions in [0, 1] (NaN off the terrain), with attributes
        ``field``, ``threshold``, ``comparison`` (``">"``), ``scenarios`` (counted),
        ``scenarios_failed`` (left out of the denominator).
    """
    ds = _dataset(ensemble)
    ok, failed = _successful(ds)
    if not ok.any():
        raise ValueError("no successful scenario to make a map from")
    w = _weights(ds, weights, ok)[ok]
    values = _values(ds, field, ok)
    exceeds = np.nan_to_num(values, nan=-np.inf) > float(threshold)
    fraction = np.tensordot(w, exceeds.astype(float), axes=1) / w.sum()
    units = ds[field].attrs.get("units", "")
    return _map(
        ds,
        fraction,
        f"exceedance__{field}",
        {
            "long_name": f"fraction of scenarios with {field} > {threshold:g} {units}".strip(),
            "units": "1",
            "field": field,
            "threshold": float(threshold),
            "comparison": ">",
            "weighted": int(weights is not None),
            **_count_attrs(ds, ok, failed),
        },
    )


# -- quantiles ----------------------------------------------------------------------------
def quantiles(ensemble: Any, field: str, q: Sequence[float] = (0.1, 0.5, 0.9)):
    """Quantile maps of a peak field over the successful scenarios (P10/P50/P90).

    For ``flow__arrival_time`` a cell a scenario never reached counts as arrival at
    +∞ (so the P90 of a cell reached by 80 % of the scenarios is +∞); for the other
    fields a NaN (off the terrain) is left out. Quantiles interpolate linearly
    between order statistics (numpy's default ``linear`` method), with ``x + g (∞ − x)
    = ∞`` for ``g > 0``.

    Parameters
    ----------
    ensemble : Ensemble or xarray.Dataset
    field : str
    q : sequence of float
        Probabilities in [0, 1].

    Returns
    -------
    xarray.DataArray
        ``(quantile, y, x)``.
    """
    import xarray as xr

    ds = _dataset(ensemble)
    ok, failed = _successful(ds)
    if not ok.any():
        raise ValueError("no successful scenario to make a map from")
    values = _values(ds, field, ok)
    qs = np.asarray(q, dtype=float)
    if np.any((qs < 0) | (qs > 1)):
        raise ValueError("quantiles must lie in [0, 1]")
    if field == "flow__arrival_time":
        values = np.where(np.isnan(values), np.inf, values)
        out = _quantile_with_inf(values, qs)
    else:
        out = np.nanquantile(values, qs, axis=0) if values.size else values
    out = np.where(_terrain_mask(ds)[None], out, np.nan)
    return xr.DataArray(
        out,
        dims=("quantile", "y", "x"),
        coords={"quantile": qs, "y": ds["y"], "x": ds["x"]},
        name=f"quantile__{field}",
        attrs={
            "long_name": f"quantiles of {field} over the scenarios",
            "units": ds[field].attrs.get("units", ""),
            "field": field,
            "never_reached": "+inf" if field == "flow__arrival_time" else "left out",
            **_count_attrs(ds, ok, failed),
        },
    )


def _quantile_with_inf(values: NDArray[np.float64], qs: NDArray[np.float64]) -> NDArray:
    s = np.sort(values, axis=0)  # +inf last
    n = s.shape[0]
    out = []
    for q in qs:
        pos = q * (n - 1)
        lo = int(np.floor(pos))
        hi = min(lo + 1, n - 1)
        g = pos - lo
        a, b = s[lo], s[hi]
        if g == 0.0:
            out.append(a.copy())
            continue
        with np.errstate(invalid="ignore"):
            v = a + g * (b - a)
        v = np.where(np.isinf(b) | np.isinf(a), np.inf, v)
        out.append(v)
    return np.stack(out)


# -- intensity classes --------------------------------------------------------------------
QUANTITIES = {
    "h": ("flow__thickness_max", "peak flow thickness (m)"),
    "v": ("flow__speed_max", "peak speed (m/s)"),
    "p": ("flow__pressure_max", "peak pressure (Pa)"),
    "hv": (None, "peak thickness x peak speed (m²/s)"),
}
"""Quantities an intensity condition may test."""


@dataclass(frozen=True)
class Condition:
    """``quantity op threshold``: ``op`` is ``">"`` (exclusive) or ``">="`` (inclusive).

    ``quantity`` is one of ``h`` (peak thickness, m), ``v`` (peak speed, m/s), ``p``
    (peak pressure, Pa) or ``hv`` (peak thickness × peak speed, m²/s — the product of
    the two peaks, which may occur at different times, so an upper bound of the peak
    of h·v).
    """

    quantity: str
    op: str
    threshold: float

    def __post_init__(self) -> None:
        if self.quantity not in QUANTITIES:
            raise ValueError(f"quantity: one of {', '.join(QUANTITIES)}, got {self.quantity!r}")
        if self.op not in (">", ">="):
            raise ValueError(f"op: '>' (exclusive) or '>=' (inclusive), got {self.op!r}")

    def holds(self, q: Mapping[str, NDArray]) -> NDArray[np.bool_]:
        """Where the condition holds (NaN never)."""
        v = np.nan_to_num(q[self.quantity], nan=-np.inf)
        return v > self.threshold if self.op == ">" else v >= self.threshold

    def __str__(self) -> str:
        return f"{self.quantity} {self.op} {self.threshold:g}"


@dataclass(frozen=True)
class IntensityClass:
    """A named class, reached where all its conditions hold; ``level`` orders the classes."""

    name: str
    level: int
    conditions: tuple[Condition, ...]


@dataclass(frozen=True)
class IntensityTable:
    """Intensity classes as data; a cell takes the highest class whose conditions hold.

    Level 0 is "none" (no class reached).

    Parameters
    ----------
    classes : sequence of IntensityClass
        Levels must be distinct integers >= 1.
    name : str
        Where the table comes from.

    Examples
    --------
    >>> t = IntensityTable.from_dict(
    ...     {"high": ["h > 1", "v > 1"], "medium": ["h > 0.1"]}, name="mine")
    >>> [(c.name, c.level, [str(k) for k in c.conditions]) for c in t.classes]
    [('high', 2, ['h > 1', 'v > 1']), ('medium', 1, ['h > 0.1'])]
    """

    classes: tuple[IntensityClass, ...]
    name: str = ""

    def __post_init__(self) -> None:
        levels = [c.level for c in self.classes]
        if len(set(levels)) != len(levels) or min(levels, default=1) < 1:
            raise ValueError("intensity classes need distinct levels >= 1")

    @classmethod
    def from_dict(cls, table: Mapping[str, Sequence[str]], name: str = "") -> IntensityTable:
        """From ``{class name: ["h > 1", "v >= 1", ...]}``, highest class first."""
        classes = []
        n = len(table)
        for i, (label, conditions) in enumerate(table.items()):
            parsed = []
            for text in conditions:
                parts = str(text).split()
                if len(parts) != 3:
                    raise ValueError(f"{label}: {text!r} is not 'quantity op threshold'")
                parsed.append(Condition(parts[0], parts[1], float(parts[2])))
            classes.append(IntensityClass(label, n - i, tuple(parsed)))
        return cls(tuple(classes), name)

    @property
    def names(self) -> dict[int, str]:
        """Level → class name (0: ``none``)."""
        return {0: "none", **{c.level: c.name for c in self.classes}}

    def classify(self, q: Mapping[str, NDArray]) -> NDArray[np.int8]:
        """The class level per cell of the quantities ``q`` (``h``, ``v``, ``p``, ``hv``)."""
        shape = np.shape(next(iter(q.values())))
        out = np.zeros(shape, dtype=np.int8)
        for c in sorted(self.classes, key=lambda c: c.level):
            where = np.ones(shape, dtype=bool)
            for cond in c.conditions:
                where &= cond.holds(q)
            out = np.where(where, np.int8(c.level), out)
        return out

    def describe(self) -> str:
        """One line per class: ``name (level): cond and cond``."""
        return "; ".join(
            f"{c.name} ({c.level}): " + " and ".join(map(str, c.conditions))
            for c in sorted(self.classes, key=lambda c: -c.level)
        )


SWISS_DEBRIS_FLOW = IntensityTable(
    (
        IntensityClass("high", 2, (Condition("h", ">", 1.0), Condition("v", ">", 1.0))),
        IntensityClass("medium", 1, (Condition("h", ">", 0.1),)),
    ),
    name="Swiss debris-flow practice (BWW/BRP/BUWAL 1997): high where h > 1 m and v > 1 m/s, "
    "medium elsewhere where h > 0.1 m; no low class for debris flows",
)
"""The default intensity table: high where peak thickness > 1 m and peak speed > 1 m/s,
medium where (otherwise) peak thickness > 0.1 m, no low class; bounds exclusive."""


def _quantities(ds, ok) -> dict[str, NDArray]:
    q = {}
    for key, (name, _) in QUANTITIES.items():
        if name is not None and name in ds:
            q[key] = _values(ds, name, ok)
    if "h" in q and "v" in q:
        q["hv"] = q["h"] * q["v"]
    return q


def intensity(ensemble: Any, table: IntensityTable = SWISS_DEBRIS_FLOW):
    """The intensity class of each successful scenario, per cell.

    Returns
    -------
    xarray.DataArray
        ``(scenario, y, x)`` class levels (int8; 0 where no class is reached), with
        the table's class names in the attribute ``classes`` (JSON, level → name).
    """
    import xarray as xr

    ds = _dataset(ensemble)
    ok, failed = _successful(ds)
    levels = table.classify(_quantities(ds, ok))
    return xr.DataArray(
        levels,
        dims=("scenario", "y", "x"),
        coords={"scenario": ds["scenario"].values[ok], "y": ds["y"], "x": ds["x"]},
        name="intensity_class",
        attrs={
            "long_name": "intensity class",
            "classes": json.dumps(table.names),
            "table": table.describe(),
            **_count_attrs(ds, ok, failed),
        },
    )


def class_probability(ensemble: Any, table: IntensityTable = SWISS_DEBRIS_FLOW, weights=None):
    """Per class level k >= 1, the fraction of scenarios reaching class k or higher.

    Returns
    -------
    xarray.DataArray
        ``(level, y, x)`` fractions.
    """
    import xarray as xr

    ds = _dataset(ensemble)
    ok, failed = _successful(ds)
    w = _weights(ds, weights, ok)[ok]
    levels = table.classify(_quantities(ds, ok))
    ks = sorted(c.level for c in table.classes)
    out = np.stack([np.tensordot(w, (levels >= k).astype(float), axes=1) / w.sum() for k in ks])
    out = np.where(_terrain_mask(ds)[None], out, np.nan)
    return xr.DataArray(
        out,
        dims=("level", "y", "x"),
        coords={"level": ks, "y": ds["y"], "x": ds["x"]},
        name="class_probability",
        attrs={
            "long_name": "fraction of scenarios reaching at least this intensity class",
            "classes": json.dumps(table.names),
            "table": table.describe(),
            **_count_attrs(ds, ok, failed),
        },
    )


def class_with_probability(
    ensemble: Any,
    probability: float,
    table: IntensityTable = SWISS_DEBRIS_FLOW,
    weights: Any = None,
):
    """The highest class reached in at least ``probability`` of the scenarios, per cell.

    A cell gets level k when the (weighted) fraction of scenarios in which it reaches
    class k or a higher one is >= ``probability`` (inclusive), 0 when no class is.

    Returns
    -------
    xarray.DataArray
        ``(y, x)`` class levels (int8).
    """
    if not 0.0 < probability <= 1.0:
        raise ValueError("probability must lie in (0, 1]")
    p = class_probability(ensemble, table, weights)
    reached = p.values >= probability - 1e-12
    levels = np.asarray(p["level"].values)
    out = np.zeros(reached.shape[1:], dtype=np.int8)
    for i, k in enumerate(levels):
        out = np.where(reached[i], np.int8(k), out)
    result = p.isel(level=0, drop=True).copy(data=out)
    result.name = "intensity_class"
    result.attrs = {**p.attrs, "probability": float(probability), "comparison": ">="}
    result.attrs["long_name"] = f"intensity class reached in >= {probability:g} of the scenarios"
    return result


def zoning(
    ensemble: Any,
    return_periods: Mapping[str, float] | Sequence[float] | str,
    table: IntensityTable = SWISS_DEBRIS_FLOW,
    matrix: Mapping[tuple[int, float], int] | None = None,
):
    """Intensity per return period, and with a hazard matrix, the hazard level map.

    Parameters
    ----------
    ensemble : Ensemble or xarray.Dataset
    return_periods : mapping, sequence or str
        Each successful scenario's return period (years): ``{scenario: T}``, one per
        scenario, or the name of a variable along ``scenario``. Scenarios with the same
        return period form a group.
    table : IntensityTable
    matrix : mapping, optional
        ``{(intensity level, return period): hazard level}``, e.g. the Swiss matrix
        of the user's canton; cells take the highest hazard level over the groups.

    Returns
    -------
    xarray.Dataset
        ``intensity`` (``return_period, y, x``: the highest class any scenario of that
        group reaches) and, with a matrix, ``hazard_level`` (``y, x``).
    """
    import xarray as xr

    ds = _dataset(ensemble)
    levels = intensity(ds, table)
    names = [str(s) for s in levels["scenario"].values]
    if isinstance(return_periods, str):
        all_t = dict(zip(map(str, ds["scenario"].values), ds[return_periods].values, strict=True))
        periods = [float(all_t[n]) for n in names]
    elif isinstance(return_periods, Mapping):
        periods = [float(return_periods[n]) for n in names]
    else:
        ok, _ = _successful(ds)
        periods = list(np.asarray(return_periods, dtype=float)[ok])
    groups = sorted(set(periods))
    per = np.stack(
        [levels.values[[i for i, t in enumerate(periods) if t == g]].max(axis=0) for g in groups]
    )
    out = xr.Dataset(
        {
            "intensity": (
                ("return_period", "y", "x"),
                per,
                {"long_name": "highest intensity class", "classes": levels.attrs["classes"]},
            )
        },
        coords={"return_period": groups, "y": ds["y"], "x": ds["x"]},
    )
    out["return_period"].attrs["units"] = "years"
    if matrix is not None:
        hazard = np.zeros(per.shape[1:], dtype=np.int8)
        for gi, g in enumerate(groups):
            for k in range(1, int(per.max(initial=0)) + 1):
                if (k, g) not in matrix:
                    raise KeyError(
                        f"matrix: no hazard level for intensity {k}, return period {g:g}"
                    )
                hazard = np.maximum(hazard, np.where(per[gi] == k, matrix[(k, g)], 0))
        out["hazard_level"] = (("y", "x"), hazard, {"long_name": "hazard level (matrix)"})
    out.attrs = {k: v for k, v in levels.attrs.items() if k.startswith("scenarios")}
    return out
