"""One zone during a coupled run: its DEM, its hand-off and its ledger.

The exchange, at every step of the continuum while the zone is awake:

1. **Capture.** Whatever the continuum moved into the zone's cells during the step is
   removed from it (:meth:`DepthAveragedFlow.remove_material`) and added to the cell's
   *pending* bulk volume and momentum. (The continuum's step is CFL-limited, so that
   material lies in the zone's first ring of cells: the insertion buffer is one cell.)
2. **Birth.** While a cell's pending volume holds the bulk volume ``V_s / φ`` of its next
   grain, a grain is born dropped onto the pile in a column of the cell
   (:mod:`._insertion`: touching the surface, overlapping nothing) with
   the pending material's velocity, made tangent to the bed: map components ``(u, v)``
   and vertical ``u ∂z/∂x + v ∂z/∂y``. Its mass is ``ρ_bulk V_s / φ``, so that the
   momentum handed over, bulk volume × velocity, is the grain's map momentum divided by
   ``ρ_bulk``. What is left stays pending (no mass is rounded away). A cell whose
   columns are full defers the birth: the inlet *backs up* — the pending volume grows
   (reported as ``pending`` and its peak as ``peak_pending``). The continuum feels the
   pile: its bed in the zone is raised by the grains' (and the pending material's)
   thickness (:meth:`DepthAveragedFlow.set_bed_offset`), so what arrives climbs onto
   the pile and, when the pile reaches the zone's edge, backs up in front of it.
   *Remainders.* A cell that the continuum fed nothing in this step (the flow has
   passed it) and whose pending volume is less than its next grain's passes that
   remainder, volume and momentum, to the neighbouring cell its velocity points to: a
   zone cell's pending (where remainders gather into grains), or the continuum at a
   core node outside the zone (counted as released), so that no material is stranded
   in a zone after the flow (a remainder at rest, or pointing off the grid, stays).
3. **DEM.** The zone's :class:`runout.dem.Simulation` runs to the continuum's time at its
   own step. The grains at the zone's boundary feel the continuum's thrust: the
   reaction of the step the pile makes in the continuum's bed, ``ρ g (W² − W_f²) / 2``
   per unit length of each boundary face, spread over the grains of the face's zone
   cell below the continuum's surface (:mod:`._thrust`), so that a continuum deposit
   standing against the pile pushes it.
4. **Release.** Grains whose centre's nearest node is outside the zone are removed; their
   bulk volume and map momentum (of the velocity's part tangent to the bed) enter that
   node's cell (:meth:`DepthAveragedFlow.add_material`), or, where that node is not a core
   node (off the grid, a closed edge), leave the domain as the zone's outflow. The
   kinetic energy of the bed-normal and rotational motion this discards is logged.

The interstitial fluid travels with the grains: a grain carries the pore fluid of its
bulk volume (its density is ``ρ_bulk / φ``) and its contacts carry the mixture's total
stress — as the continuum's rheologies do, with no pore pressure —, so that the DEM and
the continuum agree on what drives and what resists the material. No buoyancy or drag of
a fluid moving relative to the grains is applied. The contacts carry the
rate-independent part of the basal resistance (a sliding layer of the grains is Coulomb
with the calibrated ``μ_eff``); the part that grows with the speed (Voellmy's turbulent
friction, the viscous or collisional stress of the other laws) is applied to the grains
as an external force during the DEM's run, :class:`runout.coupling._drag.BasalDrag`
(nothing for Coulomb and Frictionless).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from runout.constants import GRAVITY
from runout.coupling._drag import BasalDrag, is_rate_dependent
from runout.coupling._insertion import GAP, drop_slots
from runout.coupling._thrust import InletThrust
from runout.coupling.zone import (
    Zone,
    ZoneCells,
    basal_friction,
    carved_elevation,
    default_grain_material,
    footprint,
)
from runout.depthavg._layout import PAD

__all__ = ["IMPACT_SPEED_FACTOR", "IMPACT_SPEED_FLOOR", "ZoneLedger", "ZoneRun"]

IMPACT_SPEED_FLOOR = 5.0
"""Speed (m/s) the grains' default stiffness is made for at the least (see
:data:`IMPACT_SPEED_FACTOR`)."""

IMPACT_SPEED_FACTOR = 2.0
"""The grains' default stiffness is made for an impact at this many times the fastest
continuum anywhere when the zone wakes (:meth:`ZoneRun.arriving_speed`, at least
:data:`IMPACT_SPEED_FLOOR`; see :func:`runout.coupling.zone.default_grain_material`):
the flow is faster behind its front, and grains in a Voellmy flow, before they felt the
turbulent drag (:mod:`runout.coupling._drag`), sped up through the zone (in the check-dam
example from 5 m/s at the wake to 14 m/s at the dam, where the stiffness made for 5 m/s
let a grain overlap the dam by more than the DEM's limit)."""


@dataclass
class ZoneLedger:
    """Volumes (m³, bulk) and momentum (m³·m/s, map x, y) through a zone.

    ``passed_on`` is the pending remainder handed from a cell the flow has passed to the
    next (cells of the zone or the continuum beyond); ``passed_out`` and
    ``momentum_passed_out`` the part of it that left the zone to the continuum (also in
    ``released`` and ``momentum_released``): the momentum captured is that born, pending
    and passed out."""

    captured: float = 0.0
    released: float = 0.0
    outflow: float = 0.0
    born: int = 0
    removed: int = 0
    peak_pending: float = 0.0
    momentum_captured: NDArray = field(default_factory=lambda: np.zeros(2))
    momentum_born: NDArray = field(default_factory=lambda: np.zeros(2))
    momentum_released: NDArray = field(default_factory=lambda: np.zeros(2))
    passed_on: float = 0.0
    passed_out: float = 0.0
    momentum_passed_out: NDArray = field(default_factory=lambda: np.zeros(2))
    discarded_energy: float = 0.0
    born_energy_grains: float = 0.0
    born_energy_continuum: float = 0.0


def _obstacle(s) -> tuple[float, float, float, float, float]:
    """A structure as the box ``(cx, cy, hx, hy, z_top)`` no grain is born in."""
    from runout.dem.walls import Box

    cx, cy, hx, hy = footprint(s)
    c = np.asarray(s.center, dtype=float).ravel()
    if isinstance(s, Box):
        he = np.asarray(s.half_extents, dtype=float)
        top = float(c[2] + (np.abs(np.asarray(s.axes, dtype=float))[:, 2] @ he
                            if s.axes is not None else he[2]))  # fmt: skip
    else:  # a cylinder: its axis vertical or not, the top of its bounding box
        axis = np.asarray(s.axis if s.axis is not None else (0.0, 0.0, 1.0), dtype=float)
        axis = axis / np.linalg.norm(axis)
        half = s.half_length if math.isfinite(s.half_length) else 1e6
        top = float(c[2] + abs(axis[2]) * half + s.radius * math.sqrt(max(0.0, 1 - axis[2] ** 2)))
    return cx, cy, hx, hy, top


class ZoneRun:
    """The state of one zone in a :class:`~runout.coupling.CoupledFlow`."""

    def __init__(
        self,
        zone: Zone,
        cells: ZoneCells,
        flow,
        bulk_density: float,
        seed: int,
        basal_drag: bool = True,
    ):
        self.zone = zone
        self.cells = cells
        self.flow = flow
        self.bulk_density = bulk_density
        self.material = None
        self.sim = None
        self.basal_drag = bool(basal_drag) and is_rate_dependent(flow.rheology)
        self.drag: BasalDrag | None = None
        self._awake = False
        self.ledger = ZoneLedger()
        self.rng = np.random.default_rng(seed)
        self.pass_through = False
        grid = flow.grid
        self.ncols = grid.shape[1]
        nodes = cells.nodes
        self.rows = nodes // self.ncols + PAD
        self.cols = nodes % self.ncols + PAD
        self.mrows = cells.margin // self.ncols + PAD
        self.mcols = cells.margin % self.ncols + PAD
        self.index = np.full(grid.number_of_nodes, -1, dtype=np.int64)
        self.index[nodes] = np.arange(nodes.size)
        self.pend_v = np.zeros(nodes.size)
        self.pend_p = np.zeros((nodes.size, 2))
        self.fed = np.zeros(nodes.size, dtype=bool)  # captured in this exchange
        sizes, fractions = zone.grain_sizes()
        self.sizes, self.fractions = sizes, fractions
        self.next_d = self._draw(nodes.size)
        self.spacing = float(sizes.max()) * (1.0 + GAP)
        self.grain_density = bulk_density / zone.solid_fraction
        # the zone's fields (coarse-grained from the grains, at its nodes)
        k = nodes.size
        self.thickness = np.zeros(k)
        self.velocity = np.zeros((k, 2))
        self.speed = np.zeros(k)
        self.peak_thickness = np.zeros(k)
        self.peak_speed = np.zeros(k)
        self.peak_pressure = np.zeros(k)
        self.arrival = np.full(k, np.nan)
        # the terrain's geometry at the zone's cells (the solver's bed there is raised
        # by the grains' pile: raise_bed)
        geo = flow._geometry
        self.base_cth = geo.cth[self.rows, self.cols].copy()
        self.base_gx = geo.gx[self.rows, self.cols].copy()
        self.base_gy = geo.gy[self.rows, self.cols].copy()
        self._offset = None
        self.thrust = InletThrust(nodes, self.index, grid, bulk_density)
        self._pushed = False  # the grains' external forces hold a thrust

    # -- grains --------------------------------------------------------------------------
    def _draw(self, n: int) -> NDArray:
        """Diameters of the next grains: by number, so that the solid volume of each size
        follows its fraction."""
        if self.sizes.size == 1:
            return np.full(n, self.sizes[0])
        by_number = self.fractions / self.sizes**3
        by_number /= by_number.sum()
        return self.rng.choice(self.sizes, size=n, p=by_number)

    def bulk_volume_of(self, diameter) -> NDArray:
        """Bulk volume ``V_s / φ`` (m³) a grain of ``diameter`` carries."""
        return np.pi / 6.0 * np.asarray(diameter) ** 3 / self.zone.solid_fraction

    @property
    def awake(self) -> bool:
        """Whether the zone has woken (its DEM, or its pass-through, runs)."""
        return self._awake

    def arriving_speed(self) -> float:
        """The largest speed (m/s) of the continuum's core cells now.

        A zone wakes on the tip of a front, whose cells are too thin to carry a velocity
        (in the wall channel of the tests the zone and its margin held 0 m/s when it woke,
        the stream behind the tip 6.8 m/s): the speed that will arrive is looked for in
        the whole flow, not only near the zone.
        """
        V, PX, PY = self.flow._state
        v = V[PAD:-PAD, PAD:-PAD]
        px, py = PX[PAD:-PAD, PAD:-PAD], PY[PAD:-PAD, PAD:-PAD]
        core = np.asarray(self.flow.grid.status_at_node) == self.flow.grid.BC_NODE_IS_CORE
        wet = core.reshape(v.shape) & (v > 0.0)
        if not np.any(wet):
            return 0.0
        return float((np.hypot(px[wet], py[wet]) / v[wet]).max())

    def reached(self) -> bool:
        """Material in the zone or its margin (it wakes a dormant zone)."""
        V = self.flow._state[0]
        return bool(
            np.any(V[self.mrows, self.mcols] > 0.0) or np.any(V[self.rows, self.cols] > 0.0)
        )

    def wake(self) -> None:
        """Build the zone's DEM: the terrain window as a heightfield, the structures."""
        self._awake = True
        if self.pass_through:
            return
        from runout.dem import Heightfield, Simulation

        grid = self.flow.grid
        mu = basal_friction(self.flow.rheology)
        mat = self.zone.material or default_grain_material(
            float(self.sizes @ self.fractions),
            self.bulk_density,
            0.5 if mu is None else mu,
            impact_speed=IMPACT_SPEED_FACTOR * max(IMPACT_SPEED_FLOOR, self.arriving_speed()),
            grain_density=self.grain_density,
        )
        self.material = mat
        sim = Simulation(dim=3, gravity=(0.0, 0.0, -GRAVITY))
        terrain = grid
        if self.zone.structures:  # the DEM's terrain without them
            from landlab import RasterModelGrid

            terrain = RasterModelGrid(
                grid.shape,
                xy_spacing=(grid.dx, grid.dy),
                xy_of_lower_left=(float(grid.x_of_node[0]), float(grid.y_of_node[0])),
            )
            terrain.add_field(
                "topographic__elevation",
                carved_elevation(grid, self.zone.structures, self.zone.carve_margin),
                at="node",
            )
        hf = Heightfield(terrain, bounds=self.cells.bounds)
        sim.add_wall(hf, material=mat)
        for s in self.zone.structures:
            sim.add_wall(s, material=mat)
        x, y, z, _ = hf.window()
        self.bed = (z, float(x[0]), float(y[0]), float(grid.dx), float(grid.dy))
        # the steepest slope of the window's triangles near each node sets the clearance
        zx = np.abs(np.diff(z, axis=1)) / grid.dx
        zy = np.abs(np.diff(z, axis=0)) / grid.dy
        steep = np.zeros_like(z)
        steep[:, :-1] = np.maximum(steep[:, :-1], zx)
        steep[:, 1:] = np.maximum(steep[:, 1:], zx)
        steep[:-1, :] = np.maximum(steep[:-1, :], zy)
        steep[1:, :] = np.maximum(steep[1:, :], zy)
        # a triangle's gradient has both components: bound its magnitude
        self.window_slope = float(np.sqrt(2.0) * steep.max())
        self.sim = sim
        self.sim.time = self.flow.time
        if self.basal_drag:
            self.drag = BasalDrag(
                self.flow.rheology,
                self.cells.nodes,
                self.index,
                grid,
                self.base_cth,
                self.bulk_density,
                float(self.sizes @ self.fractions),
            )
        self.obstacles = [_obstacle(s) for s in self.zone.structures if footprint(s) is not None]

    # -- the exchange ----------------------------------------------------------------------
    def capture(self) -> None:
        """Move the continuum's material in the zone's cells to the pending store."""
        flow = self.flow
        V = flow._state[0]
        wet = np.flatnonzero(V[self.rows, self.cols] > 0.0)
        self.fed[:] = False
        if wet.size == 0:
            return
        self.fed[wet] = True
        vol, mom = flow.remove_material(self.cells.nodes[wet])
        self.pend_v[wet] += vol
        self.pend_p[wet] += mom
        self.ledger.captured += float(vol.sum())
        self.ledger.momentum_captured += mom.sum(axis=0)
        if self.pass_through:
            self.ledger.outflow += float(self.pend_v.sum())
            self.pend_v[:] = 0.0
            self.pend_p[:] = 0.0

    def births_due(self) -> bool:
        """Whether some cell's pending volume holds its next grain (a birth waits)."""
        if self.sim is None:
            return False
        return bool(np.any(self.pend_v >= self.bulk_volume_of(self.next_d)))

    def birth(self) -> int:
        """Turn pending volume into grains where a cell holds a grain's bulk volume."""
        if self.sim is None:
            return 0
        need = self.bulk_volume_of(self.next_d)
        cells = np.flatnonzero(self.pend_v >= need)
        if cells.size == 0:
            self.ledger.peak_pending = max(self.ledger.peak_pending, float(self.pend_v.sum()))
            return 0
        grid, sim = self.flow.grid, self.sim
        pos = sim.positions
        grains = (cKDTree(pos[:, :2]), pos, sim.radii) if pos.shape[0] else None
        rmax = 0.5 * float(self.sizes.max()) if grains is None else float(grains[2].max())
        new_x, new_v, new_d = [], [], []
        x_of, y_of = np.asarray(grid.x_of_node), np.asarray(grid.y_of_node)
        for c in cells.tolist():
            node = int(self.cells.nodes[c])
            # how many grains the cell's pending volume holds, the sizes drawn ahead
            diam = [float(self.next_d[c])]
            total = self.bulk_volume_of(diam[0])
            while True:
                d_next = float(self._draw(1)[0])
                if total + self.bulk_volume_of(d_next) > self.pend_v[c] + 1e-15:
                    break
                diam.append(d_next)
                total += self.bulk_volume_of(d_next)
            r = 0.5 * float(max(diam))
            clearance = r * math.sqrt(1.0 + self.window_slope**2) + GAP * 2.0 * r
            slots = drop_slots(
                len(diam),
                (float(x_of[node]), float(y_of[node])),
                (float(grid.dx), float(grid.dy)),
                self.spacing,
                r,
                clearance,
                self.bed,
                grains,
                (r + rmax) * (1.0 + GAP),
                self.rng,
                self.obstacles,
            )
            k = slots.shape[0]
            if k == 0:
                continue
            diam_k = np.asarray(diam[:k])
            vb = self.bulk_volume_of(diam_k)
            u = self.pend_p[c] / self.pend_v[c]
            w = self.base_gx[c] * u[0] + self.base_gy[c] * u[1]
            v3 = np.tile([u[0], u[1], w], (k, 1))
            self.pend_v[c] -= vb.sum()
            self.pend_p[c] -= vb.sum() * u
            self.ledger.momentum_born += vb.sum() * u
            e_cont = 0.5 * self.bulk_density * vb.sum() * float(u @ u + w * w)
            self.ledger.born_energy_continuum += e_cont
            self.next_d[c] = diam[k] if k < len(diam) else float(self._draw(1)[0])
            new_x.append(slots)
            new_v.append(v3)
            new_d.append(diam_k)
        self.ledger.peak_pending = max(self.ledger.peak_pending, float(self.pend_v.sum()))
        if not new_x:
            return 0
        xs, vs, ds = np.concatenate(new_x), np.concatenate(new_v), np.concatenate(new_d)
        sim.add_particles(
            xs, 0.5 * ds, density=self.grain_density, velocities=vs, material=self.material
        )
        m = self.grain_density * np.pi / 6.0 * ds**3
        self.ledger.born_energy_grains += float(0.5 * (m * (vs * vs).sum(axis=1)).sum())
        self.ledger.born += int(ds.size)
        return int(ds.size)

    def pass_on(self, rest_speed: float) -> None:
        """Hand the remainders of the cells the flow has passed to the next cell.

        A cell not fed in this exchange whose pending volume is below its next grain's
        bulk volume gives it, with its momentum, to the neighbour (of the eight) its
        velocity points to: to that cell's pending if it is in the zone, else to the
        continuum if it is a core node. Remainders at rest (speed at most
        ``rest_speed``) or pointing off the grid or to a closed node stay.
        """
        if self.sim is None:
            return
        need = self.bulk_volume_of(self.next_d)
        stale = np.flatnonzero(~self.fed & (self.pend_v > 0.0) & (self.pend_v < need))
        if stale.size == 0:
            return
        u = self.pend_p[stale] / self.pend_v[stale, None]
        speed = np.sqrt((u * u).sum(axis=1))
        moving = speed > rest_speed
        stale, u, speed = stale[moving], u[moving], speed[moving]
        if stale.size == 0:
            return
        grid = self.flow.grid
        nr, nc = grid.shape
        # eight directions: a component counts where it is above sin 22.5° of the speed
        step = np.where(np.abs(u) > math.sin(math.pi / 8.0) * speed[:, None], np.sign(u), 0.0)
        node = self.cells.nodes[stale]
        r = node // nc + step[:, 1].astype(np.int64)
        c = node % nc + step[:, 0].astype(np.int64)
        on = (r >= 0) & (r < nr) & (c >= 0) & (c < nc)
        dest = np.where(on, r * nc + c, -1)
        status = np.asarray(grid.status_at_node)
        core = np.zeros(stale.size, dtype=bool)
        core[on] = status[dest[on]] == grid.BC_NODE_IS_CORE
        inner = np.zeros(stale.size, dtype=bool)
        inner[core] = self.cells.inside[dest[core]]
        gone = stale[core]
        vol, mom = self.pend_v[gone].copy(), self.pend_p[gone].copy()
        inner = inner[core]
        dest = dest[core]
        self.ledger.passed_on += float(vol.sum())
        self.pend_v[gone] = 0.0
        self.pend_p[gone] = 0.0
        to_zone = self.index[dest[inner]]
        np.add.at(self.pend_v, to_zone, vol[inner])
        np.add.at(self.pend_p, to_zone, mom[inner])
        out = ~inner
        if np.any(out):
            targets, where = np.unique(dest[out], return_inverse=True)
            v_out = np.bincount(where, weights=vol[out], minlength=targets.size)
            m_out = np.column_stack(
                [np.bincount(where, weights=mom[out, a], minlength=targets.size) for a in (0, 1)]
            )
            self.flow.add_material(targets, v_out, m_out)
            self.ledger.released += float(v_out.sum())
            self.ledger.passed_out += float(v_out.sum())
            self.ledger.momentum_released += m_out.sum(axis=0)
            self.ledger.momentum_passed_out += m_out.sum(axis=0)

    def moving_pending(self, rest_speed: float) -> float:
        """Pending volume (m³) moving faster than ``rest_speed``."""
        vol = self.pend_v
        wet = vol > 0.0
        if not np.any(wet):
            return 0.0
        u = self.pend_p[wet] / vol[wet, None]
        return float(vol[wet][np.sqrt((u * u).sum(axis=1)) > rest_speed].sum())

    def run_dem(self, t: float) -> None:
        """Advance the zone's DEM to time ``t`` (s), at its own step."""
        if self.sim is None:
            return
        sim = self.sim
        if sim.positions.shape[0] == 0:
            sim.time = t
            return
        push = self.thrust.grain_forces(self.flow, sim)
        if self.drag is None:
            n = math.floor((t - sim.time) / sim.dt + 0.5)
            if n > 0:
                if self.thrust.applied > 0.0 or self._pushed:
                    sim.external_forces = push
                    self._pushed = self.thrust.applied > 0.0
                sim.step(n)
            return
        self.drag.extra = push
        self.drag.run(sim, t)  # the drag updated at every stretch of steps

    def release(self) -> None:
        """Hand the grains that left the zone to the continuum (or the outflow)."""
        if self.sim is None:
            return
        sim, flow, grid = self.sim, self.flow, self.flow.grid
        pos = sim.positions
        if pos.shape[0] == 0:
            return
        nc = grid.shape[1]
        # off the grid a centre's nearest node is clipped to the perimeter, never core
        dest = np.asarray(grid.find_nearest_node((pos[:, 0], pos[:, 1]), mode="clip"))
        out = np.flatnonzero(~self.cells.inside[dest])
        if out.size == 0:
            return
        ids = sim.particle_ids[out]
        dest = dest[out]
        with warnings.catch_warnings():  # the coupling goes by ids, never by rows
            warnings.simplefilter("ignore", FutureWarning)
            gone = sim.remove_particles(ids)
        m = gone.masses
        vb = m / self.bulk_density
        v = gone.velocities
        core = np.asarray(grid.status_at_node)[dest] == grid.BC_NODE_IS_CORE
        geo = flow._geometry
        dj, di = dest // nc + PAD, dest % nc + PAD
        gx, gy = geo.gx[dj, di], geo.gy[dj, di]
        # the velocity's part tangent to the bed (normal n ∝ (−gx, −gy, 1))
        norm2 = 1.0 + gx**2 + gy**2
        vn = (-gx * v[:, 0] - gy * v[:, 1] + v[:, 2]) / norm2
        vt = v - vn[:, None] * np.column_stack((-gx, -gy, np.ones_like(gx)))
        ke_total = 0.5 * m * (v * v).sum(axis=1)
        ke_spin = 0.5 * (0.4 * m * gone.radii**2) * (gone.spins * gone.spins).sum(axis=1)
        ke_kept = 0.5 * m * (vt * vt).sum(axis=1)
        self.ledger.discarded_energy += float((ke_total - ke_kept + ke_spin).sum())
        self.ledger.removed += int(out.size)
        mom = vb[:, None] * vt[:, :2]
        self.ledger.momentum_released += mom[core].sum(axis=0)
        self.ledger.outflow += float(vb[~core].sum())
        if np.any(core):
            targets, where = np.unique(dest[core], return_inverse=True)
            vol = np.bincount(where, weights=vb[core], minlength=targets.size)
            mx = np.bincount(where, weights=mom[core, 0], minlength=targets.size)
            my = np.bincount(where, weights=mom[core, 1], minlength=targets.size)
            flow.add_material(targets, vol, np.column_stack((mx, my)))
            self.ledger.released += float(vol.sum())

    # -- structures ----------------------------------------------------------------------
    def structure_forces(self, t: float) -> tuple[NDArray, NDArray]:
        """Mean force (N) on each structure since the last call, and the peak magnitude."""
        n = len(self.zone.structures)
        if n == 0:
            return np.zeros((0, 3)), np.zeros(0)
        if self.sim is None:
            self._force_t = t
            return np.zeros((n, 3)), np.zeros(n)
        walls = slice(1, 1 + n)  # wall 0 is the terrain
        impulse = self.sim.wall_impulses[walls]
        last = getattr(self, "_impulse", np.zeros((n, 3)))
        t0 = getattr(self, "_force_t", t)
        span = t - t0
        mean = (impulse - last) / span if span > 0.0 else np.zeros((n, 3))
        peak = self.sim.wall_force_peaks(reset=True)[walls]
        self._impulse = impulse
        self._force_t = t
        self.peak_force = np.maximum(getattr(self, "peak_force", np.zeros(n)), peak)
        return mean, peak

    def raise_bed(self) -> None:
        """Let the continuum flow against the zone's pile: its bed in the zone is the
        terrain plus the grains' (and the pending material's) thickness, vertical."""
        # (a cell's pending remainder can end a hair below zero by round-off)
        offset = np.maximum(self.thickness, 0.0) / self.base_cth
        if self._offset is not None and np.array_equal(offset, self._offset):
            return
        # a cell that holds continuum material now (handed there by a neighbouring zone's
        # release) keeps its bed until the next capture has emptied it
        empty = self.flow._state[0][self.rows, self.cols] <= 0.0
        if not np.all(empty):
            offset = np.where(empty, offset, self._offset if self._offset is not None else 0.0)
        self.flow.set_bed_offset(self.cells.nodes[empty], offset[empty])
        self._offset = offset

    # -- measures ------------------------------------------------------------------------
    def particle_volume(self) -> float:
        """Bulk volume (m³) of the zone's grains."""
        if self.sim is None or self.sim.positions.shape[0] == 0:
            return 0.0
        return float(self.sim.masses.sum()) / self.bulk_density

    def pending_volume(self) -> float:
        """Bulk volume (m³) captured but not yet born."""
        return float(self.pend_v.sum())

    def max_speed(self) -> float:
        """Largest grain speed (m/s)."""
        if self.sim is None or self.sim.positions.shape[0] == 0:
            return 0.0
        v = self.sim.velocities
        return float(np.sqrt((v * v).sum(axis=1)).max())

    def coarse_grain(self, t: float, arrival_threshold: float) -> None:
        """The zone's fields from its grains and its pending material (each grain's bulk
        volume and momentum to the node nearest its centre: the weights sum to one on the
        zone's nodes, so the zone's volume is its grains' bulk volume plus the pending)."""
        k = self.cells.nodes.size
        grid = self.flow.grid
        # the pending material is where it was captured, at the continuum's velocity
        vol = self.pend_v.copy()
        px, py = self.pend_p[:, 0].copy(), self.pend_p[:, 1].copy()
        pz = self.base_gx * px + self.base_gy * py
        if self.sim is not None and self.sim.positions.shape[0]:
            pos, vel = self.sim.positions, self.sim.velocities
            # (every grain's nearest node is the zone's: release has run)
            at = self.index[grid.find_nearest_node((pos[:, 0], pos[:, 1]), mode="clip")]
            vb = self.sim.masses / self.bulk_density
            vol += np.bincount(at, weights=vb, minlength=k)
            px += np.bincount(at, weights=vb * vel[:, 0], minlength=k)
            py += np.bincount(at, weights=vb * vel[:, 1], minlength=k)
            pz += np.bincount(at, weights=vb * vel[:, 2], minlength=k)
        self.thickness[:] = vol / (grid.dx * grid.dy) * self.base_cth
        wet = vol > 0.0
        safe = np.where(wet, vol, 1.0)
        self.velocity[:, 0] = np.where(wet, px / safe, 0.0)
        self.velocity[:, 1] = np.where(wet, py / safe, 0.0)
        vz = np.where(wet, pz / safe, 0.0)
        self.speed[:] = np.sqrt(self.velocity[:, 0] ** 2 + self.velocity[:, 1] ** 2 + vz**2)
        self.peak_thickness = np.maximum(self.peak_thickness, self.thickness)
        self.peak_speed = np.maximum(self.peak_speed, self.speed)
        self.peak_pressure = np.maximum(self.peak_pressure, self.bulk_density * self.speed**2)
        arrived = np.isnan(self.arrival) & (self.thickness > arrival_threshold)
        self.arrival[arrived] = t
