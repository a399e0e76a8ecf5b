"""A depth-averaged run with DEM zones: :class:`CoupledFlow`.

The depth-averaged solver runs the whole scene; each :class:`~runout.coupling.Zone`
sleeps until material reaches its margin, then holds its material as DEM grains (see
:mod:`runout.coupling._zone_run` for the hand-off). :class:`CoupledFlow` is a
:class:`runout.flowmodel.FlowModel`: the scene runner, the result writer and the maps
drive it as they drive the continuum alone.

Time. While every zone sleeps, the continuum takes exactly the steps of a run without
the zones, in compiled calls of up to :data:`MAX_DORMANT_STEPS` steps that watch the
zones' cells and margins and end after the first step leaving material in one of them
(the driver's sentinel cells; :meth:`CoupledFlow._dormant_steps`): a zone wakes after
the same step as when it is looked at after every step. Once a zone is awake, every
continuum step is an exchange: the capture, the births, the remainders of the cells the
flow has passed handed on, the zone's DEM run to the continuum's time at its own
critical step, the release. The continuum's step is further limited so that no grain
moves more than half a cell between exchanges (the grains leaving the zone are found at
every exchange, before they can cross the margin, which the DEM's terrain window
covers).

Fields. Inside an awake zone the continuum holds no material; the output fields there
(thickness, velocity, speed, their peaks, the arrival time and the deposit) are
coarse-grained from the grains, written to the grid whenever the callback runs and at
the end, and put back to the continuum's own values before it runs again.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from runout.coupling._drag import warn_unrepresented
from runout.coupling._zone_run import ZoneRun
from runout.coupling.zone import Zone
from runout.depthavg import _driver as drv
from runout.flowmodel import check_run_until, next_output_time

__all__ = ["DENSITY_TOLERANCE", "MAX_DORMANT_STEPS", "CoupledFlow"]

DENSITY_TOLERANCE = 1e-3
"""Relative difference allowed between a zone's bulk density and the rheology's."""

MAX_DORMANT_STEPS = 256
"""The most continuum steps taken in one call while every zone sleeps."""


class CoupledFlow:
    """A :class:`~runout.depthavg.DepthAveragedFlow` with DEM zones.

    Parameters
    ----------
    flow : runout.depthavg.DepthAveragedFlow
        The continuum run (its grid, release and settings); it must not have run yet
        or may have run without zones.
    zones : sequence of Zone
        The DEM zones; they must not overlap.
    fluid : runout.dem.Fluid, optional
        The interstitial fluid: its density enters the mixture's bulk density
        ``φ ρ_grain + (1 − φ) ρ_fluid``, which must equal the rheology's density
        (within :data:`DENSITY_TOLERANCE`). None: dry grains (``ρ_fluid = 0``). The fluid
        moves with the grains (see :mod:`runout.coupling._zone_run`).
    seed : int
        Seed of the grains' sizes and of the slots' jitter.
    basal_drag : bool
        Apply the rate-dependent part of the rheology's basal resistance (Voellmy's
        turbulent friction, the viscous or collisional stress of the other laws) to the
        zones' grains as a drag (:mod:`runout.coupling._drag`; nothing for Coulomb and
        Frictionless). False: the grains resist by their contacts only.

    Raises
    ------
    ValueError
        On a zone refused by :meth:`Zone.place`, overlapping zones, or a bulk density
        that differs from the rheology's (the message gives both numbers and the solid
        fraction that would match).
    """

    def __init__(
        self, flow, zones: Sequence[Zone], fluid=None, seed: int = 0, basal_drag: bool = True
    ):
        if not hasattr(flow, "_run_steps"):
            raise TypeError("flow must be a runout.depthavg.DepthAveragedFlow")
        zones = list(zones)
        for k, z in enumerate(zones):
            if not isinstance(z, Zone):
                raise TypeError(f"zones[{k}] must be a runout.coupling.Zone")
        rho_f = 0.0 if fluid is None else float(fluid.density)
        rho = float(flow.rheology.density)
        self.flow = flow
        self.fluid = fluid
        self._zones: list[ZoneRun] = []
        taken = np.zeros(flow.grid.number_of_nodes, dtype=bool)
        for k, z in enumerate(zones):
            cells = z.place(flow.grid)
            label = z.name or f"zone {k}"
            if np.any(taken & cells.inside):
                raise ValueError(f"{label} overlaps another zone")
            taken |= cells.inside
            bulk = z.bulk_density(rho_f)
            if abs(bulk - rho) > DENSITY_TOLERANCE * rho:
                phi = (rho - rho_f) / (z.grain_density - rho_f)
                raise ValueError(
                    f"{label}: the mixture's bulk density φ ρ_grain + (1 − φ) ρ_fluid = "
                    f"{z.solid_fraction:g} × {z.grain_density:g} + {1 - z.solid_fraction:g} × "
                    f"{rho_f:g} = {bulk:.6g} kg/m³ differs from the rheology's density "
                    f"{rho:.6g} kg/m³; a solid fraction of {phi:.4g} would match"
                )
            self._zones.append(ZoneRun(z, cells, flow, rho, seed + k, basal_drag=basal_drag))
            if basal_drag:
                warn_unrepresented(flow.rheology, label)
        self._overlaid = False
        self._sentinels = self._zone_cells()
        self.timings = {"continuum": 0.0, "dem": 0.0, "exchange": 0.0}
        """Wall time (s) spent in the continuum's steps, the zones' DEM runs and the
        exchange (capture, births, release, coarse-graining; the wake-ups included)."""

    # -- the FlowModel protocol -----------------------------------------------------------
    @property
    def grid(self):
        """The continuum's grid (fields inside awake zones from the grains)."""
        return self.flow.grid

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self.flow.time

    @property
    def steps(self) -> int:
        """Continuum time steps taken."""
        return self.flow.steps

    @property
    def zones(self) -> list[ZoneRun]:
        """The zones' run states (their ``sim``, ``ledger``, pending volumes)."""
        return self._zones

    def add_inflow(self, nodes, times, discharges) -> None:
        """Add an inflow hydrograph at continuum nodes (see the continuum's method)."""
        self._restore()
        self.flow.add_inflow(nodes, times, discharges)

    def total_volume(self) -> float:
        """Bulk volume (m³): the continuum's, the grains' and the pending."""
        return self.flow.total_volume() + sum(
            z.particle_volume() + z.pending_volume() for z in self._zones
        )

    def moving_volume(self) -> float:
        """Volume (m³) moving faster than the rest speed (continuum and grains)."""
        vol = self.flow.moving_volume()
        for z in self._zones:
            if z.sim is not None and z.sim.positions.shape[0]:
                v = z.sim.velocities
                fast = np.sqrt((v * v).sum(axis=1)) > self.flow.rest_speed
                vol += float(z.sim.masses[fast].sum()) / z.bulk_density
        return vol

    def mass_balance(self) -> dict[str, float]:
        """Volumes (m³) of the coupled balance.

        The continuum's keys (its ``exchanged`` is the net volume it gave the zones),
        ``particles`` and ``pending`` (bulk volume held by the zones), ``zone_outflow``
        (grains that left the domain) and ``imbalance`` = ``in_domain`` − (released +
        added + inflow + entrained − outflow − zone_outflow), at round-off for a correct
        run; ``in_domain`` counts all three stores.
        """
        b = self.flow.mass_balance()
        parts = sum(z.particle_volume() for z in self._zones)
        pend = sum(z.pending_volume() for z in self._zones)
        out = sum(z.ledger.outflow for z in self._zones)
        b["particles"] = parts
        b["pending"] = pend
        b["zone_outflow"] = out
        b["in_domain"] = b["in_domain"] + parts + pend
        b["imbalance"] = b["in_domain"] - (
            b["released"] + b["added"] + b["inflow"] + b["entrained"] - b["outflow"] - out
        )
        return b

    # -- structures ----------------------------------------------------------------------
    @property
    def structure_names(self) -> list[str]:
        """The structures of all zones, ``"zone/structure"`` (in zone order)."""
        names = []
        for k, z in enumerate(self._zones):
            label = z.zone.name or f"zone {k}"
            for j, _ in enumerate(z.zone.structures):
                names.append(f"{label}/structure {j}")
        return names

    def structure_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Force on each structure since the previous call (or the start).

        Returns
        -------
        mean : ndarray, (n_structures, 3)
            The mean force vector (N, map x, y and up) of the grains on each structure
            over the interval, from the impulse.
        peak : ndarray, (n_structures,)
            The largest force magnitude (N) within the interval.
        """
        means, peaks = [], []
        for z in self._zones:
            m, p = z.structure_forces(self.flow.time)
            means.append(m)
            peaks.append(p)
        if not means:
            return np.zeros((0, 3)), np.zeros(0)
        return np.concatenate(means), np.concatenate(peaks)

    # -- the zones' grains ---------------------------------------------------------------
    @property
    def zone_names(self) -> list[str]:
        """The zones' names (``zone k`` for one without)."""
        return [z.zone.name or f"zone {k}" for k, z in enumerate(self._zones)]

    def zone_summaries(self) -> dict[str, np.ndarray]:
        """Per zone, now: ``particles`` (count), ``solid_volume`` (m³),
        ``kinetic_energy`` (J, translation and rotation) and ``pending_volume`` (m³ bulk)."""
        out = {k: np.zeros(len(self._zones)) for k in
               ("particles", "solid_volume", "kinetic_energy", "pending_volume")}  # fmt: skip
        for k, z in enumerate(self._zones):
            out["pending_volume"][k] = z.pending_volume()
            sim = z.sim
            if sim is None or sim.positions.shape[0] == 0:
                continue
            m, v, w, r = sim.masses, sim.velocities, sim.spins, sim.radii
            out["particles"][k] = m.size
            out["solid_volume"][k] = float((np.pi / 6.0 * (2.0 * r) ** 3).sum())
            spin = 0.5 * (0.4 * m * r**2 * (w * w).sum(axis=1)).sum()
            out["kinetic_energy"][k] = float(0.5 * (m * (v * v).sum(axis=1)).sum() + spin)
        return out

    def write_vtk(self, directory, stem: str = "zone") -> list:
        """Write each awake zone's grains now as a legacy VTK file for ParaView.

        Files ``{stem}{k}_{time in ms:09d}.vtk`` in ``directory`` (made if needed);
        returns their paths.
        """
        from pathlib import Path

        from runout.dem import write_vtk

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        paths = []
        for k, z in enumerate(self._zones):
            if z.sim is None:
                continue
            sim = z.sim
            name = directory / f"{stem}{k}_{round(self.time * 1000):09d}.vtk"
            paths.append(write_vtk(name, sim.positions, sim.radii, sim.velocities))
        return paths

    # -- running ----------------------------------------------------------------------
    def run_until(
        self,
        t_end: float,
        output_interval: float | None = None,
        callback: Callable[[CoupledFlow], object] | None = None,
        progress: bool | None = None,
        stop_at_rest: bool = True,
    ) -> float:
        """Run to ``t_end`` (s) or until the continuum and the grains are at rest.

        Parameters are those of :meth:`runout.depthavg.DepthAveragedFlow.run_until`;
        ``callback(self)`` runs at the start, at every output time and at the end.
        """
        flow = self.flow
        check_run_until(flow.time, t_end, output_interval)
        self._restore()
        flow._sync_in()
        self._wake_reached()
        self._call(callback)
        last_called = flow.time
        bar = self._bar(t_end, progress)
        start = flow.time
        try:
            while flow.time < t_end:
                target = next_output_time(flow.time, t_end, output_interval)
                rest = self._advance(target, stop_at_rest)
                if bar is not None:
                    bar.n = flow.time - start
                    bar.refresh()
                if rest:
                    break
                if output_interval is not None and flow.time < t_end and callback is not None:
                    self._call(callback)
                    last_called = flow.time
        finally:
            if bar is not None:
                bar.close()
        flow._write_fields()
        flow.grid.at_node["deposit__thickness"][:] = flow.grid.at_node["flow__thickness"]
        self._overlay(deposit=True)
        if callback is not None and flow.time != last_called:
            callback(self)
        return flow.time

    def _advance(self, target: float, stop_at_rest: bool) -> bool:
        """Step to ``target``; True when everything came to rest."""
        flow = self.flow
        while flow.time < target:
            awake = [z for z in self._zones if z.awake]
            if not awake:
                clock = time.perf_counter()
                status = flow._run_steps(
                    self._dormant_steps(), target, stop_at_rest, sentinels=self._sentinels
                )
                self.timings["continuum"] += time.perf_counter() - clock
                if status in (drv.NON_FINITE, drv.ENERGY_GROWTH):
                    flow._fail(status)
                if status == drv.AT_REST:
                    return True
                self._wake_reached()
                continue
            # an exchange step: no grain moves more than half a cell
            clock = time.perf_counter()
            speeds = [z.max_speed() for z in awake]
            vmax = max(speeds)
            cap = target
            if vmax > 0.0:
                cap = min(target, flow.time + 0.5 * min(flow.grid.dx, flow.grid.dy) / vmax)
            quiet = all(v <= flow.rest_speed for v in speeds) and all(
                not z.births_due() and z.moving_pending(flow.rest_speed) <= 0.0 for z in awake
            )
            tick = time.perf_counter()
            self.timings["exchange"] += tick - clock
            clock = tick
            status = flow._run_steps(1, cap, stop_at_rest and quiet)
            if status in (drv.NON_FINITE, drv.ENERGY_GROWTH):
                flow._fail(status)
            tick = time.perf_counter()
            self.timings["continuum"] += tick - clock
            for z in awake:
                z.capture()
                z.birth()
                z.pass_on(flow.rest_speed)
                tock = time.perf_counter()
                self._run_zone(z)
                clock = time.perf_counter()
                self.timings["dem"] += clock - tock
                z.release()
                z.coarse_grain(flow.time, flow.arrival_threshold)
                z.raise_bed()
                self.timings["exchange"] += time.perf_counter() - clock + tock - tick
                tick = time.perf_counter()
            self._wake_reached()
            if status == drv.AT_REST and quiet:
                return True
        return False

    def _run_zone(self, zone: ZoneRun) -> None:
        """A zone's DEM to the continuum's time; its blow-up is the run's.

        A :class:`runout.dem.InstabilityError` becomes the continuum's
        :class:`runout.depthavg.InstabilityError` (the runner and the CLI then end the run
        as unstable, keeping what was written), naming the zone.
        """
        from runout.dem.errors import InstabilityError as DemInstability
        from runout.depthavg.errors import InstabilityError

        try:
            zone.run_dem(self.flow.time)
        except DemInstability as exc:
            k = self._zones.index(zone)
            name = zone.zone.name or f"zone {k}"
            raise InstabilityError(
                f"the DEM of {name} became unstable near t = {self.flow.time:.6g} s: {exc}",
                time=self.flow.time,
                step=self.flow.steps,
                node=-1,
            ) from exc

    def _dormant_steps(self) -> int:
        """Continuum steps of one call while every zone sleeps.

        :data:`MAX_DORMANT_STEPS`: the call ends earlier, after the first step that leaves
        material in a zone's cells or margin (:meth:`_zone_cells`, the driver's sentinels),
        so a zone wakes after the same step as when the zones are looked at after every
        step, whatever the stencil, the inflows or looped edges.
        """
        return MAX_DORMANT_STEPS

    def _zone_cells(self) -> np.ndarray:
        """Rows and columns (padded arrays) of every zone's nodes and margin: the cells
        :meth:`ZoneRun.reached` looks at, each once."""
        if not self._zones:
            return np.zeros((0, 2), dtype=np.int64)
        rows = np.concatenate([np.concatenate([z.rows, z.mrows]) for z in self._zones])
        cols = np.concatenate([np.concatenate([z.cols, z.mcols]) for z in self._zones])
        cells = np.unique(np.column_stack([rows, cols]).astype(np.int64), axis=0)
        return np.ascontiguousarray(cells)

    def _wake_reached(self) -> None:
        clock = time.perf_counter()
        for z in self._zones:
            if not z.awake and z.reached():
                z.wake()
                z.capture()
                z.birth()
        self.timings["exchange"] += time.perf_counter() - clock

    # -- fields -------------------------------------------------------------------------
    def _call(self, callback) -> None:
        self.flow._write_fields()
        self._overlay()
        if callback is not None:
            try:
                callback(self)
            finally:
                self._restore()
        else:
            self._restore()

    def _overlay(self, deposit: bool = False) -> None:
        """Write the awake zones' coarse-grained fields to the grid."""
        at = self.flow.grid.at_node
        for z in self._zones:
            if not z.awake:
                continue
            n = z.cells.nodes
            at["flow__thickness"][n] = z.thickness
            at["flow__velocity_x"][n] = z.velocity[:, 0]
            at["flow__velocity_y"][n] = z.velocity[:, 1]
            at["flow__speed"][n] = z.speed
            at["flow__thickness_max"][n] = np.maximum(
                at["flow__thickness_max"][n], z.peak_thickness
            )
            at["flow__speed_max"][n] = np.maximum(at["flow__speed_max"][n], z.peak_speed)
            at["flow__pressure_max"][n] = np.maximum(at["flow__pressure_max"][n], z.peak_pressure)
            arr = at["flow__arrival_time"][n]
            mine = z.arrival
            use = ~np.isnan(mine) & (np.isnan(arr) | (mine < arr))
            arr[use] = mine[use]
            at["flow__arrival_time"][n] = arr
            if deposit:
                at["deposit__thickness"][n] = z.thickness
            self._overlaid = True

    def _restore(self) -> None:
        """Put the continuum's own values back where the zones' fields were written."""
        if not self._overlaid:
            return
        flow = self.flow
        at = flow.grid.at_node
        for z in self._zones:
            n = z.cells.nodes
            at["flow__thickness"][n] = flow._written[n]
            at["flow__velocity_x"][n] = flow._written_velocity[0][n]
            at["flow__velocity_y"][n] = flow._written_velocity[1][n]
        self._overlaid = False

    @staticmethod
    def _bar(t_end, progress):
        import sys

        show = sys.stderr.isatty() if progress is None else bool(progress)
        if not show:
            return None
        from tqdm.auto import tqdm

        return tqdm(total=float(t_end), unit="s", desc="runout (coupled)", leave=False)
