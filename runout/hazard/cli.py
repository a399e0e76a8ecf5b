"""The ``runout ensemble``, ``runout hazard``, ``runout compare`` and ``runout calibrate``
subcommands."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_commands"]


def _error(message: str) -> None:
    print(f"runout: error: {message}", file=sys.stderr)


def _key_values(text: str) -> tuple[str, list[Any]]:
    from runout.scene.schema import parse_override

    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=v1,v2,...")
    parsed = [parse_override(f"{key.strip()}={v.strip()}")[1] for v in values.split(",")]
    return key.strip(), parsed


def _key_range(text: str) -> tuple[str, tuple[float, float]]:
    key, sep, rng = text.partition("=")
    low, colon, high = rng.partition(":")
    try:
        if not sep or not colon:
            raise ValueError
        bounds = (float(low), float(high))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=low:high") from None
    if not bounds[1] > bounds[0]:
        raise argparse.ArgumentTypeError(f"{text!r}: high must be greater than low")
    return key.strip(), bounds


# -- runout ensemble -----------------------------------------------------------------------
def _cmd_ensemble(args: argparse.Namespace) -> int:
    from runout.hazard.ensemble import Ensemble
    from runout.scene import SceneError

    sweep = dict(args.sweep or [])
    sample = dict(args.sample or [])
    if sample and not args.n:
        _error("--sample needs --n, the number of Latin-hypercube points")
        return 2
    seed = args.seed if args.seed is not None or not (sweep or sample) else 0
    try:
        ens = Ensemble(
            args.scene,
            sweep=sweep or None,
            sample=sample or None,
            n=args.n,
            seed=seed,
            overrides=list(args.set or []),
        )
    except (SceneError, ValueError, TypeError) as exc:
        _error(str(exc))
        return 2
    if args.scheduler:
        client: Any = args.scheduler
    elif args.workers == 0:
        client = None
    else:
        client = "local"
    print(f"ensemble   {len(ens)} scenarios of {args.scene} into {args.output}", flush=True)

    def report(record):
        status = record["status"]
        extra = record.get("error") if status != "complete" else ""
        wall = record.get("wall_time")
        wall = f"{float(wall):6.1f} s" if wall not in (None, "") else ""
        print(f"  {record['scenario']}  {status:9s} {wall}  {extra}".rstrip(), flush=True)

    records = ens.run(
        client,
        workers=args.workers or None,
        directory=args.output,
        retry_failed=not args.skip_failed,
        progress=args.progress,
        on_result=report,
    )
    failed = sum(r["status"] == "failed" for r in records)
    done = sum(r["status"] == "complete" for r in records)
    print(
        f"done       {done} complete, {failed} failed; "
        f"manifest {Path(args.output) / 'manifest.csv'}"
    )
    return 0 if done else 1


# -- runout hazard -------------------------------------------------------------------------
def _cmd_hazard(args: argparse.Namespace) -> int:
    import xarray as xr

    from runout.hazard.ensemble import open_ensemble
    from runout.hazard.maps import SWISS_DEBRIS_FLOW, class_with_probability, exceedance, quantiles
    from runout.hazard.plots import plot_hazard_map
    from runout.scene.export import field_raster
    from runout.scene.raster import write_raster

    try:
        ds = open_ensemble(args.directory)
    except (FileNotFoundError, ValueError) as exc:
        _error(str(exc))
        return 2
    if args.field not in ds:
        _error(f"no field {args.field!r} in the ensemble")
        return 2
    out = Path(args.output) if args.output else Path(args.directory) / "hazard"
    out.mkdir(parents=True, exist_ok=True)
    p = exceedance(ds, args.field, args.threshold).load()
    maps = {p.name: p}
    if args.quantiles:
        qs = quantiles(ds, args.field, args.quantiles)
        for q in qs["quantile"].values:
            name = f"P{round(100 * float(q)):02d}__{args.field}"
            maps[name] = qs.sel(quantile=q, drop=True).rename(name)
    if args.probability is not None:
        c = class_with_probability(ds, args.probability, SWISS_DEBRIS_FLOW)
        maps["intensity_class"] = c.astype(float)
    result = xr.Dataset(maps)
    result["topographic__elevation"] = ds["topographic__elevation"].load()
    n, failed = p.attrs["scenarios"], p.attrs["scenarios_failed"]
    result.attrs = {
        "title": f"hazard maps of {args.directory}",
        "source": ds.attrs.get("source", "runout.hazard"),
        "scenarios": n,
        "scenarios_failed": failed,
    }
    stem = f"exceedance_{args.field}_{args.threshold:g}"
    nc = out / f"{stem}.nc"
    result.to_netcdf(nc)
    written = [nc]
    # each raster's name carries what it depends on, so that runs with another threshold
    # or probability into the same folder add their maps instead of overwriting these
    files = {name: name for name in maps}
    files[p.name] = stem
    if "intensity_class" in maps:
        files["intensity_class"] = f"intensity_class_{args.probability:g}"
    for name in maps:
        written.append(write_raster(out / f"{files[name]}.asc", field_raster(result, name)))
    units = ds[args.field].attrs.get("units", "")
    legend = f"{n} scenarios" + (f", {failed} failed (left out)" if failed else ", none failed")
    png = out / f"{stem}.png"
    plot_hazard_map(
        result,
        p,
        label=f"fraction of scenarios with {args.field} > {args.threshold:g} {units}",
        title=f"P({args.field} > {args.threshold:g} {units})",
        legend=legend,
        path=png,
        vmin=0.0,
        vmax=1.0,
    )
    written.append(png)
    for w in written:
        print(w)
    return 0


# -- registration --------------------------------------------------------------------------
def add_commands(sub) -> None:
    """Add ``ensemble``, ``hazard`` and ``compare`` to the ``runout`` subparsers."""
    ens = sub.add_parser(
        "ensemble",
        help="run an ensemble of scenarios of a scene (dask.distributed)",
        description="Run a scene under a full-factorial sweep and/or a Latin-hypercube "
        "sample of scene keys, on a local dask cluster (default), a scheduler "
        "(--scheduler), or in this process (--workers 0). Scenarios whose result file "
        "exists are skipped: running the same command again resumes.",
    )
    ens.add_argument("scene", metavar="SCENE", help="scene file (.toml) or example name")
    ens.add_argument(
        "--sweep",
        action="append",
        type=_key_values,
        metavar="KEY=v1,v2",
        help="sweep a key over values (repeat: the full-factorial product)",
    )
    ens.add_argument(
        "--sample",
        action="append",
        type=_key_range,
        metavar="KEY=low:high",
        help="sample a key uniformly in [low, high) by Latin hypercube (with --n)",
    )
    ens.add_argument("--n", type=int, help="number of sample points")
    ens.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the sample (default: the scene's [ensemble] seed, else 0)",
    )
    ens.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address")
    ens.add_argument(
        "--workers",
        type=int,
        help="local workers (default: CPU count, at most 4; 0: run in this process)",
    )
    ens.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override for every scenario"
    )
    ens.add_argument(
        "--skip-failed", action="store_true", help="do not retry scenarios that failed before"
    )
    ens.add_argument("--progress", action="store_true", default=None, help="show progress")
    ens.add_argument("-o", "--output", required=True, metavar="DIR", help="ensemble folder")
    ens.set_defaults(func=_cmd_ensemble)

    haz = sub.add_parser(
        "hazard",
        help="hazard maps of an ensemble folder",
        description="Exceedance map (fraction of successful scenarios whose peak field is "
        "strictly greater than the threshold; failed scenarios left out and counted), "
        "optional quantile and intensity-class maps, as netCDF, ESRI ASCII and PNG.",
    )
    haz.add_argument("directory", metavar="DIR", help="folder of `runout ensemble`")
    haz.add_argument("--field", default="flow__pressure_max", help="peak field")
    haz.add_argument("--threshold", type=float, required=True, help="in the field's units")
    haz.add_argument(
        "--quantiles",
        type=float,
        nargs="+",
        metavar="Q",
        help="also quantile maps, e.g. 0.1 0.5 0.9",
    )
    haz.add_argument(
        "--probability",
        type=float,
        help="also the Swiss intensity class reached in at least this fraction of scenarios",
    )
    haz.add_argument("-o", "--output", metavar="OUT", help="folder (default: DIR/hazard)")
    haz.set_defaults(func=_cmd_hazard)

    cal = sub.add_parser(
        "calibrate",
        help="fit scene parameters to an observed event",
        description="Back-analysis: fit parameters (--parameter KEY=low:high) of a scene "
        "to an observed outline (JSON polygons), affected-area mask (raster on the "
        "scene's grid) or runout point, by differential evolution or a Latin hypercube, "
        "on a local dask cluster (default), a scheduler, or in this process "
        "(--workers 0). Writes calibration.csv (every evaluation) and calibration.png.",
    )
    cal.add_argument("scene", metavar="SCENE", help="scene file (.toml) or example name")
    cal.add_argument(
        "--parameter",
        action="append",
        type=_key_range,
        metavar="KEY=low:high",
        help="a parameter and its range (repeat)",
    )
    cal.add_argument("--outline", metavar="FILE", help="observed outline: JSON of polygons")
    cal.add_argument("--mask", metavar="RASTER", help="observed area: a raster, non-zero inside")
    cal.add_argument("--runout-point", metavar="x,y", help="the farthest point reached")
    cal.add_argument(
        "--field", default="flow__thickness_max", help="simulated area: this field ..."
    )
    cal.add_argument("--threshold", type=float, default=0.1, help="... above this (default 0.1)")
    cal.add_argument(
        "--objective",
        default="csi",
        choices=("csi", "f1", "tversky", "runout_distance", "thickness_rmse"),
        help="minimised (csi, f1, tversky as 1 - the score; default csi)",
    )
    cal.add_argument(
        "--method", default="differential_evolution", choices=("differential_evolution", "lhs")
    )
    cal.add_argument("--budget", type=int, default=40, help="evaluations, roughly (default 40)")
    cal.add_argument("--seed", type=int, default=0)
    cal.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address")
    cal.add_argument(
        "--workers", type=int, help="local workers (default: CPU count, at most 4; 0: here)"
    )
    cal.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="override for every evaluation"
    )
    cal.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    cal.set_defaults(func=_cmd_calibrate)

    from runout.hazard.compare import add_compare_command

    add_compare_command(sub)


# -- runout calibrate ----------------------------------------------------------------------
def _observation(args: argparse.Namespace):
    """The observed event of ``runout calibrate`` from its options."""
    from runout.hazard.calibrate import Observation

    kinds = [k for k in ("outline", "mask", "runout_point") if getattr(args, k)]
    if not kinds:
        raise ValueError("give the observed event: --outline, --mask or --runout-point")
    polygons = mask = point = None
    if args.outline:
        doc = json.loads(Path(args.outline).read_text())
        polygons = doc["polygons"] if isinstance(doc, dict) else doc
    if args.mask:
        from runout.scene.raster import read_raster

        mask = np.nan_to_num(read_raster(args.mask).values) != 0.0
    if args.runout_point:
        point = tuple(float(v) for v in args.runout_point.split(","))
        if len(point) != 2:
            raise ValueError(f"--runout-point {args.runout_point!r}: expected x,y")
    return Observation(
        mask=mask, polygons=polygons, runout_point=point, field=args.field,
        threshold=args.threshold,
    )  # fmt: skip


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from runout.hazard.calibrate import calibrate
    from runout.scene import SceneError

    try:
        observed = _observation(args)
        parameters = dict(args.parameter or [])
        if not parameters:
            raise ValueError("give at least one --parameter KEY=low:high")
        if args.scheduler:
            client: Any = args.scheduler
        elif args.workers == 0:
            client = None
        else:
            client = "local"
        result = calibrate(
            args.scene,
            observed,
            parameters,
            objective=args.objective,
            method=args.method,
            budget=args.budget,
            client=client,
            workers=args.workers or None,
            directory=args.output,
            overrides=list(args.set or []),
            seed=args.seed,
        )
    except (SceneError, ValueError, KeyError, FileNotFoundError) as exc:
        _error(str(exc))
        return 2
    out = Path(args.output)
    best = "  ".join(f"{k} = {v:.6g}" for k, v in result.best.items())
    print(f"best       {best}  ({args.objective} objective {result.objective:.4g})")
    print(f"evaluated  {len(result.evaluations)} scenarios in {out}")
    table = out / "calibration.csv"
    keys = list(result.best)
    columns = [*keys, "objective", "status", "scenario"]
    with table.open("w", encoding="utf-8") as fh:
        fh.write(",".join(columns) + "\n")
        for e in result.evaluations:
            fh.write(",".join(str(e.get(c, "")) for c in columns) + "\n")
    result.plot(out / "calibration.png")
    print(table)
    print(out / "calibration.png")
    return 0


def _json(value: Any) -> str:
    return json.dumps(value)
