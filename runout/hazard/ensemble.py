"""Ensembles of runs: scenario lists, runs on dask.distributed, resume, one Dataset.

An :class:`Ensemble` is a scene and a list of scenarios, each a list of
``"section.key=value"`` overrides over it. Each scenario is named by a short hash of
its resolved configuration (input files by content, as :meth:`Scene.config_hash
<runout.scene.schema.Scene.config_hash>` does) and of runout's version, so the same
scenario always has the same name and an upgrade never reuses old results. Its result
is ``<directory>/<name>.nc``, written under a temporary name and renamed when the run
is complete; a scenario whose file exists is not run again. ``manifest.csv`` lists
every scenario with its parameters, status, wall time and error.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from runout._version import __version__
from runout.hazard._client import open_client, run_scenario

__all__ = ["MANIFEST", "PEAK_VARIABLES", "Ensemble", "Scenario", "format_value"]

MANIFEST = "manifest.csv"
"""Name of the manifest in an ensemble's folder."""

PEAK_VARIABLES = (
    "flow__thickness_max",
    "flow__speed_max",
    "flow__pressure_max",
    "flow__arrival_time",
    "deposit__thickness",
)
"""The fields :meth:`Ensemble.open` stacks along ``scenario``."""

SUMMARY_KEYS = (
    "runout_length",
    "travel_angle",
    "drop_height",
    "affected_area",
    "max_thickness",
    "max_speed",
    "max_pressure",
    "release_volume",
    "deposit_volume",
    "deposit_area",
    "outflow_volume",
    "simulated_time",
    "wall_time",
)
"""Summary numbers (``summary_<key>`` attributes of a result) kept along ``scenario``."""

NAME_LENGTH = 12
"""Hex digits of a scenario's name."""


def format_value(value: Any) -> str:
    """A value as TOML text for a ``section.key=value`` override.

    >>> format_value(0.1), format_value(3), format_value("Voellmy"), format_value(True)
    ('0.1', '3', '"Voellmy"', 'true')
    """
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple | np.ndarray):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as a scene value")


def _override_text(key: str, value: Any) -> str:
    return f"{key}={format_value(value)}"


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True)
class Scenario:
    """One member of an ensemble.

    Attributes
    ----------
    name : str
        Short hash of the resolved configuration and runout's version (or, for a
        scenario that does not resolve, of its overrides), the stem of its result file.
    overrides : tuple of str
        ``section.key=value`` settings over the ensemble's scene (its own and the
        ensemble's).
    parameters : dict
        The values this scenario varies, by key (``rheology.friction_coefficient``).
    error : str
        Why the scenario's configuration is invalid (empty when it is valid); such a
        scenario is recorded as failed and never run.
    """

    name: str
    overrides: tuple[str, ...]
    parameters: dict[str, Any] = field(default_factory=dict)
    error: str = ""


class Ensemble:
    """A scene and a list of scenarios over it, run on dask.distributed.

    Parameters
    ----------
    scene : str, Path, dict or Scene
        The scene: a scene file, a shipped example's name, a dict of tables, or a
        :class:`~runout.scene.schema.Scene` read from a file or text.
    sweep : dict, optional
        ``{key: [values]}``: the full-factorial product of the values. Without
        ``sweep``, ``sample`` and ``vary`` the scene's ``[ensemble]`` table (if any)
        gives the sweep, the sample, ``n`` and ``seed``.
    sample : dict, optional
        ``{key: (low, high) or a scipy.stats distribution}``: ``n`` points of a Latin
        hypercube (:class:`scipy.stats.qmc.LatinHypercube`, seeded), uniform in
        ``[low, high)`` or through the distribution's ``ppf``.
    n : int, optional
        Number of sample points (required with ``sample``).
    vary : dict, optional
        ``{key: [values]}``: one-at-a-time variations, each key varied alone with the
        others at the scene's values.
    scenarios : sequence, optional
        Explicit scenarios (e.g. release areas and volumes): each a list of
        ``section.key=value`` strings or a ``{key: value}`` dict.
    seed : int, optional
        Seed of the Latin hypercube.
    overrides : sequence of str
        Settings applied to every scenario (before the scenario's own).
    threads : int or None
        Numba threads per run, written into every scenario as ``run.threads`` (so it
        is part of the scenario's configuration); ``None`` keeps the scene's setting.
    retry_failed : bool
        In :meth:`run`, run again the scenarios the manifest records as failed.

    Notes
    -----
    How the arguments combine: the sweep (product of its values) and the sample make
    their cartesian product (either alone if only one is given); the one-at-a-time
    variations are appended to those; every explicit scenario is combined with each of
    the resulting parameter sets (alone if there are none). Scenarios with the same
    resolved configuration are kept once.
    """

    def __init__(
        self,
        scene: Any,
        sweep: Mapping[str, Sequence[Any]] | None = None,
        sample: Mapping[str, Any] | None = None,
        n: int | None = None,
        scenarios: Sequence[Sequence[str] | Mapping[str, Any]] | None = None,
        seed: int | None = None,
        *,
        vary: Mapping[str, Sequence[Any]] | None = None,
        overrides: Sequence[str] = (),
        threads: int | None = 1,
        directory: str | Path | None = None,
        retry_failed: bool = True,
    ):
        self.source, self.base_dir = _source(scene)
        if sweep is None and sample is None and vary is None:
            sweep, sample, n, seed = _from_scene(self.source, self.base_dir, n, seed)
        self.overrides = tuple(overrides) + (
            (f"run.threads={int(threads)}",) if threads is not None else ()
        )
        self.seed = seed
        self.retry_failed = retry_failed
        self.directory = Path(directory).resolve() if directory is not None else None
        self.sets = _parameter_sets(sweep, sample, n, vary, seed)
        explicit = [_as_overrides(s) for s in scenarios] if scenarios else []
        self.scenarios = self._build(explicit)

    # -- the scenario list --------------------------------------------------------------
    def _build(self, explicit: list[dict[str, Any]]) -> list[Scenario]:
        combos: list[dict[str, Any]] = []
        sets = self.sets or [{}]
        for extra in explicit or [{}]:
            for params in sets:
                combos.append({**extra, **params})
        out: dict[str, Scenario] = {}
        for params in combos:
            texts = self.overrides + tuple(_override_text(k, v) for k, v in params.items())
            scenario = self._scenario(texts, params)
            out.setdefault(scenario.name, scenario)
        return list(out.values())

    def _scenario(self, overrides: tuple[str, ...], params: dict[str, Any]) -> Scenario:
        from runout.hazard._client import _resolve

        try:
            scene = _resolve(self.source, list(overrides), self.base_dir)
            key = scene.config_hash()
            error = ""
        except Exception as exc:
            key = json.dumps([_source_label(self.source), list(overrides)])
            error = f"{type(exc).__name__}: {exc}"
        digest = hashlib.sha256(f"runout {__version__}\n{key}".encode()).hexdigest()
        return Scenario(
            digest[:NAME_LENGTH], overrides, {k: _plain(v) for k, v in params.items()}, error
        )

    def __len__(self) -> int:
        return len(self.scenarios)

    def __iter__(self):
        return iter(self.scenarios)

    @property
    def parameter_names(self) -> list[str]:
        """The keys the scenarios vary, in order of first appearance."""
        names: dict[str, None] = {}
        for s in self.scenarios:
            names.update(dict.fromkeys(s.parameters))
        return list(names)

    # -- running ------------------------------------------------------------------------
    def run(
        self,
        client: Any = None,
        workers: int | None = None,
        directory: str | Path | None = None,
        *,
        retry_failed: bool | None = None,
        progress: bool | None = None,
        limit: int | None = None,
        on_result: Callable[[dict[str, Any]], None] | None = None,
    ) -> list[dict[str, Any]]:
        """Run the scenarios whose result files do not exist yet.

        Parameters
        ----------
        client : None, "local", str or distributed.Client
            ``None``: in this process, one scenario after another; ``"local"``: a
            :class:`~distributed.LocalCluster` of ``workers`` process workers (one
            thread and one Numba thread each), started and closed here; a scheduler
            address, or a client: that cluster (``directory`` must be visible to every
            worker).
        workers : int, optional
            Workers of a local cluster.
        directory : str or Path
            The ensemble's folder (default: the one given to the constructor).
        retry_failed : bool, optional
            Run again the scenarios that failed before (default: the constructor's).
        progress : bool, optional
            Show progress (default: when stderr is a terminal).
        limit : int, optional
            Run at most this many scenarios now (the others stay pending; a later
            call resumes).
        on_result : callable, optional
            Called with each scenario's record as it completes.

        Returns
        -------
        list of dict
            The manifest's records, one per scenario, in the ensemble's order.
        """
        folder = self._folder(directory)
        folder.mkdir(parents=True, exist_ok=True)
        retry = self.retry_failed if retry_failed is None else retry_failed
        previous = {r["scenario"]: r for r in read_manifest(folder)}
        records: dict[str, dict[str, Any]] = {}
        todo: list[Scenario] = []
        for s in self.scenarios:
            old = previous.get(s.name, {})
            if s.error:
                records[s.name] = self._record(s, status="failed", error=s.error, wall_time=0.0)
            elif (folder / f"{s.name}.nc").is_file():
                rec = {**old, **self._record(s, status="complete")}
                rec.setdefault("wall_time", "")
                records[s.name] = rec
            elif old.get("status") == "failed" and not retry:
                records[s.name] = {**old, **self._record(s, status="failed")}
            else:
                records[s.name] = self._record(s, status="pending")
                todo.append(s)
        if limit is not None:
            todo = todo[: max(0, int(limit))]
        self._write(folder, records)
        if not todo:
            return [records[s.name] for s in self.scenarios]
        args = [(s.name, self.source, list(s.overrides), str(folder), self.base_dir) for s in todo]
        by_name = {s.name: s for s in todo}

        def done(record: dict[str, Any]) -> None:
            s = by_name[record["scenario"]]
            record.pop("traceback", None)
            records[s.name] = {**self._record(s), **record}
            self._write(folder, records)
            if on_result is not None:
                on_result(records[s.name])

        if client is None:
            bar = _bar(len(todo), progress)
            for a in args:
                done(run_scenario(*a))
                bar.update(1)
            bar.close()
        else:
            with open_client(client, workers) as c:
                self._map(c, args, done, progress)
        return [records[s.name] for s in self.scenarios]

    def _map(self, client, args, done, progress) -> None:
        from distributed import as_completed

        warm_cache()
        futures = [
            client.submit(run_scenario, *a, key=f"runout-scenario-{a[0]}", pure=False) for a in args
        ]
        bar = _bar(len(futures), progress)
        try:
            for future in as_completed(futures):
                try:
                    record = future.result()
                except Exception as exc:  # the worker died too often, or a dask error
                    name = futures.index(future)
                    record = {
                        "scenario": args[name][0],
                        "status": "failed",
                        "error": f"{type(exc).__name__}: {exc}",
                    }
                done(record)
                bar.update(1)
        finally:
            bar.close()
            for f in futures:
                f.release()

    def _record(self, s: Scenario, **values: Any) -> dict[str, Any]:
        return {
            "scenario": s.name,
            **{f"parameter:{k}": v for k, v in s.parameters.items()},
            "overrides": json.dumps(list(s.overrides)),
            **values,
        }

    def _folder(self, directory: str | Path | None) -> Path:
        folder = Path(directory).resolve() if directory is not None else self.directory
        if folder is None:
            raise ValueError("give the ensemble's directory (to the constructor or to run)")
        self.directory = folder
        return folder

    def _write(self, folder: Path, records: Mapping[str, Mapping[str, Any]]) -> None:
        write_manifest(folder, [records[s.name] for s in self.scenarios])

    # -- reading ------------------------------------------------------------------------
    def manifest(self, directory: str | Path | None = None) -> list[dict[str, str]]:
        """The manifest's rows (as text), one per scenario."""
        return read_manifest(self._folder(directory))

    def open(self, directory: str | Path | None = None):
        """The completed scenarios as one Dataset with a ``scenario`` dimension.

        See :func:`open_ensemble`.
        """
        return open_ensemble(self._folder(directory), self.scenarios)


# -- the manifest ------------------------------------------------------------------------
BASE_COLUMNS = ("scenario", "status", "wall_time", "error")


def write_manifest(folder: str | Path, records: Sequence[Mapping[str, Any]]) -> Path:
    """Write ``manifest.csv`` (atomically: to a temporary name, then renamed)."""
    folder = Path(folder)
    columns: dict[str, None] = dict.fromkeys(BASE_COLUMNS)
    for r in records:
        columns.update(dict.fromkeys(k for k in r if k.startswith("parameter:")))
    columns.update(dict.fromkeys(["overrides", "worker"]))
    for r in records:
        columns.update(dict.fromkeys(k for k in r if k.startswith("summary_")))
    path = folder / MANIFEST
    tmp = folder / f".{MANIFEST}.{os.getpid()}.tmp"
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for r in records:
            writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
    os.replace(tmp, path)
    return path


def read_manifest(folder: str | Path) -> list[dict[str, str]]:
    """The rows of ``<folder>/manifest.csv`` (empty when there is none)."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# -- one Dataset -------------------------------------------------------------------------
def open_ensemble(folder: str | Path, scenarios: Sequence[Scenario] | None = None):
    """The completed scenarios of an ensemble folder as one :class:`xarray.Dataset`.

    Parameters
    ----------
    folder : str or Path
        The ensemble's folder (with ``manifest.csv``).
    scenarios : sequence of Scenario, optional
        The scenarios to read (default: every row of the manifest).

    Returns
    -------
    xarray.Dataset
        The peak fields and deposit (``scenario, y, x``, lazily, one dask chunk per
        scenario), the terrain, and along ``scenario``: ``status``, each parameter
        (named by its key, e.g. ``rheology.friction_coefficient``) and the summary
        numbers (``summary_runout_length``, ...). Attributes ``scenarios_total``,
        ``scenarios_failed`` (scenarios recorded as failed, left out) and
        ``scenarios_pending`` (not run yet, left out).

    Raises
    ------
    FileNotFoundError
        If no scenario has a result file.
    ValueError
        If the scenarios' grids differ (they cannot share a map).
    """
    import xarray as xr

    folder = Path(folder)
    rows = {r["scenario"]: r for r in read_manifest(folder)}
    names = [s.name for s in scenarios] if scenarios is not None else list(rows)
    if not names:
        names = sorted(p.stem for p in folder.glob("*.nc") if not p.name.startswith("."))
    files = [folder / f"{n}.nc" for n in names]
    have = [n for n, f in zip(names, files, strict=True) if f.is_file()]
    failed = [n for n in names if rows.get(n, {}).get("status") == "failed" and n not in have]
    pending = [n for n in names if n not in have and n not in failed]
    if not have:
        raise FileNotFoundError(f"{folder}: no completed scenario has a result file yet")
    _check_grids(folder, have)
    paths = [folder / f"{n}.nc" for n in have]
    keep = [*PEAK_VARIABLES, "topographic__elevation"]

    def pick(ds):
        return ds[[v for v in keep if v in ds]]

    ds = xr.open_mfdataset(
        paths,
        combine="nested",
        concat_dim="scenario",
        data_vars=[v for v in PEAK_VARIABLES],
        coords="minimal",
        compat="override",
        join="exact",
        preprocess=pick,
        decode_timedelta=False,
        parallel=False,
    )
    ds = ds.assign_coords(scenario=("scenario", have))
    attrs_list = []
    for p in paths:
        with xr.open_dataset(p, decode_timedelta=False) as one:
            attrs_list.append(dict(one.attrs))
    ds["status"] = ("scenario", [a.get("status", "complete") for a in attrs_list])
    params: dict[str, None] = {}
    for n in have:
        params.update(dict.fromkeys(k for k in rows.get(n, {}) if k.startswith("parameter:")))
    for col in params:
        values = [_number(rows.get(n, {}).get(col, "")) for n in have]
        ds[col.partition(":")[2]] = ("scenario", values)
        ds[col.partition(":")[2]].attrs["long_name"] = f"scene setting {col.partition(':')[2]}"
    for key in SUMMARY_KEYS:
        values = [float(a.get(f"summary_{key}", np.nan)) for a in attrs_list]
        ds[f"summary_{key}"] = ("scenario", values)
    ds["config_hash"] = ("scenario", [str(a.get("config_hash", "")) for a in attrs_list])
    ds.attrs = {
        "title": f"runout ensemble {folder.name}",
        "source": f"runout {__version__} (runout.hazard)",
        "ensemble_directory": str(folder),
        "scenarios_total": len(names),
        "scenarios_complete": len(have),
        "scenarios_failed": len(failed),
        "scenarios_pending": len(pending),
        "failed_scenarios": json.dumps(failed),
    }
    return ds


def _number(text: str) -> Any:
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def _check_grids(folder: Path, names: Sequence[str]) -> None:
    import netCDF4

    reference = None
    for n in names:
        with netCDF4.Dataset(folder / f"{n}.nc") as nc:
            x, y = np.asarray(nc["x"][:]), np.asarray(nc["y"][:])
        if reference is None:
            reference = (n, x, y)
            continue
        n0, x0, y0 = reference
        if (
            x.shape != x0.shape
            or y.shape != y0.shape
            or not (np.array_equal(x, x0) and np.array_equal(y, y0))
        ):
            raise ValueError(
                f"the scenarios' grids differ: {n0} is {y0.size} x {x0.size} nodes "
                f"from ({x0[0]:g}, {y0[0]:g}), {n} is {y.size} x {x.size} from "
                f"({x[0]:g}, {y[0]:g}); an ensemble Dataset needs one grid (do not vary "
                "the terrain's spacing or extent within one ensemble)"
            )


# -- helpers -----------------------------------------------------------------------------
def _from_scene(source: Any, base_dir: str | None, n: int | None, seed: int | None):
    """The sweep, sample, n and seed of the scene's ``[ensemble]`` table (the arguments
    ``n`` and ``seed``, when given, win); Nones if the scene has none."""
    from runout.hazard._client import _resolve

    try:
        config = _resolve(source, [], base_dir).ensemble
    except Exception:  # an unreadable scene fails per scenario, with its message
        config = None
    if config is None:
        return None, None, n, seed
    sweep = {key: list(values) for key, values in config.sweep} or None
    sample = {key: bounds for key, bounds in config.sample} or None
    n = n if n is not None else config.n
    seed = seed if seed is not None else (config.seed if config.seed is not None else 0)
    return sweep, sample, n, seed


def _source(scene: Any) -> tuple[Any, str | None]:
    from runout.scene.schema import Scene

    if isinstance(scene, Scene):
        if scene.source is not None:
            return str(scene.source), None
        if scene.text:
            import tomllib

            return tomllib.loads(scene.text), str(Path.cwd())
        raise ValueError(
            "an Ensemble needs a scene file, a shipped example's name, a dict, or a Scene "
            "read from one (this Scene has neither a file nor its text)"
        )
    if isinstance(scene, Path):
        return str(scene.resolve()), None
    if isinstance(scene, str):
        path = Path(scene)
        return (str(path.resolve()) if path.is_file() else scene), None
    if isinstance(scene, Mapping):
        return json.loads(json.dumps(dict(scene))), str(Path.cwd())
    raise TypeError(f"scene: a path, an example's name, a dict or a Scene, not {scene!r}")


def _source_label(source: Any) -> Any:
    return source if isinstance(source, str) else json.dumps(source, sort_keys=True)


def _as_overrides(item: Sequence[str] | Mapping[str, Any]) -> dict[str, Any]:
    from runout.scene.schema import parse_override

    if isinstance(item, Mapping):
        return dict(item)
    if isinstance(item, str):
        item = [item]
    out: dict[str, Any] = {}
    for text in item:
        parts, value = parse_override(text)
        out[".".join(parts)] = value
    return out


def _parameter_sets(sweep, sample, n, vary, seed) -> list[dict[str, Any]]:
    sets: list[dict[str, Any]] = []
    swept = _sweep(sweep) if sweep else []
    sampled = _latin_hypercube(sample, n, seed) if sample else []
    if swept and sampled:
        sets = [{**a, **b} for a, b in itertools.product(swept, sampled)]
    else:
        sets = swept or sampled
    if vary:
        for key, values in vary.items():
            sets.extend({key: v} for v in _values(key, values))
    return sets


def _values(key: str, values: Any) -> list[Any]:
    if isinstance(values, str) or not isinstance(values, Iterable):
        raise TypeError(f"{key}: a list of values, got {values!r}")
    out = list(values)
    if not out:
        raise ValueError(f"{key}: an empty list of values")
    return out


def _sweep(sweep: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    keys = list(sweep)
    lists = [_values(k, sweep[k]) for k in keys]
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*lists)]


def _latin_hypercube(sample: Mapping[str, Any], n: int | None, seed: int | None):
    from scipy.stats import qmc

    if n is None or int(n) < 1:
        raise ValueError("sample needs n, the number of points (n >= 1)")
    keys = list(sample)
    unit = qmc.LatinHypercube(d=len(keys), seed=seed).random(int(n))
    out = []
    for row in unit:
        point = {}
        for key, u in zip(keys, row, strict=True):
            spec = sample[key]
            if hasattr(spec, "ppf"):
                point[key] = float(spec.ppf(u))
            else:
                low, high = (float(v) for v in spec)
                if not high > low:
                    raise ValueError(f"{key}: (low, high) with high > low, got {spec!r}")
                point[key] = float(low + u * (high - low))
        out.append(point)
    return out


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, enabled: bool | None):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="scenario", desc="ensemble")


_WARM = False


def warm_cache() -> float:
    """Compile (or load from Numba's cache) the solver's kernels in this process.

    Runs a tiny scene once per process, so that workers started afterwards find the
    kernels in Numba's on-disk cache instead of each compiling them. Returns the time
    it took (s; 0 when already done in this process).
    """
    global _WARM
    if _WARM:
        return 0.0
    import tempfile

    from runout.scene.runner import prepare, run_prepared

    started = time.perf_counter()
    scene = {
        "terrain": {"synthetic": "inclined_plane", "spacing": 10.0},
        "release": {"polygons": [[[10, 35], [40, 35], [40, 65], [10, 65]]], "thickness": 2.0},
        "rheology": {"model": "Voellmy", "friction_coefficient": 0.3,
                     "turbulence_coefficient": 500.0},
        "run": {"end_time": 2.0, "threads": 1},
    }  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        prepared = prepare(scene, output=Path(tmp) / "warm.nc")
        run_prepared(prepared, progress=False)
    _WARM = True
    return time.perf_counter() - started
