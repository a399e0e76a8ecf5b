"""Back-analysis: fit scene parameters to an observed event.

Each evaluation is a scenario of an :class:`~runout.hazard.Ensemble` (so results are
cached by configuration, and a repeated point is never run twice), run in-process or
on the same dask client as ensembles. :func:`calibrate` drives
:func:`scipy.optimize.differential_evolution` (``polish=False``, ``updating="deferred"``,
each generation mapped over the client by a gathering map wrapper), or, for small
budgets, evaluates a seeded Latin hypercube.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["CalibrationResult", "Observation", "calibrate", "metrics"]


@dataclass(frozen=True)
class Observation:
    """An observed event.

    Attributes
    ----------
    mask : ndarray of bool, optional
        ``(y, x)`` on the scene's grid (y ascending): the affected area (or deposit).
    polygons : sequence of polygons, optional
        Outline(s) of the affected area as ``[[x, y], ...]`` rings; rasterised onto
        the grid's nodes (a node inside any ring is affected).
    runout_point : (x, y), optional
        The farthest point reached.
    thickness : mapping, optional
        ``{(x, y): thickness}``: deposit thicknesses (m) at points.
    field, threshold :
        The simulated area is where ``field > threshold`` (default peak flow thickness
        above 0.1 m; use ``deposit__thickness`` for a deposit outline).
    """

    mask: NDArray[np.bool_] | None = None
    polygons: Sequence[Sequence[Sequence[float]]] | None = None
    runout_point: tuple[float, float] | None = None
    thickness: Mapping[tuple[float, float], float] | None = None
    field: str = "flow__thickness_max"
    threshold: float = 0.1

    def area(self, x: NDArray, y: NDArray) -> NDArray[np.bool_] | None:
        """The observed area on the grid of node coordinates ``x`` (nx,), ``y`` (ny,)."""
        if self.mask is not None:
            return np.asarray(self.mask, dtype=bool)
        if self.polygons:
            from matplotlib.path import Path as MplPath

            xx, yy = np.meshgrid(x, y)
            pts = np.column_stack([xx.ravel(), yy.ravel()])
            inside = np.zeros(pts.shape[0], dtype=bool)
            for ring in self.polygons:
                inside |= MplPath(np.asarray(ring, dtype=float)).contains_points(pts)
            return inside.reshape(xx.shape)
        return None


def metrics(
    simulated: NDArray[np.bool_],
    observed: NDArray[np.bool_],
    cell_area: float = 1.0,
    *,
    alpha: float = 0.5,
    beta: float = 0.5,
) -> dict[str, float]:
    """Areal agreement of a simulated and an observed area.

    Parameters
    ----------
    simulated, observed : ndarray of bool
        The same shape.
    cell_area : float
        Area of a cell (m²) for the TP/FP/FN areas.
    alpha, beta : float
        Tversky weights of FP and FN (0.5, 0.5: the F1 score; 1, 1: the CSI).

    Returns
    -------
    dict
        ``tp``, ``fp``, ``fn`` (areas, m²); ``csi`` = TP/(TP+FP+FN) (the Jaccard index);
        ``tversky`` = TP/(TP+α FP+β FN); ``f1`` = 2TP/(2TP+FP+FN); ``conservativeness``
        = (TP+FP)/(TP+FN) (> 1: the simulation over-predicts). NaN where undefined.
    """
    s = np.asarray(simulated, dtype=bool)
    o = np.asarray(observed, dtype=bool)
    if s.shape != o.shape:
        raise ValueError(f"simulated {s.shape} and observed {o.shape} areas differ in shape")
    tp = float(np.sum(s & o))
    fp = float(np.sum(s & ~o))
    fn = float(np.sum(~s & o))

    def ratio(a, b):
        return a / b if b > 0 else math.nan

    return {
        "tp": tp * cell_area,
        "fp": fp * cell_area,
        "fn": fn * cell_area,
        "csi": ratio(tp, tp + fp + fn),
        "tversky": ratio(tp, tp + alpha * fp + beta * fn),
        "f1": ratio(2 * tp, 2 * tp + fp + fn),
        "conservativeness": ratio(tp + fp, tp + fn),
    }


def _compare(ds, obs: Observation, alpha: float, beta: float) -> dict[str, float]:
    x, y = np.asarray(ds["x"].values), np.asarray(ds["y"].values)
    dx = float(x[1] - x[0]) if x.size > 1 else 1.0
    dy = float(y[1] - y[0]) if y.size > 1 else dx
    out: dict[str, float] = {}
    area = obs.area(x, y)
    if area is not None:
        sim = np.nan_to_num(np.asarray(ds[obs.field].values, dtype=float)) > obs.threshold
        out.update(metrics(sim, area, dx * dy, alpha=alpha, beta=beta))
    if obs.runout_point is not None:
        fx = float(ds.attrs.get("summary_farthest_point_x", math.nan))
        fy = float(ds.attrs.get("summary_farthest_point_y", math.nan))
        out["runout_distance"] = math.hypot(fx - obs.runout_point[0], fy - obs.runout_point[1])
    if obs.thickness:
        dep = ds["deposit__thickness"]
        errors = [
            float(np.nan_to_num(dep.sel(x=px, y=py, method="nearest").item())) - h
            for (px, py), h in obs.thickness.items()
        ]
        out["thickness_rmse"] = float(np.sqrt(np.mean(np.square(errors))))
        out["thickness_bias"] = float(np.mean(errors))
    return out


OBJECTIVES: dict[str, Callable[[Mapping[str, float]], float]] = {
    "csi": lambda m: 1.0 - m["csi"],
    "f1": lambda m: 1.0 - m["f1"],
    "tversky": lambda m: 1.0 - m["tversky"],
    "runout_distance": lambda m: m["runout_distance"],
    "thickness_rmse": lambda m: m["thickness_rmse"],
}
"""Named objectives (minimised): 1 − CSI, 1 − F1, 1 − Tversky, distance, RMSE."""


@dataclass
class CalibrationResult:
    """The outcome of :func:`calibrate`.

    Attributes
    ----------
    best : dict
        The best parameters found.
    objective : float
        The objective there (minimised).
    evaluations : list of dict
        Every evaluation: the parameters, ``objective``, the metrics, ``scenario``
        and ``status``.
    directory : Path
        Where the evaluations' result files are.
    """

    best: dict[str, float]
    objective: float
    evaluations: list[dict[str, Any]] = field(default_factory=list)
    directory: Path | None = None

    def plot(self, path: str | Path | None = None):
        """The objective over each parameter (one panel per parameter)."""
        from matplotlib.figure import Figure

        keys = list(self.best)
        fig = Figure(figsize=(4.5 * len(keys), 3.6), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(keys)))
        values = np.array([e["objective"] for e in self.evaluations], dtype=float)
        for ax, key in zip(axes, keys, strict=True):
            ax.scatter([e[key] for e in self.evaluations], values, s=14, c="tab:blue")
            ax.axvline(self.best[key], color="tab:red", lw=1.0, label=f"best {self.best[key]:.4g}")
            ax.set_xlabel(key)
            ax.set_ylabel("objective")
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
        if path is not None:
            fig.savefig(path, dpi=120)
        return fig


def calibrate(
    scene: Any,
    observed: Observation | NDArray[np.bool_],
    parameters: Mapping[str, tuple[float, float]],
    objective: str | Callable[[Mapping[str, float]], float] = "csi",
    *,
    method: str = "differential_evolution",
    budget: int = 40,
    client: Any = None,
    workers: int | None = None,
    directory: str | Path | None = None,
    overrides: Sequence[str] = (),
    seed: int | None = 0,
    alpha: float = 0.5,
    beta: float = 0.5,
    maxiter: int | None = None,
    popsize: int | None = None,
) -> CalibrationResult:
    """Fit scene parameters to an observed event.

    Parameters
    ----------
    scene : str, Path, dict or Scene
        As for :class:`~runout.hazard.Ensemble`.
    observed : Observation or ndarray of bool
        The event (a bool array: the affected-area mask on the scene's grid).
    parameters : dict
        ``{key: (low, high)}``, e.g. ``{"rheology.friction_coefficient": (0.1, 0.4)}``.
    objective : str or callable
        A name of :data:`OBJECTIVES` (``csi``, ``f1``, ``tversky``, ``runout_distance``,
        ``thickness_rmse``) or ``objective(metrics) -> float``, minimised.
    method : {"differential_evolution", "lhs"}
        scipy's differential evolution (``polish=False``, each generation one batch
        of scenarios), or a seeded Latin hypercube of ``budget`` points.
    budget : int
        Evaluations, roughly (DE: ``popsize`` and ``maxiter`` follow from it unless
        given).
    client, workers :
        As for :meth:`Ensemble.run` (``None``: in this process).
    directory : str or Path, optional
        Where the evaluations go (default: a temporary folder, kept).
    overrides : sequence of str
        Settings for every evaluation.
    seed : int, optional
    alpha, beta : float
        Tversky weights.

    Returns
    -------
    CalibrationResult
    """
    from runout.hazard.ensemble import Ensemble
    from runout.scene.results import open_result

    obs = observed if isinstance(observed, Observation) else Observation(mask=observed)
    f = OBJECTIVES[objective] if isinstance(objective, str) else objective
    keys = list(parameters)
    bounds = [tuple(float(v) for v in parameters[k]) for k in keys]
    folder = Path(directory) if directory else Path(tempfile.mkdtemp(prefix="runout-calib-"))
    evaluations: list[dict[str, Any]] = []

    def evaluate(points: Sequence[Sequence[float]]) -> list[float]:
        batch = [{k: float(v) for k, v in zip(keys, p, strict=True)} for p in points]
        ens = Ensemble(scene, scenarios=batch, overrides=overrides)
        ens.run(client, workers=workers, directory=folder)
        by_params = {}
        for s in ens.scenarios:
            by_params[tuple(s.parameters[k] for k in keys)] = s
        values = []
        for params in batch:
            s = by_params[tuple(params[k] for k in keys)]
            path = folder / f"{s.name}.nc"
            row: dict[str, Any] = {**params, "scenario": s.name}
            if path.is_file():
                with open_result(path) as ds:
                    m = _compare(ds.load(), obs, alpha, beta)
                value = float(f(m))
                row.update(status="complete", **m)
            else:
                value = math.inf
                row.update(status="failed")
            if not math.isfinite(value):
                value = 1e300
            row["objective"] = value
            evaluations.append(row)
            values.append(value)
        return values

    if method == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(keys), seed=seed).random(int(budget))
        lo = np.array([b[0] for b in bounds])
        hi = np.array([b[1] for b in bounds])
        evaluate(lo + unit * (hi - lo))
    elif method == "differential_evolution":
        from scipy.optimize import differential_evolution

        d = len(keys)
        pop = popsize or max(4, min(15, budget // (4 * d)))
        iters = maxiter if maxiter is not None else max(1, budget // (pop * d) - 1)

        def mapper(func, iterable):  # a gathering map: one batch per generation
            return evaluate(list(iterable))

        differential_evolution(
            _unused,
            bounds,
            seed=seed,
            popsize=pop,
            maxiter=iters,
            polish=False,
            updating="deferred",
            workers=mapper,
            init="latinhypercube",
            tol=0.0,
        )
    else:
        raise ValueError(f"method: 'differential_evolution' or 'lhs', got {method!r}")
    ok = [e for e in evaluations if e["status"] == "complete"]
    if not ok:
        raise RuntimeError(f"every evaluation failed; see {folder / 'manifest.csv'}")
    best = min(ok, key=lambda e: e["objective"])
    return CalibrationResult(
        {k: best[k] for k in keys}, float(best["objective"]), evaluations, folder
    )


def _unused(x):  # differential_evolution needs a function; the mapper evaluates the batch
    raise RuntimeError("evaluated through the map wrapper")
