"""Input checks and the copies between the grid fields and the solver state.

Mixed into :class:`~runout.depthavg.DepthAveragedFlow`: the thickness and velocity
fields are read into the state (``V = h / cosθ`` per unit map area, momentum ``V u``)
at the start and whenever the user edited them, and written back over the window of
cells the active set touched, so that a write costs what the flow covers.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from runout.constants import GRAVITY
from runout.depthavg import _bounds as B
from runout.depthavg import _driver as drv
from runout.depthavg._layout import PAD
from runout.depthavg._reconstruct import CLOSED, CORE

__all__ = ["FieldsMixin"]

VELOCITIES = ("flow__velocity_x", "flow__velocity_y")
"""The at-node velocity fields (map components of the bed-parallel velocity)."""


class FieldsMixin:
    """Validation of inputs; grid fields to state and back."""

    # -- validation ------------------------------------------------------------------
    @staticmethod
    def _settings_check(cfl, order, wet, arrival, entrainment, fixed_dt, rest, theta, max_dt):
        def bad(name, value, expected):
            raise ValueError(f"{name} must be {expected}, got {value!r}")

        if not (isinstance(cfl, (int, float)) and 0.0 < cfl <= 1.0):
            bad("cfl", cfl, "in (0, 1]")
        if order not in (1, 2):
            bad("order", order, "1 or 2")
        if not (wet > 0.0 and math.isfinite(wet)):
            bad("wet_threshold", wet, "a positive thickness in m")
        if not (arrival > 0.0 and math.isfinite(arrival)):
            bad("arrival_threshold", arrival, "a positive thickness in m")
        if not (entrainment >= 0.0 and math.isfinite(entrainment)):
            bad("entrainment_coefficient", entrainment, ">= 0 (1/m)")
        if fixed_dt is not None and not (fixed_dt > 0.0 and math.isfinite(fixed_dt)):
            bad("fixed_dt", fixed_dt, "a positive time step in s")
        if not (rest >= 0.0 and math.isfinite(rest)):
            bad("rest_speed", rest, ">= 0 m/s")
        if not 1.0 <= theta <= 2.0:
            bad("limiter_theta", theta, "in [1, 2]")
        if not max_dt > 0.0:
            bad("max_dt", max_dt, "> 0 s")

    def _check_elevation(self, status: np.ndarray, what: str = "") -> None:
        """Refuse non-finite elevations on nodes of ``status`` that are not closed."""
        grid = self._grid
        z = np.asarray(grid.at_node["topographic__elevation"])
        bad = ~np.isfinite(z) & (np.asarray(status) != grid.BC_NODE_IS_CLOSED)
        if np.any(bad):
            node = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{what}topographic__elevation is not finite at {int(bad.sum())} node(s) "
                f"that are not closed (first: node {node} at x={grid.x_of_node[node]:g}, "
                f"y={grid.y_of_node[node]:g}); close nodata nodes first"
            )

    def _check_inputs(self) -> None:
        grid = self._grid
        closed = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CLOSED
        self._check_elevation(grid.status_at_node)
        h = grid.at_node["flow__thickness"]
        self._check_thickness(h, closed)
        for name in ("flow__velocity_x", "flow__velocity_y"):
            if name in grid.at_node and not np.all(np.isfinite(grid.at_node[name][~closed])):
                raise ValueError(f"{name} has non-finite values")

    def _check_thickness(self, h: np.ndarray, closed: np.ndarray) -> None:
        grid = self._grid
        if not np.all(np.isfinite(h[~closed])):
            raise ValueError("flow__thickness has non-finite values at nodes that are not closed")
        if np.any(h[~closed] < 0.0):
            node = int(np.flatnonzero((h < 0.0) & ~closed)[0])
            raise ValueError(
                f"flow__thickness must be >= 0 m; it is {h[node]:g} at node {node} "
                f"(x={grid.x_of_node[node]:g}, y={grid.y_of_node[node]:g})"
            )
        on_closed = closed & (np.nan_to_num(h) > 0.0)
        if np.any(on_closed):
            warnings.warn(
                f"flow__thickness is positive on {int(on_closed.sum())} closed node(s); that "
                "material is not part of the flow and is set to 0",
                stacklevel=3,
            )
            h[on_closed] = 0.0

    # -- state <-> fields ----------------------------------------------------------------
    def _read_fields(self, initial: bool = False) -> None:
        """Load thickness and velocities from the grid fields into the state."""
        grid = self._grid
        lay = self._layout
        core = lay.status == CORE
        cth = self._geometry.cth
        V, PX, PY = self._state
        h = lay.to_internal(np.nan_to_num(grid.at_node["flow__thickness"]))
        old = V[core].sum() * grid.dx * grid.dy  # not the ghost copies at open/looped edges
        V[:] = np.where(core, h / cth, 0.0)
        PX[:] = np.where(core, V * lay.to_internal(grid.at_node["flow__velocity_x"]), 0.0)
        PY[:] = np.where(core, V * lay.to_internal(grid.at_node["flow__velocity_y"]), 0.0)
        films = V * cth < self.wet_threshold
        PX[films] = 0.0
        PY[films] = 0.0
        volume = V.sum() * grid.dx * grid.dy
        if initial:
            self._balance["released"] = volume
        else:
            self._balance["added"] += volume - old
        self._energy_budget = self._energy()
        self._mech_budget = self._mechanical()
        self._refresh_active()
        self._written = grid.at_node["flow__thickness"].copy()
        self._written_velocity = (
            grid.at_node["flow__velocity_x"].copy(),
            grid.at_node["flow__velocity_y"].copy(),
        )

    def _refresh_active(self) -> None:
        """Active set, CFL rate and peaks from the whole state (a full-map scan)."""
        grid = self._grid
        lay = self._layout
        V, PX, PY = self._state
        lo, hi, ra, rb, bounds = self._active
        lo[:] = PAD
        hi[:] = lay.shape[1] - PAD
        drv.update_active(
            V,
            self._geometry.cth,
            lay.status,
            self.wet_threshold,
            lo,
            hi,
            self.order,
            ra,
            rb,
            bounds,
            self._inflow_arrays(),
            lay.ghosts,
            True,  # (the arguments typed as the time loop's: one compiled version)
            True,
        )
        bounds[B.WIN_J0 : B.WIN_I1 + 1] = (
            0,
            V.shape[0],
            0,
            V.shape[1],
        )  # the next write covers the map
        rows = self._rows
        drv.measure(
            self._state,
            self._geometry.c2,
            self._geometry.cth,
            self._geometry.gx,
            self._geometry.gy,
            lay.status,
            lo,
            hi,
            GRAVITY,
            grid.dx,
            grid.dy,
            0.0 if self.fixed_dt else 4.0 * GRAVITY * self.cfl / min(grid.dx, grid.dy),
            self._peaks[3],
            self.arrival_threshold,
            self.wet_threshold,
            rows,
            False,  # (no arrivals counted: the time loop counts them)
        )
        self._acc[drv.ACC_LAMBDA] = rows[0].max()
        hmax, smax, pmax, tarr = self._peaks
        drv.record_peaks_serial(
            V,
            PX,
            PY,
            self._geometry.cth,
            self._geometry.gx,
            self._geometry.gy,
            lay.status,
            lo,
            hi,
            self._time,
            self.rheology.density,
            self.arrival_threshold,
            hmax,
            smax,
            pmax,
            tarr,
        )

    def _energy(self) -> float:
        """Bound (per unit density, m⁵/s²) on the kinetic energy the material can reach.

        Twice the initial kinetic energy plus the potential energy of every column
        above the lowest core bed (its full depth counted as pressure head); inflow
        and entrainment add theirs as they come. A stable run dissipates energy, so
        exceeding this bound means the scheme blew up.
        """
        V, PX, PY = self._state
        geo = self._geometry
        core = self._layout.status == CORE
        self._zmin = float(geo.z[core].min()) if np.any(core) else 0.0
        wet = core & (V > 0.0)
        safe = np.where(wet, V, 1.0)
        ke = np.where(wet, 0.5 * (PX**2 + PY**2) / safe * (1.0 + geo.gx**2 + geo.gy**2), 0.0)
        pe = np.where(wet, GRAVITY * V * (geo.z - self._zmin + geo.c2 * V), 0.0)
        cell = self._grid.dx * self._grid.dy
        return 2.0 * float((ke + pe).sum()) * cell + 1e-12

    def _mechanical(self) -> float:
        """The shallow-water energy (per unit density, m⁵/s²) of the state, kinetic plus
        potential above the lowest core bed (the bound of the mechanical-energy check,
        which inflow, entrainment and exchanged material raise as they come)."""
        rows, cols = np.nonzero((self._layout.status == CORE) & (self._state[0] > 0.0))
        return self._cells_mechanical(rows, cols) + 1e-12

    def _cells_mechanical(self, rows, cols) -> float:
        """The mechanical energy (see :meth:`_mechanical`) of the material at cells."""
        V, PX, PY = self._state
        geo = self._geometry
        v, px, py = V[rows, cols], PX[rows, cols], PY[rows, cols]
        gx, gy = geo.gx[rows, cols], geo.gy[rows, cols]
        safe = np.where(v > 0.0, v, 1.0)
        ke = np.where(v > 0.0, 0.5 * (px**2 + py**2) / safe * (1.0 + gx**2 + gy**2), 0.0)
        z = geo.z[rows, cols] - self._zmin
        pe = GRAVITY * v * z + 0.5 * GRAVITY * geo.c2[rows, cols] * v * v
        return float((ke + pe).sum()) * self._grid.dx * self._grid.dy

    def _write_fields(self) -> None:
        """Write thickness, velocities, speed and peak fields to the grid.

        Only the window of cells the active set has touched since the last write is
        copied, so that writing costs what the flow covers, not what the map covers.
        """
        grid = self._grid
        lay = self._layout
        bounds = self._active[4]
        NY, NX = lay.status.shape
        j0, j1 = max(int(bounds[B.WIN_J0]), PAD), min(int(bounds[B.WIN_J1]), NY - PAD)
        i0, i1 = max(int(bounds[B.WIN_I0]), PAD), min(int(bounds[B.WIN_I1]), NX - PAD)
        # restart the window from the current active set: the next step changes these
        # cells even where they dry out and leave the set
        a, b = int(bounds[B.ROW_FIRST]), int(bounds[B.ROW_END])
        lo, hi = self._active[0][a:b], self._active[1][a:b]
        used = lo < hi
        if used.any():
            bounds[B.WIN_J0], bounds[B.WIN_J1] = a, b
            bounds[B.WIN_I0], bounds[B.WIN_I1] = lo[used].min(), hi[used].max()
        else:
            bounds[B.WIN_J0], bounds[B.WIN_J1], bounds[B.WIN_I0], bounds[B.WIN_I1] = NY, 0, NX, 0
        if j1 <= j0 or i1 <= i0:
            return
        win = (slice(j0, j1), slice(i0, i1))
        nodes = (slice(j0 - PAD, j1 - PAD), slice(i0 - PAD, i1 - PAD))
        geo = self._geometry
        V, PX, PY = (a[win] for a in self._state)
        gx, gy = geo.gx[win], geo.gy[win]
        with np.errstate(divide="ignore", invalid="ignore"):
            ux = np.where(V > 0.0, PX / np.where(V > 0.0, V, 1.0), 0.0)
            uy = np.where(V > 0.0, PY / np.where(V > 0.0, V, 1.0), 0.0)
        speed = np.sqrt(ux**2 + uy**2 + (gx * ux + gy * uy) ** 2)
        core = lay.status[win] == CORE  # ghost copies at boundary nodes are internal
        V, ux, uy, speed = (np.where(core, a, 0.0) for a in (V, ux, uy, speed))
        shape = (lay.nrows, lay.ncols)
        at = grid.at_node

        def put(name: str, values: np.ndarray) -> None:
            at[name].reshape(shape)[nodes] = values

        put("flow__thickness", V * geo.cth[win])
        put("flow__velocity_x", ux)
        put("flow__velocity_y", uy)
        put("flow__speed", speed)
        hmax, smax, pmax, tarr = self._peaks
        put("flow__thickness_max", hmax[win])
        put("flow__speed_max", smax[win])
        put("flow__pressure_max", pmax[win])
        put("flow__arrival_time", tarr[win])
        if self.entrainment_coefficient > 0.0:
            put("erodible__thickness", self._erodible[win])
            z = at["topographic__elevation"].reshape(shape)[nodes]
            keep = lay.status[win] == CLOSED
            z[~keep] = geo.z[win][~keep]
        written = self._written.reshape(shape)
        written[nodes] = at["flow__thickness"].reshape(shape)[nodes]
        for copy, name in zip(self._written_velocity, VELOCITIES, strict=True):
            copy.reshape(shape)[nodes] = at[name].reshape(shape)[nodes]

    def _sync_in(self) -> None:
        # the thickness on the grid is finite after every write, so a plain comparison
        # finds any change the user made (NaN included); an edited velocity alone is
        # honoured too (the momentum is re-read from the fields)
        at = self._grid.at_node
        edited = not np.array_equal(at["flow__thickness"], self._written)
        for copy, name in zip(self._written_velocity, VELOCITIES, strict=True):
            edited = edited or not np.array_equal(at[name], copy, equal_nan=True)
        if not edited:
            return
        closed = np.asarray(self._grid.status_at_node) == self._grid.BC_NODE_IS_CLOSED
        for name in ("flow__velocity_x", "flow__velocity_y"):
            if not np.all(np.isfinite(at[name][~closed])):
                raise ValueError(f"{name} has non-finite values at nodes that are not closed")
        self._check_thickness(at["flow__thickness"], closed)
        self._read_fields()
