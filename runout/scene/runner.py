"""Running a scene: terrain, release and solver set up, snapshots streamed, summary made.

:func:`prepare` does everything that can fail on bad input — reading and checking the
scene, the DEM, the release — before any computation; :func:`run` then runs the
depth-averaged solver, streaming snapshots to the result file
(:class:`~runout.scene.results.ResultWriter`), and returns the result as an
:class:`xarray.Dataset`.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from runout._version import __version__
from runout.scene.errors import SceneError, SceneWarning, Terminated
from runout.scene.raster import RasterError, read_raster
from runout.scene.release import Release, build_release
from runout.scene.schema import Scene, load_scene, parse_scene
from runout.scene.summary import RunSummary, summarize
from runout.scene.terrain import Terrain, apply_boundaries, load_terrain

__all__ = ["PreparedRun", "default_output", "prepare", "resolve_scene", "run", "run_prepared"]


def _solver():
    """The solver's public names (imported when a run starts, not with the package)."""
    from runout.depthavg import DepthAveragedFlow, InstabilityError, bed_surface_area

    return DepthAveragedFlow, InstabilityError, bed_surface_area


def resolve_scene(
    scene: Scene | str | Path | Mapping[str, Any], overrides: Sequence[str] = ()
) -> Scene:
    """A :class:`Scene` from a scene, a scene file or shipped example's name, or a dict.

    Parameters
    ----------
    scene : Scene, str, Path or dict
        A scene; the path of a scene file, or the name of a shipped example (``"demo"``;
        a file of that name takes precedence); or a dict of its tables.
    overrides : sequence of str
        ``"section.key=value"`` settings over a scene file or dict.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        For a scene file that is missing (and no example) or invalid.
    """
    if isinstance(scene, Scene):
        if overrides:
            raise TypeError("overrides apply to scene files and dicts; use dataclasses.replace")
        return scene
    if isinstance(scene, str | Path):
        return load_scene(scene, overrides)
    if isinstance(scene, Mapping):
        return parse_scene(scene, overrides=overrides)
    raise TypeError(f"expected a Scene, a path or a dict, got {type(scene).__name__}")


@dataclass
class PreparedRun:
    """A scene checked and placed on its grid, ready to run.

    Attributes
    ----------
    scene : Scene
    terrain : Terrain
        Grid with elevation, node status, ``flow__thickness`` (the release) and, with
        entrainment, ``erodible__thickness``.
    release : Release
    rheology : runout.rheology.Rheology
    bed_area : ndarray
        At-node bed surface area (m²).
    output : Path
        The result file.
    notes : list of str
        Warnings about the scene (also issued as :class:`SceneWarning`).
    written : list of Path
        The rasters and maps ``[output]`` asked for, once the run has written them.
    """

    scene: Scene
    terrain: Terrain
    release: Release
    rheology: Any
    bed_area: NDArray[np.float64]
    output: Path
    notes: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)


def default_output(scene: Scene) -> Path:
    """The result file of a run that is not given one (``-o`` / ``output=``).

    ``[output] path``, else ``<scene name>.nc`` next to the scene file (in the current
    folder for a scene without a file, and for a shipped example, whose folder is part of
    the installed package). A run on coarsened terrain (``[terrain] coarsen = n > 1``,
    e.g. ``--set terrain.coarsen=4``) gets ``_coarsen<n>`` appended to the file's stem,
    so that a quick look never overwrites the full-resolution result of the same scene.
    """
    from runout.scene.examples import is_example

    shipped = scene.source is not None and is_example(scene.source)
    if scene.output.path is not None:
        path = Path.cwd() / scene.output.path.name if shipped else scene.output.path
    elif scene.source is not None and not shipped:
        path = scene.source.parent / f"{scene.name}.nc"
    else:
        path = Path.cwd() / f"{scene.name}.nc"
    factor = scene.terrain.coarsen
    if factor > 1:
        path = path.with_name(f"{path.stem}_coarsen{factor}{path.suffix}")
    return path


def _output_path(scene: Scene, output: str | Path | None) -> Path:
    path = Path(output) if output is not None else default_output(scene)
    if path.suffix.lower() != ".nc":
        raise SceneError(
            f"output {path}: expected a netCDF file name ending in .nc",
            key="output.path",
            value=str(path),
            source=_label(scene),
        )
    return path.resolve()


def _label(scene: Scene) -> str:
    return str(scene.source) if scene.source else f"<scene {scene.name}>"


def prepare(
    scene: Scene | str | Path | Mapping[str, Any],
    *,
    output: str | Path | None = None,
    overrides: Sequence[str] = (),
) -> PreparedRun:
    """Check a scene and set up its grid, without running anything.

    Parameters
    ----------
    scene : Scene, str, Path or dict
        As for :func:`run`: a scene, a scene file, a shipped example's name, or a dict.
    output : str or Path, optional
        The result file; default :func:`default_output`.
    overrides : sequence of str
        ``"section.key=value"`` settings over a scene file or dict.

    Returns
    -------
    PreparedRun

    Raises
    ------
    SceneError
        For any problem with the scene, its files or its release.
    """
    scene = resolve_scene(scene, overrides)
    label = _label(scene)
    out = _output_path(scene, output)
    try:
        terrain = load_terrain(scene.terrain)
    except (RasterError, OSError, ImportError) as exc:
        raise SceneError(
            f"[terrain] path: {exc}",
            key="terrain.path",
            value=str(scene.terrain.path),
            source=label,
        ) from exc
    except ValueError as exc:
        raise SceneError(f"[terrain]: {exc}", key="terrain", source=label) from exc
    apply_boundaries(terrain, scene.run.boundaries)
    *_, bed_surface_area = _solver()
    bed_area = np.asarray(bed_surface_area(terrain.grid), dtype=float)
    release = build_release(scene.release, terrain, bed_area, label)
    grid = terrain.grid
    grid.add_field("flow__thickness", release.thickness.copy(), at="node", clobber=True)
    if scene.run.entrainment_coefficient > 0.0:
        grid.add_field(
            "erodible__thickness", _erodible(scene, terrain, label), at="node", clobber=True
        )
    notes = list(terrain.notes) + list(release.notes)
    for note in notes:
        warnings.warn(note, SceneWarning, stacklevel=2)
    return PreparedRun(scene, terrain, release, scene.rheology.build(), bed_area, out, notes)


def _erodible(scene: Scene, terrain: Terrain, label: str) -> NDArray[np.float64]:
    run = scene.run
    if run.erodible_thickness_file is None:
        return np.full(terrain.grid.number_of_nodes, float(run.erodible_thickness or 0.0))
    key = "run.erodible_thickness"
    try:
        raster = read_raster(run.erodible_thickness_file)
    except (RasterError, OSError, ImportError) as exc:
        raise SceneError(f"[run] erodible_thickness: {exc}", key=key, source=label) from exc
    if terrain.source is None or not raster.same_geometry(terrain.source):
        raise SceneError(
            f"[run] erodible_thickness: {run.erodible_thickness_file} is not on the terrain's grid",
            key=key,
            source=label,
        )
    if np.nanmin(raster.values) < 0.0:
        raise SceneError(
            f"[run] erodible_thickness: {run.erodible_thickness_file} has negative values",
            key=key,
            source=label,
        )
    values = np.nan_to_num(raster.values, nan=0.0)
    from runout.scene.raster import Raster

    return terrain.resample(Raster(values, raster.spacing, raster.xy_of_lower_left))


def _attributes(prepared: PreparedRun) -> dict[str, Any]:
    scene, rheology = prepared.scene, prepared.rheology
    params = rheology.parameters()
    run = scene.run
    attrs: dict[str, Any] = {
        "title": scene.name,
        "summary": scene.description or None,
        "source": f"runout {__version__} depth-averaged solver (runout.depthavg)",
        "history": f"runout run {scene.source or scene.name}"
        + "".join(f" --set {o}" for o in scene.overrides),
        "runout_version": __version__,
        "scene": scene.text or json.dumps(scene.to_dict(), indent=1),
        "scene_file": str(scene.source) if scene.source else None,
        "scene_overrides": json.dumps(list(scene.overrides)),
        "scene_config": json.dumps(scene.to_dict(), sort_keys=True),
        "config_hash": scene.config_hash(),
        "rheology": rheology.name,
        "rheology_parameters": json.dumps(params),
        **{f"rheology_{k}": float(v) for k, v in params.items()},
        "terrain": prepared.terrain.description,
        "crs": prepared.terrain.crs_name,
        "run_end_time": run.end_time,
        "run_output_interval": run.snapshot_interval,
        "run_cfl": run.cfl,
        "run_order": run.order,
        "run_wet_threshold": run.wet_threshold,
        "run_arrival_threshold": run.arrival_threshold,
        "run_entrainment_coefficient": run.entrainment_coefficient,
        "run_rest_speed": run.rest_speed,
        "run_stop_energy_fraction": run.stop_energy_fraction,
        "run_curvature": int(run.curvature),
        "run_seal_deposits": int(run.seal_deposits),
        "run_boundaries": json.dumps(run.boundaries),
        "release_volume": prepared.release.volume,
        "release_inflow_volume": prepared.release.inflow_volume,
        "release_area": prepared.release.area,
    }
    if prepared.release.top is not None:
        attrs.update(
            dict(
                zip(
                    ("release_top_x", "release_top_y", "release_top_z"),
                    prepared.release.top,
                    strict=True,
                )
            )
        )
    return attrs


class _Progress:
    """The progress bar: time simulated, steps, peak speed now, volume in motion.

    A run that ends at rest (``stop_at_rest``, the default) usually stops well before
    ``end_time``, which is only an upper bound: then the bar says so and shows no
    estimate of the time remaining (it would be one for the whole ``end_time``); a run
    to ``end_time`` shows the estimate.
    """

    def __init__(self, end_time: float, enabled: bool | None, stop_at_rest: bool = True):
        from tqdm.auto import tqdm

        if enabled is None:
            enabled = sys.stderr.isatty()
        if stop_at_rest:
            fmt = (
                "{l_bar}{bar}| {n:.1f} s simulated, at most {total:.0f} s "
                "(ends when at rest) [{elapsed}{postfix}]"
            )
        else:
            fmt = "{l_bar}{bar}| {n:.1f}/{total:.0f} s simulated [{elapsed}<{remaining}{postfix}]"
        self.bar = tqdm(
            total=end_time,
            unit="s",
            disable=not enabled,
            dynamic_ncols=True,
            bar_format=fmt,
        )

    def update(self, flow, steps: int | None) -> None:
        if self.bar.disable:
            return
        at = flow.grid.at_node
        speed = at["flow__speed"] if "flow__speed" in at else None
        vmax = float(np.max(speed)) if speed is not None and speed.size else 0.0
        parts = [] if steps is None else [f"{steps} steps"]
        parts += [f"max {vmax:.1f} m/s", f"{flow.moving_volume():.0f} m³ moving"]
        self.bar.n = min(float(flow.time), self.bar.total)
        self.bar.set_postfix_str(", ".join(parts), refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


class _Sigterm:
    """While a run goes, SIGTERM stops it like Ctrl-C: :class:`Terminated` is raised.

    So a run ended by a scheduler or ``kill`` closes its result file as interrupted
    instead of leaving ``status = "running"``. While the model steps (``stepping``), the
    handler raises at once, so the run stops within one batch of solver steps as Ctrl-C
    does, however far apart its output ticks are; while a tick writes a snapshot or draws
    the progress bar, it only notes the signal, and the run raises when the tick is done
    (:meth:`check`); a second SIGTERM raises at once. Installed only where the default
    action (end the process on the spot) would apply: in the main thread, and when the
    caller has no SIGTERM handler of its own.
    """

    def __init__(self) -> None:
        self.pending = False
        self.stepping = False
        self._installed = False

    def __enter__(self) -> _Sigterm:
        sigterm = getattr(signal, "SIGTERM", None)
        if (
            sigterm is not None
            and threading.current_thread() is threading.main_thread()
            and signal.getsignal(sigterm) is signal.SIG_DFL
        ):
            signal.signal(sigterm, self._handler)
            self._installed = True
        return self

    def _handler(self, signum, frame) -> None:
        if self.pending:
            raise Terminated("terminated by a second SIGTERM")
        self.pending = True
        if self.stepping:
            self.stepping = False
            raise Terminated("terminated by SIGTERM")

    def check(self) -> None:
        """Raise :class:`Terminated` if SIGTERM arrived."""
        if self.pending:
            raise Terminated("terminated by SIGTERM")

    def __exit__(self, *exc) -> None:
        if self._installed:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            self._installed = False


def _steps(flow) -> int | None:
    for name in ("steps", "step_count", "n_steps", "number_of_steps"):
        value = getattr(flow, name, None)
        if isinstance(value, int | np.integer):
            return int(value)
    return None


def run_prepared(
    prepared: PreparedRun,
    *,
    progress: bool | None = None,
    callback: Callable[[Any], None] | None = None,
) -> RunSummary:
    """Run a :class:`PreparedRun`, writing its result file; returns the summary.

    Parameters
    ----------
    prepared : PreparedRun
        From :func:`prepare`.
    progress : bool, optional
        Show a progress bar; default when stderr is a terminal.
    callback : callable, optional
        ``callback(flow)`` after each snapshot is written; if it raises, the run stops,
        the file keeps every snapshot written so far, and the exception propagates.

    Returns
    -------
    RunSummary

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (SIGINT), or as :class:`~runout.scene.errors.Terminated` on SIGTERM
        (when the caller has no SIGTERM handler of its own): the result file is closed
        with ``status = "interrupted: ..."`` and keeps every snapshot written so far.
    runout.depthavg.InstabilityError
        If the solver blows up; the file keeps what was written until then.
    """
    from runout.scene.results import ResultWriter

    DepthAveragedFlow, InstabilityError, _ = _solver()
    scene, terrain, release = prepared.scene, prepared.terrain, prepared.release
    run = scene.run
    grid = terrain.grid
    started = _time.perf_counter()
    flow = DepthAveragedFlow(
        grid,
        prepared.rheology,
        cfl=run.cfl,
        order=run.order,
        wet_threshold=run.wet_threshold,
        arrival_threshold=run.arrival_threshold,
        entrainment_coefficient=run.entrainment_coefficient,
        rest_speed=run.rest_speed,
        stop_energy_fraction=run.stop_energy_fraction,
        curvature=run.curvature,
        seal_deposits=run.seal_deposits,
        **({"threads": run.threads} if run.threads else {}),
    )
    model = flow
    dem = scene.dem
    if dem is not None and dem.enabled and dem.zones:
        from runout.coupling import CoupledFlow
        from runout.coupling.scene import zones_from_config
        from runout.dem import Fluid

        try:
            zones = zones_from_config(dem, grid)
            fluid = Fluid(density=dem.fluid_density) if dem.fluid_density > 0 else None
            model = CoupledFlow(flow, zones, fluid=fluid, seed=dem.seed)
        except (TypeError, ValueError) as exc:
            raise SceneError(
                f"[dem] {exc}", key="dem", source=str(scene.source or scene.name)
            ) from exc
    for inflow in release.inflows:
        flow.add_inflow(inflow.nodes, inflow.times, inflow.discharges)
    held = float(flow.total_volume())
    if release.volume > 0 and not math.isclose(held, release.volume, rel_tol=1e-6, abs_tol=1e-9):
        note = (
            f"the grid holds {held:.6g} m³ of the {release.volume:.6g} m³ released "
            "(material on nodes the solver does not count)"
        )
        prepared.notes.append(note)
        warnings.warn(note, SceneWarning, stacklevel=2)
    interval = run.snapshot_interval
    # the solver calls back at every multiple of the tick; snapshots every `every` ticks
    every = max(1, math.ceil(interval / (run.end_time / 200.0)))
    tick = interval / every
    bar = _Progress(run.end_time, progress, run.stop_at_rest)
    attrs = _attributes(prepared)
    attrs["release_volume_on_grid"] = held
    writer = ResultWriter(
        prepared.output,
        grid,
        terrain.nodata,
        scene.output.fields,
        crs_wkt=terrain.crs_wkt,
        attrs=attrs,
        precision=scene.output.precision,
        compression=scene.output.compression,
    )

    sigterm = _Sigterm()
    vtk_dir = None
    if model is not flow and dem is not None and dem.vtk:
        vtk_dir = prepared.output.parent / f"{prepared.output.stem}_vtk"

    def on_tick(f) -> None:
        sigterm.stepping = False  # a SIGTERM from here on waits for the tick's end
        sigterm.check()
        t = float(f.time)
        k = round(t / interval)
        due = abs(t - k * interval) <= 1e-9 * max(1.0, t)
        if due and (writer.last_time is None or t > writer.last_time):
            writer.write_snapshot(f)
            if vtk_dir is not None:
                f.write_vtk(vtk_dir)
            if callback is not None:
                callback(f)
        bar.update(f, _steps(f))
        sigterm.check()
        sigterm.stepping = True

    status = "complete"
    try:
        with sigterm, writer:
            try:
                sigterm.stepping = True
                try:
                    reached = model.run_until(
                        run.end_time,
                        output_interval=tick,
                        callback=on_tick,
                        progress=False,
                        stop_at_rest=run.stop_at_rest,
                    )
                finally:
                    sigterm.stepping = False
            except InstabilityError as exc:
                status = f"unstable: {exc}"
                writer.finish(
                    status=status,
                    deposit=False,
                    attrs={"wall_time": _time.perf_counter() - started},
                )
                raise
            if writer.last_time is None or float(model.time) > writer.last_time:
                writer.write_snapshot(model)
            wall = _time.perf_counter() - started
            summary = _summary(prepared, model, wall, status)
            writer.finish(
                status=status,
                attrs={
                    "simulated_time": float(reached),
                    "stopped_at_rest": int(reached < run.end_time - 1e-9),
                    "wall_time": wall,
                    **summary.as_attrs(),
                },
            )
    finally:
        bar.close()
    sigterm.check()  # a SIGTERM after the last tick: the file is complete, the run stops here
    prepared.written = _write_extras(prepared)
    return summary


def _summary(prepared: PreparedRun, flow, wall: float, status: str) -> RunSummary:
    grid = prepared.terrain.grid
    at = grid.at_node

    core = grid.status_at_node == grid.BC_NODE_IS_CORE

    def field(name, fill=np.nan):
        # landlab's at_node.get() does not return present fields; boundary nodes hold the
        # solver's ghost copies, so only core nodes count
        values = at[name] if name in at else np.full(grid.number_of_nodes, np.nan)
        return np.where(core, values, fill)

    return summarize(
        x=grid.x_of_node,
        y=grid.y_of_node,
        elevation=at["topographic__elevation"],
        bed_area=np.where(core, prepared.bed_area, 0.0),
        thickness_max=field("flow__thickness_max"),
        speed_max=field("flow__speed_max"),
        pressure_max=field("flow__pressure_max"),
        arrival_time=field("flow__arrival_time"),
        deposit=field("deposit__thickness"),
        top=prepared.release.top,
        mass_balance=flow.mass_balance(),
        simulated_time=float(flow.time),
        wall_time=wall,
        steps=_steps(flow),
        status=status,
    )


def _write_extras(prepared: PreparedRun) -> list[Path]:
    """The rasters and maps ``[output]`` asks for, next to the result file."""
    out = prepared.scene.output
    if not (out.rasters or out.maps):
        return []
    from runout.scene.export import export_rasters
    from runout.scene.maps import plot_map
    from runout.scene.results import open_result

    written: list[Path] = []
    stem = prepared.output.stem + "_"
    with open_result(prepared.output) as ds:
        written += export_rasters(
            ds, prepared.output.parent, out.rasters, fmt=out.raster_format, stem=stem
        )
        for name in out.maps:
            plot_map(ds, name, path=prepared.output.parent / f"{stem}{name}.png")
            written.append(prepared.output.parent / f"{stem}{name}.png")
    return written


def run(
    scene: Scene | str | Path | Mapping[str, Any],
    output: str | Path | None = None,
    *,
    overrides: Sequence[str] = (),
    progress: bool | None = False,
    callback: Callable[[Any], None] | None = None,
):
    """Run a scene and return its result.

    Parameters
    ----------
    scene : Scene, str, Path or dict
        A scene, the path of a scene file (TOML), the name of a shipped example
        (``"demo"``, see ``runout examples``; a file of that name takes precedence), or a
        dict of its tables.
    output : str or Path, optional
        The result file; default ``[output] path``, else ``<scene name>.nc`` next to the
        scene file (in the current folder for a scene without a file or a shipped
        example); with ``_coarsen<n>`` appended to the stem for a run on coarsened
        terrain (see :func:`default_output`).
    overrides : sequence of str
        ``"section.key=value"`` settings over a scene file or dict.
    progress : bool, optional
        Show a progress bar (``None``: when stderr is a terminal).
    callback : callable, optional
        ``callback(flow)`` after each snapshot is written.

    Returns
    -------
    xarray.Dataset
        The result file, opened lazily (see :func:`runout.open_result`); the run's summary
        is in its ``summary_*`` attributes.

    Raises
    ------
    SceneError
        Before any computation, for a scene that cannot run.
    runout.depthavg.InstabilityError
        If the solver blows up; the file keeps what was written until then.
    KeyboardInterrupt
        On Ctrl-C, or as :class:`~runout.scene.errors.Terminated` on SIGTERM: the file is
        closed with ``status = "interrupted: ..."`` and keeps the snapshots written.
    """
    from runout.scene.results import open_result

    prepared = prepare(scene, output=output, overrides=overrides)
    run_prepared(prepared, progress=progress, callback=callback)
    return open_result(prepared.output)
