"""Real terrain: runout against AvaFrame com1DFA on the four alpine DEMs.

Runs the scenes of ``../shared/data/real-terrain`` (avaKot, avaWog, avaHit, avaGar: real
5 m DEMs with their release polygons, 1 m slope-normal release) with Coulomb μ = 0.45
and Voellmy μ = 0.155, ξ = 4000 m/s² (density 2000 kg/m³), under both stop criteria
(``rest``: the default, everything thicker than the arrival threshold at rest;
``energy``: kinetic energy below 1 % of its peak, AvaFrame's default), optionally at
coarser grids, and prints one table with AvaFrame's numbers next to ours. The metrics
are those of ``benchmarks/avaframe_peer.py`` (the same definitions on both sides):

* runout length L: horizontal distance from the highest DEM cell whose centre lies in
  the release polygons to the farthest cell centre whose peak thickness exceeds the
  threshold (0.1 m, AvaFrame's; 0.01 m, our summary's arrival threshold);
* travel angle atan(H / L), H the drop between those two cells;
* peak speed and pressure: maxima over the map; affected area: cells above the
  threshold × cell area (planar);
* spikes: among cells whose eight neighbours were all reached, the largest ratio of a
  cell's peak speed to the largest of its neighbours' (the real-terrain issue asks for
  none above 1.5);
* free fall: the cells (reached) whose peak speed exceeds 1.05 × free fall from twice
  the release's height above its highest cell, and the largest ratio to that bound (the
  check of the slope stability map, :mod:`runout.bench.stability_slopes`, see
  :func:`free_fall_excess`).

``--avaframe-python /path/to/avaframe-venv/bin/python`` runs AvaFrame in the same
benchmark run (through ``benchmarks/avaframe_peer.py``, in AvaFrame's own virtual
environment), so that both wall times come from one sitting; ``--avaframe-json`` reuses
the results of an earlier peer run instead; ``--remeasure`` recomputes the metrics of the
records in ``--out`` from that run's result files in ``--work`` (after a metric is added
or changed; nothing is run, wall times are kept). Example::

    python benchmarks/real_terrain.py --data ../shared/data/real-terrain \\
        --avaframe-python /work/ava/bin/python --out benchmarks/results/real_terrain.json
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.path import Path as PolygonPath

import runout
from runout.constants import GRAVITY

MODELS = {
    "coulomb": {"model": "Coulomb", "friction_angle": math.degrees(math.atan(0.45))},
    "voellmy": {
        "model": "Voellmy",
        "friction_coefficient": 0.155,
        "turbulence_coefficient": 4000.0,
    },
}
CRITERIA = {"rest": 0.0, "energy": 0.01}
THRESHOLDS = (0.1, 0.01)


def scene_for(data: Path, site: str, model: str, criterion: str, coarsen: int) -> dict:
    """The scene (as tables) of one site, model, stop criterion and grid."""
    release = json.loads((data / site / "release.json").read_text())
    return {
        "scene": {"name": f"{site}_{model}_{criterion}_c{coarsen}"},
        "terrain": {"path": str(data / site / "dem.asc"), "coarsen": coarsen},
        "release": {"polygons": release["polygons"], "thickness": 1.0},
        "rheology": {**MODELS[model], "density": 2000.0},
        "run": {
            "end_time": 400.0,
            "output_interval": 20.0,
            "stop_energy_fraction": CRITERIA[criterion],
            "threads": 2,
        },
    }


def release_cells(ds, polygons) -> np.ndarray:
    """At each node of the result: whether its cell's centre lies in the polygons."""
    X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
    inside = np.zeros(X.shape, dtype=bool)
    points = np.column_stack([X.ravel(), Y.ravel()])
    for polygon in polygons:
        inside |= PolygonPath(np.asarray(polygon)).contains_points(points).reshape(X.shape)
    return inside


def release_top(ds, inside: np.ndarray) -> tuple[float, float, float]:
    """Position and elevation of the highest release cell (``inside``: :func:`release_cells`)."""
    X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
    z = ds["topographic__elevation"].values
    k = np.unravel_index(np.argmax(np.where(inside & np.isfinite(z), z, -np.inf)), z.shape)
    return float(X[k]), float(Y[k]), float(z[k])


def speed_spike(speed: np.ndarray, reached: np.ndarray, floor: float = 0.0) -> float:
    """Largest ratio of a cell's peak speed to its eight neighbours' largest, over the
    cells whose eight neighbours were all reached and whose peak speed is at least
    ``floor`` (1 or less: no spike)."""
    s = np.where(reached, speed, np.nan)
    pad = np.pad(s, 1, constant_values=np.nan)
    shifts = [
        pad[1 + dj : pad.shape[0] - 1 + dj, 1 + di : pad.shape[1] - 1 + di]
        for dj in (-1, 0, 1)
        for di in (-1, 0, 1)
        if (dj, di) != (0, 0)
    ]
    neighbours = np.stack(shifts)
    full = reached & np.all(np.isfinite(neighbours), axis=0) & (speed >= floor)
    if not full.any():
        return math.nan
    top = np.max(neighbours, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(full & (top > 0), s / top, np.nan)
    return float(np.nanmax(ratio))


def free_fall_excess(ds, inside: np.ndarray, thickness: float = 1.0, tolerance: float = 0.05):
    """Cells faster than free fall from twice the release's height above its top.

    The bound of the slope stability map on a real DEM: ``(1 + tolerance)
    √(2 g (z_head − z_low))`` with ``z_head`` the largest ``z_up + 2 h₀ cosθ`` over the
    release cells ``inside`` (:func:`release_cells`; ``z_up``, ``z_low`` a cell's highest
    and lowest point on its tangent plane, ``z ± ½ Δx (|∂z/∂x| + |∂z/∂y|)``). On a
    frictionless plane a dam break's edges reach it exactly; resistance only lowers it.
    Returns the number of reached cells (peak thickness at least the arrival threshold)
    above it and the largest ratio of peak speed to it.
    """
    x = ds["x"].values
    z = ds["topographic__elevation"].values
    dx = float(abs(x[1] - x[0]))
    zy, zx = np.gradient(z, dx)
    reach = 0.5 * dx * (np.abs(zx) + np.abs(zy))
    cos = 1.0 / np.sqrt(1.0 + zx**2 + zy**2)
    top = np.where(inside & np.isfinite(z + reach), z + reach + 2.0 * thickness * cos, -np.inf)
    z_head = float(np.max(top))
    with np.errstate(invalid="ignore"):
        bound = (1.0 + tolerance) * np.sqrt(
            2.0 * GRAVITY * np.clip(z_head - (z - reach), 0.0, None)
        )
    speed = np.nan_to_num(ds["flow__speed_max"].values)
    reached = np.nan_to_num(ds["flow__thickness_max"].values) >= ds.attrs.get(
        "run_arrival_threshold", 0.01
    )
    checked = reached & np.isfinite(bound) & (bound > 0.0)
    ratio = np.divide(speed, bound, out=np.zeros_like(speed), where=checked)
    return int(np.count_nonzero(ratio > 1.0)), float(ratio.max())


def metrics(ds, polygons) -> dict:
    """The benchmark's numbers of one result Dataset."""
    inside = release_cells(ds, polygons)
    xt, yt, zt = release_top(ds, inside)
    X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
    z = ds["topographic__elevation"].values
    h = np.nan_to_num(ds["flow__thickness_max"].values)
    speed = np.nan_to_num(ds["flow__speed_max"].values)
    cell = float(
        abs(ds["x"].values[1] - ds["x"].values[0]) * abs(ds["y"].values[1] - ds["y"].values[0])
    )
    dist = np.hypot(X - xt, Y - yt)
    over_free_fall = free_fall_excess(ds, inside)
    out = {
        "peak_speed": float(speed.max()),
        "peak_pressure_kPa": float(np.nanmax(ds["flow__pressure_max"].values)) / 1e3,
        "peak_thickness": float(h.max()),
        "spike": speed_spike(speed, h >= ds.attrs.get("run_arrival_threshold", 0.01)),
        "spike_1ms": speed_spike(speed, h >= ds.attrs.get("run_arrival_threshold", 0.01), 1.0),
        "free_fall_cells": over_free_fall[0],
        "free_fall_ratio": over_free_fall[1],
        "simulated_time": float(ds.attrs.get("summary_simulated_time", math.nan)),
        "wall_time": float(ds.attrs.get("wall_time", math.nan)),
        "status": ds.attrs.get("status"),
    }
    for th in THRESHOLDS:
        mask = (h > th) & np.isfinite(z)
        key = f"{th:g}"
        if not mask.any():
            continue
        k = np.unravel_index(np.argmax(np.where(mask, dist, -1.0)), dist.shape)
        L = float(dist[k])
        H = zt - float(z[k])
        out[f"runout_{key}"] = L
        out[f"travel_angle_{key}"] = math.degrees(math.atan2(H, L))
        out[f"area_{key}"] = float(mask.sum() * cell)
    return out


def run_ours(data: Path, site: str, model: str, criterion: str, coarsen: int, work: Path) -> dict:
    polygons = json.loads((data / site / "release.json").read_text())["polygons"]
    scene = scene_for(data, site, model, criterion, coarsen)
    out = work / f"{scene['scene']['name']}.nc"
    started = time.perf_counter()
    ds = runout.run(scene, output=out, progress=False)
    wall = time.perf_counter() - started
    record = {"site": site, "model": model, "criterion": criterion, "coarsen": coarsen}
    record.update(metrics(ds, polygons))
    record["wall_time_call"] = wall
    ds.close()
    return record


def run_avaframe(
    python: str, data: Path, sites, models, work: Path, mesh_cell_size: float | None = None
) -> list[dict]:
    """AvaFrame com1DFA through ``avaframe_peer.py`` in its own environment (on a mesh of
    ``mesh_cell_size`` m, resampling the DEM, when given; at the DEM's cell size else)."""
    out = work / "avaframe_results.json"
    peer = Path(__file__).with_name("avaframe_peer.py")
    mesh = [] if mesh_cell_size is None else ["--mesh-cell-size", repr(float(mesh_cell_size))]
    subprocess.run(
        [python, str(peer), "--data", str(data), "--sites", ",".join(sites),
         "--models", ",".join(models), "--work", str(work / "avaframe"), "--out", str(out),
         *mesh],
        check=True,
    )  # fmt: skip
    return json.loads(out.read_text())["records"]


def peer_numbers(record: dict) -> dict:
    """AvaFrame's record (``avaframe_peer.py``) in our metric names."""
    return {
        "peak_speed": record["max_pfv_ms"],
        "peak_pressure_kPa": record["max_ppr_kPa"],
        "runout_0.1": record["runout_length_m"],
        "travel_angle_0.1": record["travel_angle_deg"],
        "area_0.1": record["area_gt_0.1_m2"],
        "runout_0.01": record.get("runout_length_0.01_m"),
        "area_0.01": record.get("area_gt_0.01_m2"),
        "simulated_time": record.get("end_time_s"),
        "wall_time": record.get("wall_time_total_s"),
    }


def table(ours: list[dict], peers: dict) -> str:
    head = (
        "| site | model | stop | coarsen | L 0.1 m | Δ AvaFrame | angle | peak speed | Δ | "
        "area 0.1 m (ha) | ratio | spike (≥ 1 m/s) | sim. time | wall | AvaFrame wall |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for r in ours:
        p = peers.get((r["site"], r["model"]))

        def rel(key, r=r, p=p):
            if not p or key not in p or key not in r:
                return ""
            return f"{100 * (r[key] / p[key] - 1):+.1f} %"

        area = r.get("area_0.1", math.nan) / 1e4
        ratio = f"{r['area_0.1'] / p['area_0.1']:.2f}" if p and "area_0.1" in p else ""
        rows.append(
            f"| {r['site']} | {r['model']} | {r['criterion']} | {r['coarsen']} | "
            f"{r.get('runout_0.1', math.nan):.0f} m | {rel('runout_0.1')} | "
            f"{r.get('travel_angle_0.1', math.nan):.1f}° | {r['peak_speed']:.1f} m/s | "
            f"{rel('peak_speed')} | {area:.1f} | {ratio} | {r['spike']:.2f} "
            f"({r['spike_1ms']:.2f}) | "
            f"{r['simulated_time']:.0f} s | {r['wall_time_call']:.1f} s | "
            f"{(p or {}).get('wall_time', math.nan):.0f} s |"
        )
    return head + "\n".join(rows) + "\n"


def remeasure(data: Path, work: Path | None, out: Path) -> int:
    """Recompute the metrics of the records in ``out`` from the result files in ``work``.

    Each record's file is ``work / <site>_<model>_<criterion>_c<coarsen>.nc`` (the name
    :func:`run_ours` gives it); the records keep their wall times. The table is rebuilt.
    """
    import xarray as xr

    if work is None or not work.is_dir():
        print(f"--remeasure needs --work, the directory of the run's files: {work}",
              file=sys.stderr)  # fmt: skip
        return 2
    results = json.loads(out.read_text())
    for rec in results["ours"]:
        name = f"{rec['site']}_{rec['model']}_{rec['criterion']}_c{rec['coarsen']}.nc"
        polygons = json.loads((data / rec["site"] / "release.json").read_text())["polygons"]
        with xr.open_dataset(work / name) as ds:
            measured = metrics(ds, polygons)
        for key in ("wall_time", "simulated_time", "status"):
            measured.pop(key, None)
        rec.update(measured)
    peers = {tuple(k.split("/")): v for k, v in results["avaframe"].items()}
    results["table"] = table(results["ours"], peers)
    out.write_text(json.dumps(results, indent=1))
    print(results["table"])
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data/real-terrain"))
    parser.add_argument("--sites", default="avaKot,avaWog,avaHit,avaGar")
    parser.add_argument("--models", default="coulomb,voellmy")
    parser.add_argument("--criteria", default="rest,energy")
    parser.add_argument("--coarsen", default="1", help="comma-separated factors, e.g. 1,2,4")
    parser.add_argument("--avaframe-python", help="python of an environment with avaframe")
    parser.add_argument("--avaframe-json", type=Path, help="results of an earlier peer run")
    parser.add_argument("--work", type=Path, help="directory for the result files")
    parser.add_argument("--out", type=Path, default=Path("real_terrain.json"))
    parser.add_argument(
        "--remeasure",
        action="store_true",
        help="recompute the metrics of the records in --out from the files in --work",
    )
    args = parser.parse_args(argv)
    if args.remeasure:
        return remeasure(args.data, args.work, args.out)
    if not args.data.is_dir():
        print(f"no real-terrain data at {args.data}", file=sys.stderr)
        return 2
    sites = args.sites.split(",")
    models = args.models.split(",")
    work = args.work or Path(tempfile.mkdtemp(prefix="runout-real-terrain-"))
    work.mkdir(parents=True, exist_ok=True)
    peers = {}
    if args.avaframe_python:
        records = run_avaframe(args.avaframe_python, args.data, sites, models, work)
    elif args.avaframe_json:
        records = json.loads(args.avaframe_json.read_text())["records"]
    else:
        records = []
    for rec in records:
        peers[(rec["site"], rec["model"])] = peer_numbers(rec)
    ours = []
    for site in sites:
        for model in models:
            for criterion in args.criteria.split(","):
                for coarsen in (int(c) for c in args.coarsen.split(",")):
                    rec = run_ours(args.data, site, model, criterion, coarsen, work)
                    ours.append(rec)
                    print(json.dumps(rec), flush=True)
    text = table(ours, peers)
    print(text)
    args.out.write_text(
        json.dumps(
            {
                "runout_version": runout.__version__,
                "ours": ours,
                "avaframe": {f"{s}/{m}": v for (s, m), v in peers.items()},
                "table": text,
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
