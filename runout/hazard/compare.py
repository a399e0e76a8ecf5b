"""Rheology comparison runs: one scene under several rheologies, side by side.

>>> parse_rheology("Voellmy friction_coefficient=0.15 turbulence_coefficient=500")
{'model': 'Voellmy', 'friction_coefficient': 0.15, 'turbulence_coefficient': 500.0}
"""

from __future__ import annotations

import csv
import math
import time
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ComparisonResult", "compare", "parse_rheology"]

COLUMNS = (
    "label",
    "model",
    "parameters",
    "status",
    "runout_length",
    "travel_angle",
    "affected_area",
    "max_thickness",
    "max_speed",
    "max_pressure",
    "deposit_volume",
    "wall_time",
    "error",
)
"""Columns of ``comparison.csv`` (SI units, angles in degrees), then the arrival times."""


def parse_rheology(text: str) -> dict[str, Any]:
    """``"Model key=value ..."`` as a ``[rheology]`` table."""
    parts = text.split()
    if not parts:
        raise ValueError("an empty rheology; expected 'Model key=value ...'")
    table: dict[str, Any] = {"model": parts[0]}
    for item in parts[1:]:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"{item!r} in {text!r}: expected key=value")
        try:
            table[key] = float(value)
        except ValueError:
            raise ValueError(f"{item!r} in {text!r}: the value must be a number") from None
    return table


@dataclass
class ComparisonResult:
    """What :func:`compare` wrote.

    Attributes
    ----------
    table : list of dict
        One row per rheology (the columns of :data:`COLUMNS` and ``arrival_<i>``).
    files : dict
        ``{label: result file}`` of the runs that completed.
    figures : list of Path
        The side-by-side maps and the section plot.
    csv : Path
    """

    table: list[dict[str, Any]]
    files: dict[str, Path]
    figures: list[Path]
    csv: Path


def _raw_scene(scene: str | Path | Mapping[str, Any]) -> tuple[dict[str, Any], Path, str]:
    if isinstance(scene, Mapping):
        return dict(scene), Path.cwd(), "scene"
    from runout.scene.examples import scene_path

    path = scene_path(scene)
    return tomllib.loads(path.read_text(encoding="utf-8")), path.parent.resolve(), path.stem


def compare(
    scene: str | Path | Mapping[str, Any],
    rheologies: Sequence[str | Mapping[str, Any]],
    directory: str | Path,
    *,
    overrides: Sequence[str] = (),
    section: tuple[tuple[float, float], tuple[float, float]] | None = None,
    points: Sequence[tuple[float, float]] = (),
    labels: Sequence[str] | None = None,
    path: Any = None,
    path_width: float = 600.0,
    path_field: str = "flow__pressure_max",
    path_threshold: float = 1e3,
) -> ComparisonResult:
    """Run ``scene`` under each rheology, write maps, a section plot and a table.

    Parameters
    ----------
    scene : str, Path or dict
        A scene file, a shipped example's name, or a dict of tables.
    rheologies : sequence of str or dict
        ``"Voellmy friction_coefficient=0.15 turbulence_coefficient=500"`` or a
        ``[rheology]`` table; each replaces the scene's whole ``[rheology]`` table (the
        scene's ``density`` is kept when the entry gives none).
    directory : str or Path
        Where the result files (``<label>.nc``), ``comparison.csv``,
        ``deposit.png``, ``speed.png`` and ``section.png`` go.
    overrides : sequence of str
        ``section.key=value`` settings for every run.
    section : ((x0, y0), (x1, y1)), optional
        The longitudinal section; default from the top of the release to the farthest
        point any run reached.
    points : sequence of (x, y)
        Points whose arrival time (s; ``inf`` when never reached) goes into the table.
    labels : sequence of str, optional
        Names of the runs (default ``1-Voellmy``, ``2-Bingham``, ...).
    path : (n, 2) points or a JSON file of lines, optional
        A thalweg: the table gains ``path_runout``, the runout along it
        (:func:`runout.hazard.along_path` of ``path_field`` above ``path_threshold``
        in cross-sections ``path_width`` wide, AIMEC's measure).

    Returns
    -------
    ComparisonResult
    """
    from runout.hazard.plots import plot_side_by_side
    from runout.scene.results import open_result
    from runout.scene.runner import prepare, run_prepared
    from runout.scene.schema import parse_scene

    data, base, _ = _raw_scene(scene)
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    tables = [parse_rheology(r) if isinstance(r, str) else dict(r) for r in rheologies]
    if labels is None:
        labels = [f"{i + 1}-{t['model']}" for i, t in enumerate(tables)]
    rows: list[dict[str, Any]] = []
    files: dict[str, Path] = {}
    for label, table in zip(labels, tables, strict=True):
        table = dict(table)
        density = data.get("rheology", {}).get("density")
        if density is not None and "density" not in table:
            table["density"] = density
        params = {k: v for k, v in table.items() if k != "model"}
        row: dict[str, Any] = {
            "label": label,
            "model": table.get("model"),
            "parameters": " ".join(f"{k}={v:g}" for k, v in params.items()),
        }
        started = time.perf_counter()
        try:
            s = parse_scene({**data, "rheology": table}, base_dir=base, overrides=overrides)
            out = folder / f"{label}.nc"
            summary = run_prepared(prepare(s, output=out), progress=False)
            files[label] = out
            row.update(
                status=summary.status,
                runout_length=summary.runout_length,
                travel_angle=summary.travel_angle,
                affected_area=summary.affected_area,
                max_thickness=summary.max_thickness,
                max_speed=summary.max_speed,
                max_pressure=summary.max_pressure,
                deposit_volume=summary.deposit_volume,
                wall_time=summary.wall_time,
                error="",
            )
        except Exception as exc:
            row.update(
                status="failed",
                error=f"{type(exc).__name__}: {exc}",
                wall_time=time.perf_counter() - started,
            )
        rows.append(row)
    results = {label: open_result(path).load() for label, path in files.items()}
    for ds in results.values():
        ds.close()
    for row in rows:
        ds = results.get(row["label"])
        for i, (px, py) in enumerate(points):
            row[f"arrival_{i}"] = _arrival(ds, px, py) if ds is not None else math.nan
        if path is not None:
            from runout.hazard.path import along_path

            row["path_runout"] = (
                along_path(ds, path, path_field, path_threshold, path_width).runout
                if ds is not None
                else math.nan
            )
    csv_path = folder / "comparison.csv"
    columns = list(COLUMNS) + [f"arrival_{i}" for i in range(len(points))]
    columns += ["path_runout"] if path is not None else []
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    figures: list[Path] = []
    if results:
        names, dss = list(results), list(results.values())
        for field, stem in (("deposit__thickness", "deposit"), ("flow__speed_max", "speed")):
            plot_side_by_side(dss, names, field, path=folder / f"{stem}.png")
            figures.append(folder / f"{stem}.png")
        line = section or _default_section(dss)
        if line is not None:
            _plot_sections(dss, names, line, folder / "section.png")
            figures.append(folder / "section.png")
    return ComparisonResult(rows, files, figures, csv_path)


def _arrival(ds, x: float, y: float) -> float:
    t = ds["flow__arrival_time"].sel(x=x, y=y, method="nearest").item()
    return float(t) if np.isfinite(t) else math.inf


def _default_section(dss):
    best = None
    for ds in dss:
        a = ds.attrs
        if "release_top_x" not in a or "summary_farthest_point_x" not in a:
            continue
        length = float(a.get("summary_runout_length", 0.0))
        if best is None or length > best[0]:
            best = (
                length,
                (float(a["release_top_x"]), float(a["release_top_y"])),
                (float(a["summary_farthest_point_x"]), float(a["summary_farthest_point_y"])),
            )
    if best is None or best[0] <= 0:
        return None
    return best[1], best[2]


def _sample(ds, name: str, px, py):
    from scipy.interpolate import RegularGridInterpolator

    values = np.nan_to_num(np.asarray(ds[name].values, dtype=float))
    f = RegularGridInterpolator(
        (ds["y"].values, ds["x"].values), values, bounds_error=False, fill_value=np.nan
    )
    return f(np.column_stack([py, px]))


def _plot_sections(dss, names, line, path: Path) -> None:
    from matplotlib.figure import Figure

    (x0, y0), (x1, y1) = line
    length = math.hypot(x1 - x0, y1 - y0)
    s = np.linspace(0.0, length, 300)
    px = x0 + (x1 - x0) * s / max(length, 1e-12)
    py = y0 + (y1 - y0) * s / max(length, 1e-12)
    fig = Figure(figsize=(10, 6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(1, 1))
    z = _sample(dss[0], "topographic__elevation", px, py)
    top.fill_between(s, np.nanmin(z) - 1.0, z, color="0.85")
    top.plot(s, z, color="0.3", lw=1.0, label="terrain")
    for ds, name in zip(dss, names, strict=True):
        h = _sample(ds, "flow__thickness_max", px, py)
        d = _sample(ds, "deposit__thickness", px, py)
        (line_,) = bottom.plot(s, h, lw=1.3, label=f"{name}: peak thickness")
        bottom.plot(s, d, lw=1.0, ls="--", color=line_.get_color(), label=f"{name}: deposit")
        top.plot(s, np.where(h > 0, z + h, np.nan), color=line_.get_color(), lw=1.0)
    top.set_ylabel("elevation (m)")
    top.set_title(f"section ({x0:.0f}, {y0:.0f}) → ({x1:.0f}, {y1:.0f})")
    bottom.set_xlabel("distance along the section (m)")
    bottom.set_ylabel("thickness, bed-normal (m)")
    bottom.legend(fontsize=7, ncol=2)
    for a in (top, bottom):
        a.grid(alpha=0.3)
    fig.savefig(path, dpi=120)


# -- the CLI command -----------------------------------------------------------------------
def _cmd_compare(args) -> int:
    import sys

    from runout.scene import SceneError

    points = []
    for text in args.point or []:
        try:
            x, y = (float(v) for v in text.split(","))
        except ValueError:
            print(f"runout: error: --point {text!r}: expected x,y", file=sys.stderr)
            return 2
        points.append((x, y))
    try:
        result = compare(
            args.scene,
            args.rheology,
            args.output,
            overrides=args.set or [],
            points=points,
            path=args.path,
            path_width=args.path_width,
            path_threshold=args.path_threshold,
        )
    except (SceneError, ValueError, KeyError, FileNotFoundError) as exc:
        print(f"runout: error: {exc}", file=sys.stderr)
        return 2
    for row in result.table:
        if row["status"] == "failed":
            print(f"  {row['label']:20s} failed: {row['error']}")
        else:
            along = f"  along the path {row['path_runout']:8.1f} m" if "path_runout" in row else ""
            print(
                f"  {row['label']:20s} runout {row['runout_length']:8.1f} m  "
                f"angle {row['travel_angle']:5.1f}°  wall {row['wall_time']:6.2f} s{along}"
            )
    print(result.csv)
    for f in result.figures:
        print(f)
    return 0 if result.files else 1


def add_compare_command(sub) -> None:
    """Add ``runout compare`` to the ``runout`` subparsers."""
    p = sub.add_parser(
        "compare",
        help="run a scene under several rheologies, side by side",
        description="Run the same scene under each --rheology ('Model key=value ...', "
        "replacing the scene's [rheology] table) and write side-by-side maps of deposit "
        "and peak speed, the longitudinal sections on one plot, and comparison.csv "
        "(runout length, travel angle, affected area, peaks, deposit volume, wall time).",
    )
    p.add_argument("scene", metavar="SCENE", help="scene file (.toml) or example name")
    p.add_argument(
        "--rheology",
        action="append",
        required=True,
        metavar="'MODEL key=value ...'",
        help="a rheology (repeat)",
    )
    p.add_argument("--point", action="append", metavar="x,y", help="arrival time at a point")
    p.add_argument(
        "--path",
        metavar="FILE",
        help="a thalweg (JSON of lines): the table gains the runout along it (AIMEC)",
    )
    p.add_argument(
        "--path-width", type=float, default=600.0, help="cross-section width (m, default 600)"
    )
    p.add_argument(
        "--path-threshold",
        type=float,
        default=1e3,
        help="peak pressure (Pa) the runout along the path counts (default 1000)",
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override for every run")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_cmd_compare)
