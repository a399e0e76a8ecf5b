"""Exchange hooks of :class:`~runout.depthavg.DepthAveragedFlow` (mixed into it).

Material enters and leaves between steps (:meth:`ExchangeMixin.add_material`,
:meth:`ExchangeMixin.remove_material`) at a cost in proportion to the nodes touched: the
state, the active set, the CFL rate and the grid fields are updated at those nodes only.
What is exchanged is booked in ``mass_balance()["exchanged"]`` (net volume) and added to
the energy bound of the blow-up guard. The bed and the node status can change during a
run, explicitly (:meth:`ExchangeMixin.update_topography`,
:meth:`ExchangeMixin.update_boundaries`).

Volumes are bed-normal thickness × bed area (m³), as ``total_volume`` counts them;
momentum is volume × velocity (m³·m/s) in map components, the velocity being the map
projection of the bed-parallel velocity (``flow__velocity_x/y``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runout.constants import GRAVITY
from runout.depthavg import _bounds as B
from runout.depthavg._geometry import (
    bed_curvature,
    bend_flags,
    cell_geometry,
    copy_ghost_geometry,
    face_beds,
)
from runout.depthavg._layout import PAD, build_geometry, build_layout
from runout.depthavg._measures import cell_measures, cfl_rate
from runout.depthavg._reconstruct import CORE

__all__ = ["ExchangeMixin"]


class ExchangeMixin:
    """Adding, removing and re-reading material, bed and boundaries between steps."""

    # -- helpers -------------------------------------------------------------------------
    def _exchange_cells(self, nodes: ArrayLike, what: str) -> tuple[NDArray, NDArray, NDArray]:
        """Node ids (checked: distinct core nodes) and their internal rows and columns."""
        grid = self._grid
        ids = np.atleast_1d(np.asarray(nodes))
        if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"{what}: nodes must be a 1-D sequence of node ids, got {nodes!r}")
        ids = ids.astype(np.int64)
        if np.any((ids < 0) | (ids >= grid.number_of_nodes)):
            bad = ids[(ids < 0) | (ids >= grid.number_of_nodes)]
            raise ValueError(
                f"{what}: node ids must be in [0, {grid.number_of_nodes}), got {bad[:5].tolist()}"
            )
        if np.unique(ids).size != ids.size:
            raise ValueError(f"{what}: nodes must be distinct")
        status = np.asarray(grid.status_at_node)[ids]
        if np.any(status != grid.BC_NODE_IS_CORE):
            bad = ids[status != grid.BC_NODE_IS_CORE]
            raise ValueError(f"{what}: nodes must be core nodes; {bad[:5].tolist()} are not")
        ncols = self._layout.ncols
        return ids, ids // ncols + PAD, ids % ncols + PAD

    def _put_cells(self, ids: NDArray, rows: NDArray, cols: NDArray) -> None:
        """Write the state of cells to the grid fields (and the copies of what was written)."""
        V, PX, PY = self._state
        v = V[rows, cols]
        with np.errstate(divide="ignore", invalid="ignore"):
            ux = np.where(v > 0.0, PX[rows, cols] / np.where(v > 0.0, v, 1.0), 0.0)
            uy = np.where(v > 0.0, PY[rows, cols] / np.where(v > 0.0, v, 1.0), 0.0)
        geo = self._geometry
        gx, gy = geo.gx[rows, cols], geo.gy[rows, cols]
        at = self._grid.at_node
        at["flow__thickness"][ids] = v * geo.cth[rows, cols]
        at["flow__velocity_x"][ids] = ux
        at["flow__velocity_y"][ids] = uy
        at["flow__speed"][ids] = np.sqrt(ux**2 + uy**2 + (gx * ux + gy * uy) ** 2)
        self._written[ids] = at["flow__thickness"][ids]
        self._written_velocity[0][ids] = ux
        self._written_velocity[1][ids] = uy

    def _activate(self, rows: NDArray, cols: NDArray) -> None:
        """Widen the active set to hold cells ``(rows, cols)`` and their halo: O(k)."""
        lo, hi, ra, rb, bounds = self._active
        NY, NX = self._layout.shape
        halo = self.order
        for j, i in zip(rows.tolist(), cols.tolist(), strict=True):
            ra[j], rb[j] = (i, i + 1) if ra[j] >= rb[j] else (min(ra[j], i), max(rb[j], i + 1))
            for k in range(max(PAD, j - halo), min(NY - PAD, j + halo + 1)):
                a, b = max(PAD, i - halo), min(NX - PAD, i + halo + 1)
                if lo[k] >= hi[k]:
                    lo[k], hi[k] = a, b
                    bounds[B.CELLS] += b - a
                else:
                    grown_lo, grown_hi = min(lo[k], a), max(hi[k], b)
                    bounds[B.CELLS] += (grown_hi - grown_lo) - (hi[k] - lo[k])
                    lo[k], hi[k] = grown_lo, grown_hi
                if bounds[B.ROW_END] <= bounds[B.ROW_FIRST]:
                    bounds[B.ROW_FIRST], bounds[B.ROW_END] = k, k + 1
                else:
                    bounds[B.ROW_FIRST] = min(bounds[B.ROW_FIRST], k)
                    bounds[B.ROW_END] = max(bounds[B.ROW_END], k + 1)
                bounds[B.WIN_J0] = min(bounds[B.WIN_J0], k)
                bounds[B.WIN_J1] = max(bounds[B.WIN_J1], k + 1)
                bounds[B.WIN_I0] = min(bounds[B.WIN_I0], lo[k])
                bounds[B.WIN_I1] = max(bounds[B.WIN_I1], hi[k])

    def _raise_rate(self, rows: NDArray, cols: NDArray) -> None:
        """Raise the CFL rate of the next step to cover cells ``(rows, cols)``."""
        from runout.depthavg import _driver as drv

        grid = self._grid
        V, PX, PY = self._state
        geo = self._geometry
        kacc = 0.0 if self.fixed_dt else 4.0 * GRAVITY * self.cfl / min(grid.dx, grid.dy)
        rate = self._acc[drv.ACC_LAMBDA]
        for j, i in zip(rows.tolist(), cols.tolist(), strict=True):
            v = V[j, i]
            if v <= 0.0:
                continue
            r, _, _, q = cell_measures(
                v, PX[j, i], PY[j, i], geo.c2[j, i], geo.gx[j, i], geo.gy[j, i], GRAVITY,
                1.0 / grid.dx, 1.0 / grid.dy, kacc,
            )  # fmt: skip
            rate = max(rate, cfl_rate(r, q))
        self._acc[drv.ACC_LAMBDA] = rate

    def _cell_energy(self, v, px, py, rows, cols) -> float:
        """The energy bound (see ``_energy``) of material ``v, px, py`` at cells."""
        geo = self._geometry
        gx, gy = geo.gx[rows, cols], geo.gy[rows, cols]
        safe = np.where(v > 0.0, v, 1.0)
        ke = np.where(v > 0.0, 0.5 * (px**2 + py**2) / safe * (1.0 + gx**2 + gy**2), 0.0)
        head = np.maximum(geo.z[rows, cols] - self._zmin, 0.0) + geo.c2[rows, cols] * v
        pe = GRAVITY * v * head
        return 2.0 * float((ke + pe).sum()) * self._grid.dx * self._grid.dy

    # -- public hooks --------------------------------------------------------------------
    def add_material(
        self,
        nodes: Sequence[int] | NDArray,
        volume: ArrayLike,
        momentum: ArrayLike | None = None,
    ) -> None:
        """Add material at core nodes between steps.

        Parameters
        ----------
        nodes : sequence of int
            Distinct core node ids.
        volume : float or array of float
            Volume (m³, bed-normal thickness × bed area) added at each node, >= 0.
        momentum : (k, 2) array of float, optional
            Momentum (m³·m/s, map components x, y) added at each node; None: the
            material arrives at rest. It adds to the momentum already there.

        Notes
        -----
        Costs O(k) for k nodes: the state, the active set, the next step's CFL rate and
        the grid fields change at those nodes only. Booked in
        ``mass_balance()["exchanged"]``; its kinetic and potential energy raise the
        bound of the blow-up guard. Where the resulting thickness is below
        ``wet_threshold`` the cell keeps the volume but no momentum, as every film does.
        """
        self._sync_in()
        ids, rows, cols = self._exchange_cells(nodes, "add_material")
        vol = np.broadcast_to(np.asarray(volume, dtype=float), ids.shape).copy()
        if not np.all(np.isfinite(vol)) or np.any(vol < 0.0):
            raise ValueError("add_material: volume must be finite and >= 0 m³ at every node")
        if momentum is None:
            mom = np.zeros((ids.size, 2))
        else:
            mom = np.asarray(momentum, dtype=float)
            if mom.shape == (2,) and ids.size == 1:
                mom = mom.reshape(1, 2)
            if mom.shape != (ids.size, 2):
                raise ValueError(
                    f"add_material: momentum must have shape ({ids.size}, 2) (x, y per node), "
                    f"got {mom.shape}"
                )
            if not np.all(np.isfinite(mom)):
                raise ValueError("add_material: momentum must be finite")
        area = self._grid.dx * self._grid.dy
        V, PX, PY = self._state
        dv, dpx, dpy = vol / area, mom[:, 0] / area, mom[:, 1] / area
        self._energy_budget += self._cell_energy(dv, dpx, dpy, rows, cols)
        before = self._cells_mechanical(rows, cols)
        V[rows, cols] += dv
        PX[rows, cols] += dpx
        PY[rows, cols] += dpy
        # what the cells' mechanical energy gained raises the bound of its check
        self._mech_budget += max(self._cells_mechanical(rows, cols) - before, 0.0)
        film = V[rows, cols] * self._geometry.cth[rows, cols] < self.wet_threshold
        PX[rows[film], cols[film]] = 0.0
        PY[rows[film], cols[film]] = 0.0
        self._balance["exchanged"] += float(vol.sum())
        self._activate(rows, cols)
        self._raise_rate(rows, cols)
        self._put_cells(ids, rows, cols)

    def remove_material(
        self, nodes: Sequence[int] | NDArray, fraction: ArrayLike = 1.0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Remove a fraction of the material at core nodes between steps.

        Parameters
        ----------
        nodes : sequence of int
            Distinct core node ids.
        fraction : float or array of float
            Fraction in [0, 1] of each node's material removed (1: all of it).

        Returns
        -------
        volume : ndarray, shape (k,)
            Volume removed at each node (m³).
        momentum : ndarray, shape (k, 2)
            Momentum removed at each node (m³·m/s, map components x, y).

        Notes
        -----
        Costs O(k); booked in ``mass_balance()["exchanged"]`` (as a negative volume).
        What is left keeps its velocity; where it is thinner than ``wet_threshold`` it
        keeps no momentum (that part of the momentum is neither returned nor kept).
        """
        self._sync_in()
        ids, rows, cols = self._exchange_cells(nodes, "remove_material")
        f = np.broadcast_to(np.asarray(fraction, dtype=float), ids.shape).copy()
        if not np.all((f >= 0.0) & (f <= 1.0)):
            raise ValueError("remove_material: fraction must be in [0, 1] at every node")
        area = self._grid.dx * self._grid.dy
        V, PX, PY = self._state
        volume = f * V[rows, cols] * area
        momentum = np.column_stack((f * PX[rows, cols], f * PY[rows, cols])) * area
        keep = 1.0 - f
        V[rows, cols] *= keep
        PX[rows, cols] *= keep
        PY[rows, cols] *= keep
        V[rows[f == 1.0], cols[f == 1.0]] = 0.0  # exactly empty
        film = V[rows, cols] * self._geometry.cth[rows, cols] < self.wet_threshold
        PX[rows[film], cols[film]] = 0.0
        PY[rows[film], cols[film]] = 0.0
        self._balance["exchanged"] -= float(volume.sum())
        self._put_cells(ids, rows, cols)
        return volume, momentum

    def _flux_arrays(self, tracking: bool) -> tuple[NDArray, ...]:
        """Face accumulators of :meth:`flux_through` (placeholders when not tracking)."""
        self._tracking = tracking
        NY, NX = self._layout.shape if tracking else (2, 2)
        x = tuple(np.zeros((NY, NX - 1)) for _ in range(3))
        y = tuple(np.zeros((NY - 1, NX)) for _ in range(3))
        return x + y

    def flux_through(
        self, links: Sequence[int] | NDArray
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """What crossed each link since the previous call that asked for it.

        Parameters
        ----------
        links : sequence of int
            Landlab link ids (horizontal or vertical links of the raster).

        Returns
        -------
        volume : ndarray, shape (k,)
            Volume (m³) that crossed each link, positive from the link's tail node to
            its head node (landlab's link direction: towards +x or +y).
        momentum : ndarray, shape (k, 2)
            Momentum (m³·m/s, map components x, y) carried across: each sub-step's
            volume times the velocity of the cell it left.

        Notes
        -----
        Time-integrated over the sub-steps, after the outflow limiter, the two Heun
        stages of ``order=2`` averaged, so that over a closed ring of links, each
        signed outward, the sum is minus the change of the volume inside (to round-off,
        without inflow, entrainment or :meth:`add_material` inside). The counters of the
        links asked for are reset; the others keep counting. The first call starts the
        counting (and returns zeros) unless the component was built with
        ``track_fluxes=True``. After an :class:`InstabilityError` the counters include
        the failed step.
        """
        grid = self._grid
        ids = np.atleast_1d(np.asarray(links))
        if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(
                f"flux_through: links must be a 1-D sequence of link ids, got {links!r}"
            )
        ids = ids.astype(np.int64)
        if np.any((ids < 0) | (ids >= grid.number_of_links)):
            bad = ids[(ids < 0) | (ids >= grid.number_of_links)]
            raise ValueError(
                f"flux_through: link ids must be in [0, {grid.number_of_links}), "
                f"got {bad[:5].tolist()}"
            )
        if not self._tracking:
            self._fluxes = self._flux_arrays(True)
            return np.zeros(ids.size), np.zeros((ids.size, 2))
        tail = np.asarray(grid.node_at_link_tail)[ids]
        head = np.asarray(grid.node_at_link_head)[ids]
        ncols = self._layout.ncols
        rows, cols = tail // ncols + PAD, tail % ncols + PAD
        across = head - tail == 1  # horizontal links (east); vertical ones go north
        XV, XU, XW, YV, YU, YW = self._fluxes
        volume = np.empty(ids.size)
        momentum = np.empty((ids.size, 2))
        hx, vy = np.flatnonzero(across), np.flatnonzero(~across)
        for sel, (cv, cu, cw), length in ((hx, (XV, XU, XW), grid.dy), (vy, (YV, YU, YW), grid.dx)):
            r, c = rows[sel], cols[sel]
            volume[sel] = cv[r, c] * length
            momentum[sel, 0] = cu[r, c] * length
            momentum[sel, 1] = cw[r, c] * length
            for a in (cv, cu, cw):
                a[r, c] = 0.0
        return volume, momentum

    def set_bed_offset(self, nodes: Sequence[int] | NDArray, offset: ArrayLike) -> None:
        """Raise the solver's bed at empty core nodes above ``topographic__elevation``.

        Parameters
        ----------
        nodes : sequence of int
            Distinct core node ids, holding no material.
        offset : float or array of float
            Height (m, vertical, >= 0) of the bed above the terrain at each node: the
            solver's bed there is the terrain plus the offset until it is set again
            (0 restores the terrain). The grid field is not changed.

        Notes
        -----
        For a driver that puts something the continuum must flow against where it
        holds no material (the DEM zones: their grains' pile). Costs the rows the nodes
        span (the bed's gradients and curvature two rows around them are recomputed).
        """
        ids, rows, cols = self._exchange_cells(nodes, "set_bed_offset")
        off = np.broadcast_to(np.asarray(offset, dtype=float), ids.shape)
        if not np.all(np.isfinite(off)) or np.any(off < 0.0):
            raise ValueError("set_bed_offset: offset must be finite and >= 0 m at every node")
        V = self._state[0]
        if np.any(V[rows, cols] > 0.0):
            bad = ids[V[rows, cols] > 0.0]
            raise ValueError(
                f"set_bed_offset: nodes {bad[:5].tolist()} hold material; remove it first"
            )
        geo = self._geometry
        if getattr(self, "_bed_base", None) is None:
            self._bed_base = geo.z.copy()
            self._cell_base = tuple(
                a.copy() for a in (geo.c2, geo.cth, geo.gx, geo.gy, geo.hxx, geo.hxy, geo.hyy,
                                   geo.bent)
            )  # fmt: skip
            self._offset_cells = np.zeros(geo.z.shape, dtype=bool)
        self._offset_cells[rows, cols] = True
        z = geo.z
        z[rows, cols] = self._bed_base[rows, cols] + off
        lay = self._layout
        st, ghosts = lay.status, lay.ghosts
        dx, dy = float(self._grid.dx), float(self._grid.dy)
        j0 = max(0, int(rows.min()) - 2)
        j1 = min(z.shape[0], int(rows.max()) + 3)
        copy_ghost_geometry((z,), ghosts, j0, j1)
        face_beds(z, st, geo.zfx, geo.zfy, j0, j1)
        cell_geometry(z, st, dx, dy, geo.c2, geo.cth, geo.gx, geo.gy, j0, j1)
        copy_ghost_geometry((geo.c2, geo.cth, geo.gx, geo.gy), ghosts, j0, j1)
        bed_curvature(geo.gx, geo.gy, st, dx, dy, geo.hxx, geo.hxy, geo.hyy, j0, j1)
        copy_ghost_geometry((geo.hxx, geo.hxy, geo.hyy), ghosts, j0, j1)
        bend_flags(geo.gx, geo.gy, geo.bent, j0, j1)
        # cells without an offset keep the terrain's own slope, curvature and cos θ (their
        # thickness and bed area stay the terrain's): only the faces of the raised cells
        # change for them
        keep = ~self._offset_cells[j0:j1]
        arrays = (geo.c2, geo.cth, geo.gx, geo.gy, geo.hxx, geo.hxy, geo.hyy, geo.bent)
        for a, base in zip(arrays, self._cell_base, strict=True):
            a[j0:j1][keep] = base[j0:j1][keep]

    def update_topography(self) -> None:
        """Re-read ``topographic__elevation`` from the grid (the bed changed).

        The volume per unit map area of every cell is kept (so the total volume is
        unchanged) and the bed-normal thickness follows the new slope. With
        entrainment, the solver's own bed (lowered where it eroded) is replaced by the
        field. The energy bound is raised to what the material can now release.
        """
        self._sync_in()
        grid = self._grid
        self._check_elevation(grid.status_at_node, "update_topography: ")
        z = np.asarray(grid.at_node["topographic__elevation"])
        self._geometry = build_geometry(self._layout, z, grid.dx, grid.dy)
        self._bed_base = None  # offsets (set_bed_offset) are forgotten
        self._after_geometry_change()

    def update_boundaries(self) -> None:
        """Re-read ``grid.status_at_node`` (cells opened or closed during a run).

        Nodes that stop being core must not hold material (remove it first with
        :meth:`remove_material`); nodes that become core start empty (add material with
        :meth:`add_material`). Costs a rebuild of the layout and geometry (O(map)).
        """
        self._sync_in()
        grid = self._grid
        status = np.asarray(grid.status_at_node)
        was_core = self._layout.status == CORE
        held = self._state[0][PAD:-PAD, PAD:-PAD].ravel()
        leaving = (status != grid.BC_NODE_IS_CORE) & (held > 0.0)
        leaving &= was_core[PAD:-PAD, PAD:-PAD].ravel()
        if np.any(leaving):
            ids = np.flatnonzero(leaving)
            raise ValueError(
                f"update_boundaries: {ids.size} node(s) that are no longer core hold material "
                f"(first: {ids[:5].tolist()}); remove it with remove_material first"
            )
        self._check_elevation(status, "update_boundaries: ")
        z = np.asarray(grid.at_node["topographic__elevation"])
        for a in self._state:  # ghost copies are not material: new core nodes start empty
            a[~was_core] = 0.0
        self._layout = build_layout(grid)
        self._geometry = build_geometry(self._layout, z, grid.dx, grid.dy)
        self._bed_base = None
        self._inflow_table = None
        self._after_geometry_change()

    def _after_geometry_change(self) -> None:
        """Energy bound, active set, CFL rate and fields after the bed or status changed."""
        energy = self._energy()  # (also the lowest core bed)
        self._energy_budget = max(self._energy_budget, energy)
        self._mech_budget = max(self._mech_budget, self._mechanical())
        self._refresh_active()
        self._write_fields()
