"""The ``runout`` command.

``runout run SCENE.toml``
    run a scene, with a progress bar and a summary at the end;
``runout plot RESULT.nc``
    a hillshaded map of a field, or a longitudinal section (``--profile``);
``runout info RESULT.nc``
    what a result file holds;
``runout export RESULT.nc``
    the peak fields as ESRI ASCII or GeoTIFF rasters for GIS;
``runout examples``
    the scenes that ship with runout (``--copy DIR`` to get editable copies);
``runout demo``
    a debris flow down a channel onto a fan, its maps, and the rheology figure;
``runout ensemble SCENE.toml``
    an ensemble of scenarios (sweeps, Latin-hypercube samples) on dask.distributed;
``runout hazard DIR``
    hazard maps (exceedance, quantiles, intensity classes) of an ensemble;
``runout compare SCENE.toml``
    the same scene under several rheologies, side by side;
``runout bench``
    speed against accuracy and stability of the solvers on exact solutions.

Exit status: 0 on success, 2 for a scene or file that cannot be used, 3 when the
solver goes unstable, 130 when interrupted (Ctrl-C), 143 when terminated (SIGTERM); an
interrupted or terminated run leaves its result file closed, with the status
``interrupted: ...`` and every snapshot written until then.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from runout._version import __version__

EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 3
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM, as a shell reports a process ended by it
DEFAULT_PLOT_FIELD = "flow__thickness_max"


def demo_models():
    """The models of the rheology demo, with realistic debris-flow parameters."""
    from runout import rheology as rh

    return [
        rh.Newtonian(viscosity=1000.0),
        rh.Bingham(yield_stress=1000.0, viscosity=500.0),
        rh.Bagnold.from_grains(grain_diameter=0.1, solid_concentration=0.6),
        rh.Johnson(yield_stress=500.0, coefficient=465.0),
        rh.Chen(
            cohesion=500.0,
            friction_angle=5.0,
            consistency=500.0,
            normal_consistency=100.0,
            exponent=1.5,
        ),
        rh.Quadratic(yield_stress=500.0, viscosity=200.0, dispersive_coefficient=50.0),
        rh.Voellmy(friction_coefficient=0.1, turbulence_coefficient=500.0),
        rh.Coulomb(friction_angle=30.0, pore_pressure_ratio=0.5),
        rh.Frictionless(),
    ]


def _error(message: str) -> None:
    print(f"runout: error: {message}", file=sys.stderr)


_default_showwarning = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None):
    from runout.scene.errors import SceneWarning

    if issubclass(category, SceneWarning):
        print(f"runout: note: {message}", file=sys.stderr)
    else:
        _default_showwarning(message, category, filename, lineno, file, line)


def _describe(prepared) -> str:
    grid = prepared.terrain.grid
    release = prepared.release
    rheology = prepared.rheology
    params = ", ".join(f"{k} = {v:g}" for k, v in rheology.parameters().items())
    lines = [
        f"scene      {prepared.scene.name}"
        + (f" — {prepared.scene.description}" if prepared.scene.description else ""),
        f"terrain    {prepared.terrain.description}; {grid.shape[0]} x {grid.shape[1]} nodes "
        f"at {grid.dx:g} m"
        + (f" x {grid.dy:g} m" if grid.dy != grid.dx else "")
        + (
            f", {int(prepared.terrain.nodata.sum())} without data"
            if prepared.terrain.nodata.any()
            else ""
        ),
        f"release    {release.volume:.1f} m³ on {release.area:.0f} m²"
        + (
            f", {release.inflow_volume:.1f} m³ by {len(release.inflows)} hydrograph(s)"
            if release.inflows
            else ""
        ),
        f"rheology   {rheology.name} ({params})",
        f"run        to {prepared.scene.run.end_time:g} s, snapshots every "
        f"{prepared.scene.run.snapshot_interval:g} s",
        f"result     {prepared.output}",
    ]
    return "\n".join(lines)


def _run_scene(
    scene: str | Path,
    output: str | None,
    overrides: Sequence[str],
    progress: bool | None,
):
    """Prepare, run and summarise a scene (a file or an example's name).

    Returns (exit code, prepared or None).
    """
    from runout.scene import SceneError
    from runout.scene.runner import prepare, run_prepared
    from runout.scene.summary import format_summary

    try:
        prepared = prepare(scene, output=output, overrides=overrides)
    except SceneError as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT, None
    print(_describe(prepared), flush=True)
    from runout.depthavg import InstabilityError

    try:
        summary = run_prepared(prepared, progress=progress)
    except InstabilityError as exc:
        _error(f"the run went unstable: {exc}")
        print(
            f"the result file keeps the snapshots written so far: {prepared.output}",
            file=sys.stderr,
        )
        return EXIT_UNSTABLE, prepared
    except KeyboardInterrupt as exc:
        from runout.scene.errors import Terminated

        what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
        print(f"\n{what}; {prepared.output} holds the snapshots written so far", file=sys.stderr)
        return (EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED), prepared
    print()
    print(format_summary(summary))
    print(f"\nresult: {prepared.output}")
    return 0, prepared


def _overrides(args) -> list[str]:
    return list(args.set or [])


def _cmd_run(args: argparse.Namespace) -> int:
    code, prepared = _run_scene(args.scene, args.output, _overrides(args), args.progress)
    if code == 0:
        if prepared.written:
            print("\nmaps and rasters:")
            for path in prepared.written:
                print(f"  {path}")
        else:
            print(
                f"maps: runout plot {prepared.output} [FIELD] "
                "(or [output] maps and rasters in the scene)"
            )
    return code


def _parse_point_pair(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"expected x0,y0,x1,y1 (four numbers), got {text!r}")
    return (values[0], values[1]), (values[2], values[3])


def _open(path: str):
    from runout.scene.results import open_result

    try:
        return open_result(path)
    except FileNotFoundError as exc:
        _error(str(exc))
    except (OSError, ValueError) as exc:
        _error(f"{path}: not a readable result file ({exc})")
    return None


def _cmd_plot(args: argparse.Namespace) -> int:
    from runout.scene.maps import plot_map, plot_section

    if args.field_name and args.field and args.field_name != args.field:
        _error(f"two fields given ({args.field_name} and --field {args.field}): give one")
        return EXIT_BAD_INPUT
    field = args.field_name or args.field or DEFAULT_PLOT_FIELD
    ds = _open(args.result)
    if ds is None:
        return EXIT_BAD_INPUT
    result = Path(args.result)
    with ds:
        try:
            if args.profile is not None:
                start, end = args.profile
                out = Path(args.output or result.with_name(f"{result.stem}_section.png"))
                plot_section(ds, start, end, time=args.time, path=out)
            else:
                out = Path(args.output or result.with_name(f"{result.stem}_{field}.png"))
                plot_map(ds, field, time=args.time, path=out)
        except (KeyError, ValueError) as exc:
            _error(exc.args[0] if exc.args else str(exc))
            return EXIT_BAD_INPUT
    print(f"wrote {out.resolve()}")
    return 0


_RASTER_SUFFIXES = (".asc", ".txt", ".tif", ".tiff")


def _cmd_info(args: argparse.Namespace) -> int:
    from runout.scene.info import describe_raster, describe_result
    from runout.scene.raster import RasterError

    path = Path(args.result)
    if path.is_file() and path.suffix.lower() == ".toml":
        _error(
            f"{path}: a scene file, not a result file; `runout run {path}` runs it and "
            "writes the result (.nc) that runout info describes"
        )
        return EXIT_BAD_INPUT
    if path.is_file() and not _is_netcdf(path):
        try:
            print(describe_raster(path))
            return 0
        except ImportError as exc:  # a GeoTIFF without the geo extra
            _error(str(exc))
        except RasterError as exc:
            reason = str(exc).removeprefix(f"{path}: ")
            _error(
                f"{path}: neither a result file (.nc, written by runout run) nor a raster "
                f"({', '.join(_RASTER_SUFFIXES)}); runout info describes those ({reason})"
            )
        return EXIT_BAD_INPUT
    ds = _open(args.result)
    if ds is None:
        return EXIT_BAD_INPUT
    with ds:
        print(describe_result(ds, Path(args.result)))
    return 0


def _is_netcdf(path: Path) -> bool:
    """Whether the file starts like netCDF (classic ``CDF``, or netCDF4's HDF5 signature)."""
    with open(path, "rb") as f:
        head = f.read(8)
    return head.startswith(b"CDF") or head.startswith(b"\x89HDF\r\n\x1a\n")


def _cmd_export(args: argparse.Namespace) -> int:
    from runout.scene.export import EXPORTABLE, check_fields, export_rasters

    ds = _open(args.result)
    if ds is None:
        return EXIT_BAD_INPUT
    result = Path(args.result)
    fields = args.fields or list(EXPORTABLE[:5])
    with ds:
        try:
            check_fields(ds, fields)
        except ValueError as exc:
            _error(f"{result}: {exc}")
            return EXIT_BAD_INPUT
        try:
            written = export_rasters(
                ds,
                args.output_dir or result.parent,
                fields,
                fmt=args.format,
                stem=f"{result.stem}_",
            )
        except ImportError as exc:
            _error(str(exc))
            return EXIT_BAD_INPUT
    for path in written:
        print(f"wrote {path.resolve()}")
    return 0


def _cmd_examples(args: argparse.Namespace) -> int:
    from runout.scene.examples import ExamplesExistError, copy_examples, list_examples

    if args.copy:
        try:
            written = copy_examples(args.copy, force=args.force)
        except ExamplesExistError as exc:
            _error(
                f"{len(exc.paths)} file(s) in {Path(args.copy).resolve()} differ from the "
                "shipped examples (edited copies?) and would be overwritten; nothing was "
                "copied. Copy into another folder, or add --force to overwrite them:\n"
                + "\n".join(f"  {p.resolve()}" for p in exc.paths)
            )
            return EXIT_BAD_INPUT
        for path in written:
            print(f"wrote {path.resolve()}")
        if not written:
            print(f"{Path(args.copy).resolve()} already holds the examples, unchanged")
        return 0
    examples = list_examples()
    width = max(len(e.name) for e in examples)
    print(
        "Scenes that ship with runout (run one with `runout run NAME`, "
        "or get editable copies with `runout examples --copy DIR`):\n"
    )
    for e in examples:
        print(f"  {e.name:<{width}}  {e.description}")
    print(f"\nfolder: {examples[0].path.parent}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    import numpy as np

    from runout.rheology import plot_profiles
    from runout.scene.examples import DEMO, example_path
    from runout.scene.export import export_rasters
    from runout.scene.maps import plot_map, plot_section
    from runout.scene.results import open_result

    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    code, prepared = _run_scene(
        example_path(DEMO), str(out / f"{DEMO}.nc"), _overrides(args), args.progress
    )
    if code != 0:
        return code
    written = []
    with open_result(prepared.output) as ds:
        for field, name in (
            ("flow__thickness_max", "peak_thickness"),
            ("flow__speed_max", "peak_speed"),
            ("flow__pressure_max", "peak_pressure"),
            ("deposit__thickness", "deposit"),
        ):
            plot_map(ds, field, path=out / f"{name}.png")
            written.append(out / f"{name}.png")
        release = np.nan_to_num(ds["release__thickness"].values) > 0.0
        y = ds["y"].values
        y_axis = float(y[np.nonzero(release)[0]].mean()) if release.any() else float(y.mean())
        x = ds["x"].values
        plot_section(ds, (float(x[0]), y_axis), (float(x[-1]), y_axis), path=out / "section.png")
        written.append(out / "section.png")
        written += export_rasters(ds, out, fmt="asc", stem="")
    figure = plot_profiles(demo_models(), depth=2.0, slope=15.0, path=out / "rheology_profiles.png")
    print("\nmaps and rasters:")
    for path in written:
        print(f"  {path.resolve()}")
    print(f"rheology comparison (h = 2 m, slope 15°): {figure.resolve()}")
    return 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scene key, e.g. --set rheology.friction_coefficient=0.2 "
        "(TOML value; repeat for several)",
    )
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show the progress bar",
    )
    bar.add_argument(
        "--no-progress",
        dest="progress",
        action="store_false",
        help="never show the progress bar (default: when stderr is a terminal)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``runout`` command."""
    parser = argparse.ArgumentParser(
        prog="runout",
        description="Debris-flow and landslide runout: depth-averaged rheologies on landlab "
        "grids, coupled to a Numba DEM.",
    )
    parser.add_argument("--version", action="version", version=f"runout {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="run a scene file",
        description="Run a scene (a TOML file, or the name of a shipped example; a file "
        "of that name takes precedence) and write its result file.",
    )
    run.add_argument("scene", metavar="SCENE", help="scene file (.toml) or example name")
    run.add_argument(
        "-o",
        "--output",
        metavar="OUT.nc",
        help="result file (default: [output] path, else NAME.nc next to the scene, or in "
        "the current folder for a shipped example; a run on coarsened terrain, e.g. "
        "--set terrain.coarsen=4, writes NAME_coarsen4.nc instead, so that it never "
        "overwrites the full-resolution result)",
    )
    _add_run_options(run)
    run.set_defaults(func=_cmd_run)

    plot = sub.add_parser(
        "plot",
        help="map a field of a result, or draw a section",
        description="Draw a field of a result over the hillshaded terrain "
        "(north up), or a longitudinal section with --profile.",
    )
    plot.add_argument("result", metavar="RESULT.nc")
    plot.add_argument(
        "field_name",
        nargs="?",
        metavar="FIELD",
        help=f"field to map, as with --field (default: {DEFAULT_PLOT_FIELD})",
    )
    plot.add_argument("--field", help=f"field to map (default: {DEFAULT_PLOT_FIELD})")
    plot.add_argument(
        "--time",
        type=float,
        help="time (s) for snapshot fields: the snapshot nearest it is drawn; a time before "
        "the first or after the last snapshot is an error (default: the last snapshot)",
    )
    plot.add_argument(
        "--profile",
        type=_parse_point_pair,
        metavar="x0,y0,x1,y1",
        help="draw the section between two points instead of a map; both must lie on the "
        "grid (`runout info` shows its extent)",
    )
    plot.add_argument(
        "-o", "--output", metavar="MAP.png", help="image file (default: next to the result)"
    )
    plot.set_defaults(func=_cmd_plot)

    info = sub.add_parser(
        "info",
        help="show what a result file holds",
        description="Show what a result file (.nc) holds: grid, CRS, snapshots, variables, "
        "rheology, run settings and summary; given a raster (a DEM: .asc, .tif), its size, "
        "cell size, extent, elevation range and CRS.",
    )
    info.add_argument("result", metavar="RESULT.nc")
    info.set_defaults(func=_cmd_info)

    export = sub.add_parser("export", help="write peak fields as GIS rasters")
    export.add_argument("result", metavar="RESULT.nc")
    export.add_argument("-o", "--output-dir", metavar="DIR", help="folder (default: the result's)")
    export.add_argument(
        "--format",
        choices=("asc", "tif"),
        default="asc",
        help="ESRI ASCII or GeoTIFF (needs the geo extra) (default: %(default)s)",
    )
    export.add_argument(
        "--fields",
        nargs="+",
        metavar="FIELD",
        help="fields to export: fields without a time dimension, e.g. flow__thickness_max, "
        "topographic__elevation (default: the peak fields and the deposit)",
    )
    export.set_defaults(func=_cmd_export)

    examples = sub.add_parser(
        "examples",
        help="list the scenes that ship with runout",
        description="List the shipped scenes, or copy them with their data files, the "
        "Python scripts that use them and their README into a folder.",
    )
    examples.add_argument(
        "--copy",
        metavar="DIR",
        help="copy the scenes, their data, the example scripts (run_*.py, ...) and the "
        "README into DIR; files there that differ from the shipped ones are not "
        "overwritten (the command fails, listing them) unless --force",
    )
    examples.add_argument(
        "--force",
        action="store_true",
        help="with --copy: overwrite files in DIR that differ from the shipped ones",
    )
    examples.set_defaults(func=_cmd_examples)

    demo = sub.add_parser(
        "demo",
        help="run the demonstration and write its maps",
        description="Run a debris flow down a channel onto a fan (a shipped "
        "synthetic scene), write the result, maps, rasters and the rheology "
        "comparison figure into a folder.",
    )
    demo.add_argument(
        "-o",
        "--output-dir",
        default="runout-demo",
        help="folder for the outputs (default: %(default)s)",
    )
    _add_run_options(demo)
    demo.set_defaults(func=_cmd_demo)

    from runout.hazard.cli import add_commands

    add_commands(sub)  # ensemble, hazard, compare
    from runout.bench.cli import add_command as add_bench

    add_bench(sub)  # bench
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``runout`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    with warnings.catch_warnings():
        from runout.scene.errors import SceneWarning

        warnings.simplefilter("always", SceneWarning)
        previous = warnings.showwarning
        warnings.showwarning = _show_warning
        try:
            return int(args.func(args))
        finally:
            warnings.showwarning = previous


if __name__ == "__main__":
    sys.exit(main())
