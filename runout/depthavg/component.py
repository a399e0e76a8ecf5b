"""The depth-averaged runout solver as a landlab component.

Equations
---------
A thin layer of bed-normal thickness ``h`` slides over the bed ``z(x, y)`` of a
landlab raster (map coordinates). Gravity is split into its bed-normal part
``g cosθ``, which sets the (hydrostatic, isotropic, k = 1) pressure, and its
bed-parallel part, which drives the flow: the Savage–Hutter form written on the
map grid in the spirit of Juez et al. (2013). With ``V = h / cosθ`` (volume per unit
map area), ``u = (u_x, u_y)`` the map projection of the bed-parallel velocity and
``W = cos²θ V = h cosθ``,

    ∂t V + ∇·(V u) = 0
    ∂t (V u) + ∇·(V u ⊗ u) + ∇(g W² / 2) = −g W ∇z − cos²θ (uᵀ H u) V ∇z − (τ_b / ρ) e / (cosθ L)

where ``H = ∇∇z`` is the Hessian of the bed, ``e = u/|u|``, ``L = sqrt(1 + (∇z·e)²)``,
``|w| = L |u|`` the true speed along the bed and ``τ_b`` the rheology's basal closure at
``(h, |w|)`` with the bed-normal stress

    σ = ρ h (g cosθ + cosθ uᵀ H u)

(``cosθ uᵀ H u`` is the bed's normal curvature along the velocity times the squared
speed along the bed: positive on concave beds, negative on convex ones, to first order in
h/R; Savage & Hutter 1991, Gray et al. 1999, RAMMS, AvaFrame's ``curvAccInFriction``).
It enters the pressure-dependent part of every rheology (Coulomb's friction,
Voellmy's μσ, Chen's σ sinφ), not the pressure gradient; where σ ≤ 0 the material is
airborne and feels no basal resistance at all that step (``curvature=False`` drops the
centripetal part).

The term ``−cos²θ (uᵀ H u) V ∇z`` is the vertical acceleration of material that follows
the bed (Denlinger & Iverson 2004: a point mass on ``z(x, y)`` has
``ẍ = −(g + ẋᵀ H ẋ) cos²θ ∇z``). Without it momentum carried in map projection across a
change of slope turns into speed along the bed in proportion to 1/cosθ: steepening
creates kinetic energy, flattening destroys it. The scheme does not discretise it as a
source: the momentum each face brings into a cell carries the donor's bed-tangent
velocity ``w = (u, ∇z_n·u)``, and it is re-projected onto the receiving cell's tangent
plane, ``u ← u + cos²θ_c ((∇z_n − ∇z_c)·u) ∇z_c`` (the finite-area form of Rauter &
Tuković 2018, the surface-tangent velocity of Christen et al. 2010). On smooth beds this
tends to the term above; at a sharp break it is the inelastic loss of the normal
velocity, so a frictionless thin layer keeps ``½|w|² + g z`` along smooth paths and never
gains kinetic energy at a break. On a plane inclined at θ the system is exactly
Savage–Hutter in slope-parallel coordinates (``ξ = x / cosθ``, bed-normal ``h``,
slope-parallel speed ``u_x / cosθ``), which is what the Mangeney et al. (2000) dam break
checks. A lake at rest has ``z + W`` constant.

Numerics
--------
Finite volumes on the node raster: HLL fluxes (:mod:`runout.depthavg._riemann`; each
side advects its own volume ``W / cos²θ``), a continuous bed at faces with a
well-balanced half-cell source, surface/depth reconstruction blended by Froude number
(first order, or MUSCL with a generalised-minmod limiter and Heun's SSP-RK2 for
``order=2``), semi-implicit basal resistance that stops but never reverses
(:mod:`runout.depthavg._friction`), an outflow limiter that keeps volumes non-negative,
and an active set of wet cells plus a halo. The bed-slope force acts on the volume a
step ends with (the mass a step moves feels gravity during it); the CFL rate includes
the acceleration the slope gives during the step. The bed's second derivatives are the
centred differences of the cell gradients (a stencil two cells wide each side, which
smooths a 5 m DEM's noise over 20 m).

Rest and equilibria: a cell that was at rest stays at rest unless the drive exceeds its
static resistance (the yield stress, the friction angle); a face carries no mass when
its two cells are held *and* the static resistance holds the surface step across it
(``g W_f |Δη| L <= τ_b(h, 0) / (ρ cosθ)`` per unit map area), so that a deposit is a true
equilibrium of the scheme that is statically admissible face by face (Bouchut et al.
2003; Fernández-Nieto, Noble & Vila 2010). :meth:`DepthAveragedFlow.run_until` ends a run
at rest when nothing moved in two consecutive steps, or when every cell at least
``arrival_threshold`` thick is slower than ``rest_speed`` (its speed, and the speed
``|flux| / V`` at which its material crosses its faces) and no cell has newly reached
``arrival_threshold``; films thinner than that may drain for ever on slopes steeper than
the friction angle and do not keep a run going.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import ClassVar

import numba
import numpy as np
from landlab import Component, RasterModelGrid

from runout.constants import GRAVITY
from runout.depthavg import _driver as drv
from runout.depthavg._exchange import ExchangeMixin
from runout.depthavg._layout import PAD, build_geometry, build_layout
from runout.depthavg._reconstruct import CLOSED, CORE
from runout.depthavg._stage import PARAMETER_SLOTS
from runout.depthavg.errors import InstabilityError
from runout.rheology import Rheology

__all__ = ["DepthAveragedFlow"]

_STEP_BUDGET = 256
_VELOCITIES = ("flow__velocity_x", "flow__velocity_y")


def _field_doc(units: str, doc: str, intent: str = "out", optional: bool = False) -> dict:
    return {
        "dtype": float,
        "intent": intent,
        "optional": optional,
        "units": units,
        "mapping": "node",
        "doc": doc,
    }


class DepthAveragedFlow(ExchangeMixin, Component):
    """Depth-averaged flow of a debris flow or landslide over a landlab raster.

    Parameters
    ----------
    grid : RasterModelGrid
        Grid with ``topographic__elevation`` (m) and ``flow__thickness`` (m, bed-normal:
        the initial release); optional ``flow__velocity_x``/``_y`` (m/s) and, for
        entrainment, ``erodible__thickness`` (m, bed-normal). Boundaries follow the
        node status: closed = wall, fixed value/gradient = open outflow, looped =
        periodic. Nodes with non-finite elevation must be closed.
    rheology : runout.rheology.Rheology
        Basal resistance model.
    cfl : float
        Courant number of the adaptive time step, in (0, 1]; the scheme is stable up
        to 1 (with the rate ``(|u_x|+a)/dx + (|u_y|+a)/dy``).
    order : {1, 2}
        First-order, or second-order MUSCL reconstruction with SSP-RK2.
    wet_threshold : float
        Bed-normal thickness (m) below which a cell carries no momentum (its
        material stays in place and is counted).
    arrival_threshold : float
        Thickness (m) whose first exceedance sets ``flow__arrival_time``; peak speed
        and pressure are recorded only where the thickness reaches it (films below
        it are not mapped as hazard).
    entrainment_coefficient : float
        E_s (1/m) of McDougall & Hungr (2005), ``dh/dt = E_s h |w|``; 0 = off.
    fixed_dt : float, optional
        Force this time step (s) instead of the CFL step (stability studies). A
        step beyond the stability limit is detected when the run blows up.
    rest_speed : float
        Speed (m/s) under which :meth:`run_until` considers material at least
        ``arrival_threshold`` thick at rest (once the flow has moved faster than twice
        that speed); the run ends when all of it is, and the front has stopped
        advancing (see the module docstring).
    stop_energy_fraction : float
        If > 0, :meth:`run_until` also ends when the kinetic energy has dropped below
        this fraction of its peak (AvaFrame's default criterion is 0.01). 0, the
        default, ends a run only at rest: a fraction of the energy may end it while the
        front still advances.
    limiter_theta : float
        θ of the generalised minmod limiter for ``order=2``, in [1, 2].
    max_dt : float
        Upper bound of the time step (s).
    threads : int, optional
        Numba threads for the kernels (default: Numba's setting).
    curvature : bool
        Include the centripetal part of the bed-normal stress in the basal resistance
        (on by default; see the module docstring).
    track_fluxes : bool
        Count what crosses every face from the start, for :meth:`flux_through` (else
        the counting starts at its first call).

    Examples
    --------
    >>> from landlab import RasterModelGrid
    >>> from runout.depthavg import DepthAveragedFlow
    >>> from runout.rheology import Coulomb
    >>> grid = RasterModelGrid((20, 40), xy_spacing=1.0)
    >>> z = grid.add_field("topographic__elevation", -0.5 * grid.x_of_node, at="node")
    >>> h = grid.add_zeros("flow__thickness", at="node")
    >>> h[(grid.x_of_node < 8) & (grid.x_of_node > 2)] = 1.0
    >>> flow = DepthAveragedFlow(grid, Coulomb(friction_angle=20.0))
    >>> flow.run_until(5.0)
    5.0
    """

    _name = "DepthAveragedFlow"
    _unit_agnostic = False
    _cite_as = ""
    _info: ClassVar[dict] = {
        "topographic__elevation": _field_doc("m", "Bed elevation", intent="inout"),
        "flow__thickness": _field_doc("m", "Flow thickness measured normal to the bed", "inout"),
        "flow__velocity_x": _field_doc(
            "m/s", "Map x component of the depth-averaged bed-parallel velocity", "inout", True
        ),
        "flow__velocity_y": _field_doc(
            "m/s", "Map y component of the depth-averaged bed-parallel velocity", "inout", True
        ),
        "flow__speed": _field_doc("m/s", "Depth-averaged speed along the bed"),
        "flow__thickness_max": _field_doc("m", "Peak flow thickness"),
        "flow__speed_max": _field_doc(
            "m/s", "Peak speed along the bed where the thickness reached the arrival threshold"
        ),
        "flow__pressure_max": _field_doc(
            "Pa", "Peak dynamic pressure rho v^2 where the thickness reached the arrival threshold"
        ),
        "flow__arrival_time": _field_doc("s", "First time the thickness exceeds the threshold"),
        "deposit__thickness": _field_doc("m", "Thickness of the material left at the end"),
        "erodible__thickness": _field_doc(
            "m", "Bed-normal thickness of the erodible layer", "inout", True
        ),
    }

    def __init__(
        self,
        grid: RasterModelGrid,
        rheology: Rheology,
        *,
        cfl: float = 0.4,
        order: int = 1,
        wet_threshold: float = 1e-4,
        arrival_threshold: float = 0.01,
        entrainment_coefficient: float = 0.0,
        fixed_dt: float | None = None,
        rest_speed: float = 1e-3,
        stop_energy_fraction: float = 0.0,
        limiter_theta: float = 1.5,
        max_dt: float = math.inf,
        threads: int | None = None,
        curvature: bool = True,
        track_fluxes: bool = False,
    ) -> None:
        if not isinstance(grid, RasterModelGrid):
            raise TypeError(f"DepthAveragedFlow needs a landlab RasterModelGrid, got {type(grid)}")
        for name in ("topographic__elevation", "flow__thickness"):
            if name not in grid.at_node:
                raise ValueError(f"the grid has no at-node field {name!r}, which is required")
        if not isinstance(rheology, Rheology):
            raise TypeError(
                "rheology must be a runout.rheology model (e.g. Coulomb, Voellmy), "
                f"got {rheology!r}"
            )
        self._settings_check(
            cfl,
            order,
            wet_threshold,
            arrival_threshold,
            entrainment_coefficient,
            fixed_dt,
            rest_speed,
            limiter_theta,
            max_dt,
        )
        super().__init__(grid)
        self._check_inputs()
        for name in ("flow__velocity_x", "flow__velocity_y"):
            if name not in grid.at_node:
                grid.add_zeros(name, at="node")
        if entrainment_coefficient > 0.0 and "erodible__thickness" not in grid.at_node:
            raise ValueError(
                "entrainment_coefficient > 0 needs the at-node field 'erodible__thickness'"
            )
        self.initialize_output_fields()
        grid.at_node["flow__arrival_time"].fill(np.nan)
        for name in (
            "flow__thickness_max",
            "flow__speed_max",
            "flow__pressure_max",
            "deposit__thickness",
            "flow__speed",
        ):
            grid.at_node[name].fill(0.0)

        self.rheology = rheology
        self.cfl = float(cfl)
        self.order = int(order)
        self.wet_threshold = float(wet_threshold)
        self.arrival_threshold = float(arrival_threshold)
        self.entrainment_coefficient = float(entrainment_coefficient)
        self.fixed_dt = None if fixed_dt is None else float(fixed_dt)
        self.rest_speed = float(rest_speed)
        if not (0.0 <= stop_energy_fraction < 1.0):
            raise ValueError(
                f"stop_energy_fraction must be in [0, 1), got {stop_energy_fraction!r}"
            )
        self.stop_energy_fraction = float(stop_energy_fraction)
        self.limiter_theta = float(limiter_theta)
        self.max_dt = float(max_dt)
        self.threads = threads
        self.curvature = bool(curvature)
        self._kind, params = rheology.numba_form()
        # padded to a fixed length: the kernels hold it as a tuple of scalars
        if params.size > PARAMETER_SLOTS:
            raise ValueError(
                f"{type(rheology).__name__} has {params.size} kernel parameters; "
                f"the solver holds at most {PARAMETER_SLOTS}"
            )
        self._params = np.zeros(PARAMETER_SLOTS)
        self._params[: params.size] = params
        self._time = 0.0
        self._steps = 0
        self._inflows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._inflow_table: tuple | None = None

        self._layout = build_layout(grid)
        self._geometry = build_geometry(
            self._layout, grid.at_node["topographic__elevation"], grid.dx, grid.dy
        )
        shape = self._layout.shape
        NY, NX = shape
        self._state = tuple(np.zeros(shape) for _ in range(3))
        self._stage1 = tuple(np.zeros(shape) for _ in range(3))
        self._stage2 = tuple(np.zeros(shape) for _ in range(3))
        # mass fluxes and held-face flags of the X and Y faces
        self._faces = (
            np.zeros((NY, NX - 1)),
            np.zeros((NY - 1, NX)),
            np.ones((NY, NX - 1), dtype=np.uint8),
            np.ones((NY - 1, NX), dtype=np.uint8),
        )
        held = np.ones(shape, dtype=np.uint8)
        # held flags, outflow factors, row outflow, Heun increments, cell velocities and
        # hydrostatic weights (x, y)
        increments_velocities = (np.zeros(shape) for _ in range(4))
        weights = (np.ones(shape), np.ones(shape))
        self._work = (held, np.ones(shape), np.zeros(NY), *increments_velocities, *weights)
        self._rows = (
            np.zeros(NY),
            np.zeros(NY),
            np.zeros(NY),
            np.full(NY, -1, dtype=np.int64),
            np.zeros(NY, dtype=np.int64),
            np.full(NY, -1, dtype=np.int64),
            np.zeros(NY),
            np.zeros(NY, dtype=np.int64),
            np.zeros(NY),
        )
        bounds = np.array([0, NY, PAD, NY - PAD, PAD, NX - PAD, 0, 0, NY, 0, NX], dtype=np.int64)
        self._active = (
            np.zeros(NY, dtype=np.int64),
            np.zeros(NY, dtype=np.int64),
            np.zeros(NY, dtype=np.int64),
            np.zeros(NY, dtype=np.int64),
            bounds,
        )
        self._peaks = (np.zeros(shape), np.zeros(shape), np.zeros(shape), np.full(shape, np.nan))
        if "erodible__thickness" in grid.at_node:
            self._erodible = self._layout.to_internal(grid.at_node["erodible__thickness"])
        else:
            self._erodible = np.zeros(shape)
        self._fluxes = self._flux_arrays(bool(track_fluxes))
        self._acc = np.zeros(drv.ACC_SIZE)
        self._where = np.zeros(2, dtype=np.int64)
        self._balance = {"released": 0.0, "added": 0.0, "exchanged": 0.0}
        self._read_fields(initial=True)
        self._write_fields()  # the whole map once; later writes cover what the flow touched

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

    def _check_inputs(self) -> None:
        grid = self._grid
        closed = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CLOSED
        z = grid.at_node["topographic__elevation"]
        bad = ~np.isfinite(z) & ~closed
        if np.any(bad):
            node = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"topographic__elevation is not finite at {int(bad.sum())} node(s) that are not "
                f"closed (first: node {node} at x={grid.x_of_node[node]:g}, "
                f"y={grid.y_of_node[node]:g}); close nodata nodes before building the solver"
            )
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
            V, lo, hi, self.order, ra, rb, bounds, self._inflow_arrays()[:2], lay.ghosts
        )
        bounds[7:11] = (0, V.shape[0], 0, V.shape[1])  # the next write covers the map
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
            rows,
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

    def _write_fields(self) -> None:
        """Write thickness, velocities, speed and peak fields to the grid.

        Only the window of cells the active set has touched since the last write is
        copied, so that writing costs what the flow covers, not what the map covers.
        """
        grid = self._grid
        lay = self._layout
        bounds = self._active[4]
        NY, NX = lay.status.shape
        j0, j1 = max(int(bounds[7]), PAD), min(int(bounds[8]), NY - PAD)
        i0, i1 = max(int(bounds[9]), PAD), min(int(bounds[10]), NX - PAD)
        # restart the window from the current active set: the next step changes these
        # cells even where they dry out and leave the set
        a, b = int(bounds[0]), int(bounds[1])
        lo, hi = self._active[0][a:b], self._active[1][a:b]
        used = lo < hi
        if used.any():
            bounds[7], bounds[8] = a, b
            bounds[9], bounds[10] = lo[used].min(), hi[used].max()
        else:
            bounds[7], bounds[8], bounds[9], bounds[10] = NY, 0, NX, 0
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
        for copy, name in zip(self._written_velocity, _VELOCITIES, strict=True):
            copy.reshape(shape)[nodes] = at[name].reshape(shape)[nodes]

    def _sync_in(self) -> None:
        # the thickness on the grid is finite after every write, so a plain comparison
        # finds any change the user made (NaN included); an edited velocity alone is
        # honoured too (the momentum is re-read from the fields)
        at = self._grid.at_node
        edited = not np.array_equal(at["flow__thickness"], self._written)
        for copy, name in zip(self._written_velocity, _VELOCITIES, strict=True):
            edited = edited or not np.array_equal(at[name], copy, equal_nan=True)
        if not edited:
            return
        closed = np.asarray(self._grid.status_at_node) == self._grid.BC_NODE_IS_CLOSED
        for name in ("flow__velocity_x", "flow__velocity_y"):
            if not np.all(np.isfinite(at[name][~closed])):
                raise ValueError(f"{name} has non-finite values at nodes that are not closed")
        self._check_thickness(at["flow__thickness"], closed)
        self._read_fields()

    # -- sources -------------------------------------------------------------------------
    def add_inflow(self, nodes: Sequence[int], times: Sequence[float], discharges: Sequence[float]):
        """Add an inflow hydrograph at nodes.

        Parameters
        ----------
        nodes : sequence of int
            Core node ids that receive the inflow, in equal shares.
        times : sequence of float
            Increasing times (s) of the hydrograph.
        discharges : sequence of float
            Total volume discharge (m³/s) at those times, >= 0; linear in between and
            zero outside ``[times[0], times[-1]]``. The material enters at rest.
        """
        nodes = np.atleast_1d(np.asarray(nodes, dtype=np.int64))
        times = np.asarray(times, dtype=float)
        q = np.asarray(discharges, dtype=float)
        if nodes.size == 0:
            raise ValueError("add_inflow needs at least one node")
        if np.any((nodes < 0) | (nodes >= self._grid.number_of_nodes)):
            raise ValueError(f"inflow nodes must be node ids of the grid, got {nodes.tolist()}")
        if np.any(np.asarray(self._grid.status_at_node)[nodes] != self._grid.BC_NODE_IS_CORE):
            raise ValueError("inflow nodes must be core nodes")
        if times.ndim != 1 or times.size < 2 or times.shape != q.shape:
            raise ValueError("times and discharges must be 1-D of the same length >= 2")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(q))):
            raise ValueError("times and discharges must be finite")
        if np.any(np.diff(times) <= 0.0):
            raise ValueError("hydrograph times must increase strictly")
        if np.any(q < 0.0):
            raise ValueError("discharges must be >= 0 m³/s")
        self._inflows.append((nodes, times, q))
        self._inflow_table = None

    def _inflow_arrays(self) -> tuple:
        if self._inflow_table is None:
            ncols = self._layout.ncols
            if not self._inflows:
                empty_i = np.zeros(0, dtype=np.int64)
                self._inflow_table = (
                    empty_i,
                    empty_i,
                    np.zeros(1, dtype=np.int64),
                    np.zeros((0, 2)),
                    np.zeros((0, 2)),
                    empty_i,
                )
                self._inflow_end = 0.0
            else:
                nodes = np.concatenate([n for n, _, _ in self._inflows])
                offsets = np.cumsum([0] + [n.size for n, _, _ in self._inflows]).astype(np.int64)
                width = max(t.size for _, t, _ in self._inflows)
                times = np.zeros((len(self._inflows), width))
                q = np.zeros((len(self._inflows), width))
                lengths = np.zeros(len(self._inflows), dtype=np.int64)
                for k, (_, t, d) in enumerate(self._inflows):
                    times[k, : t.size] = t
                    q[k, : t.size] = d
                    lengths[k] = t.size
                self._inflow_table = (
                    (nodes // ncols + PAD).astype(np.int64),
                    (nodes % ncols + PAD).astype(np.int64),
                    offsets,
                    times,
                    q,
                    lengths,
                )
                self._inflow_end = max(float(t[-1]) for _, t, _ in self._inflows)
        return self._inflow_table

    # -- running -------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._time

    @property
    def steps(self) -> int:
        """Number of time steps taken."""
        return self._steps

    def run_one_step(self, dt: float) -> None:
        """Advance by ``dt`` seconds, sub-stepping as the CFL condition needs."""
        if not (dt >= 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite time >= 0 s, got {dt!r}")
        self._sync_in()
        self._advance(self._time + dt, stop_at_rest=False)
        self._write_fields()

    def run_until(
        self,
        t_end: float,
        output_interval: float | None = None,
        callback: Callable[[DepthAveragedFlow], object] | None = None,
        progress: bool | None = None,
        stop_at_rest: bool = True,
    ) -> float:
        """Run until ``t_end`` (s) or until everything has come to rest.

        Parameters
        ----------
        t_end : float
            End time (s), >= the current time.
        output_interval : float, optional
            Interval (s) of the output times ``k · output_interval`` at which
            ``callback`` is called (hit exactly).
        callback : callable, optional
            ``callback(flow)`` at the start, at every output time and at the end
            (also an early end at rest); the grid fields are up to date when it runs.
            An exception raised by the callback stops the run and propagates.
        progress : bool, optional
            Show a tqdm progress bar; default: when stderr is a terminal.
        stop_at_rest : bool
            End early once all material is at rest and no inflow is pending.

        Returns
        -------
        float
            The time reached.
        """
        if not (math.isfinite(t_end) and t_end >= self._time):
            raise ValueError(
                f"t_end must be a finite time >= the current time {self._time}, got {t_end!r}"
            )
        if output_interval is not None and not (
            output_interval > 0.0 and math.isfinite(output_interval)
        ):
            raise ValueError(
                f"output_interval must be a positive time in s, got {output_interval!r}"
            )
        self._sync_in()
        self._write_fields()
        if callback is not None:
            callback(self)
        show = sys.stderr.isatty() if progress is None else bool(progress)
        bar = None
        if show:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=float(t_end - self._time),
                unit="s",
                desc="runout",
                leave=False,
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}{postfix}]",
            )
        start = self._time
        last_called = self._time
        try:
            while self._time < t_end:
                if output_interval is None:
                    target = t_end
                else:
                    k = math.floor(self._time / output_interval + 1e-9) + 1
                    target = min(t_end, k * output_interval)
                status = self._advance(target, stop_at_rest, bar=bar, start=start)
                if status == drv.AT_REST:
                    break
                if output_interval is not None and self._time < t_end and callback is not None:
                    self._write_fields()
                    callback(self)
                    last_called = self._time
        finally:
            if bar is not None:
                bar.close()
        self._write_fields()
        self._grid.at_node["deposit__thickness"][:] = self._grid.at_node["flow__thickness"]
        if callback is not None and self._time != last_called:
            callback(self)
        return self._time

    def _advance(self, target: float, stop_at_rest: bool, bar=None, start: float = 0.0) -> int:
        grid = self._grid
        inflow = self._inflow_arrays()
        settings = np.array(
            [
                grid.dx,
                grid.dy,
                GRAVITY,
                self.cfl,
                self.wet_threshold,
                self.limiter_theta,
                self.fixed_dt or 0.0,
                self.rheology.density,
                self.arrival_threshold,
                self.rest_speed if stop_at_rest else -1.0,
                self.entrainment_coefficient,
                self._energy_budget,
                self.max_dt if not self._inflows else min(self.max_dt, 1.0),
                self._inflow_end,
                self._zmin,
                float(self.order),
                float(self.order),
                self.stop_energy_fraction,
                0.0,  # threads, set below
                1.0 if self.curvature else 0.0,
                1.0 if self._tracking else 0.0,
            ]
        )
        previous = numba.get_num_threads()
        if self.threads is not None:
            numba.set_num_threads(min(int(self.threads), numba.config.NUMBA_NUM_THREADS))
        settings[18] = numba.get_num_threads()
        try:
            while True:
                t, steps, status = drv.advance(
                    self._state,
                    self._stage1,
                    self._stage2,
                    self._geometry.as_tuple(self._layout.status),
                    self._faces,
                    self._work,
                    self._rows,
                    self._active,
                    self._peaks,
                    self._layout.ghosts,
                    inflow,
                    self._erodible,
                    settings,
                    self._kind,
                    self._params,
                    self._time,
                    target,
                    _STEP_BUDGET,
                    self._acc,
                    self._where,
                    self._fluxes,
                )
                self._time = float(t)
                self._steps += int(steps)
                if bar is not None:
                    bar.n = self._time - start
                    bar.set_postfix(
                        steps=self._steps,
                        speed=f"{self._acc[drv.ACC_MAX_SPEED]:.2f} m/s",
                        moving=f"{self.moving_volume():.4g} m³",
                        refresh=False,
                    )
                    bar.refresh()
                if status in (drv.NON_FINITE, drv.ENERGY_GROWTH):
                    self._fail(status)
                if status != drv.BUDGET:
                    return status
        finally:
            if self.threads is not None:
                numba.set_num_threads(previous)

    def _fail(self, status: int) -> None:
        self._write_fields()
        j, i = (int(v) for v in self._where)
        r, c = j - PAD, i - PAD
        node = r * self._layout.ncols + c
        grid = self._grid
        x, y = float(grid.x_of_node[node]), float(grid.y_of_node[node])
        step = self._steps + 1
        what = (
            "non-finite thickness or momentum"
            if status == drv.NON_FINITE
            else "kinetic energy above what the released material can supply"
        )
        courant = self._acc[drv.ACC_COURANT]
        hint = (
            f"; the fixed time step {self.fixed_dt:g} s reached Courant number {courant:.3g}"
            f" (stable up to 1)"
            if self.fixed_dt
            else ""
        )
        raise InstabilityError(
            f"the depth-averaged run became unstable at t = {self._time:.6g} s, step {step}, "
            f"node {node} (x = {x:g}, y = {y:g}): {what}{hint}. The state and peak fields of "
            f"the last good step are kept on the grid.",
            time=self._time,
            step=step,
            node=node,
        )

    # -- diagnostics ---------------------------------------------------------------------
    def total_volume(self) -> float:
        """Volume of material in the domain (m³): bed-normal thickness × bed area."""
        V = self._state[0]
        return float(V[self._layout.status == CORE].sum()) * self._grid.dx * self._grid.dy

    def moving_volume(self) -> float:
        """Volume (m³) of material moving faster than ``rest_speed``."""
        V, PX, PY = self._state
        bounds = self._active[4]
        j0, j1 = int(bounds[0]), int(bounds[1])
        if j1 <= j0:
            return 0.0
        v = V[j0:j1]
        core = self._layout.status[j0:j1] == CORE  # not the ghost copies at the edges
        with np.errstate(divide="ignore", invalid="ignore"):
            speed = np.where(v > 0.0, np.hypot(PX[j0:j1], PY[j0:j1]) / np.where(v > 0, v, 1.0), 0.0)
        return float(v[core & (speed > self.rest_speed)].sum()) * self._grid.dx * self._grid.dy

    def mass_balance(self) -> dict[str, float]:
        """Volumes (m³): released, added, exchanged, inflow, outflow, entrained, in_domain,
        imbalance.

        ``imbalance = in_domain − (released + added + exchanged + inflow + entrained −
        outflow)``, at round-off for a correct run; ``added`` is material put on the grid
        between calls by editing ``flow__thickness``, ``exchanged`` the net volume of
        :meth:`add_material` and :meth:`remove_material`.
        """
        acc = self._acc
        b = {
            "released": self._balance["released"],
            "added": self._balance["added"],
            "exchanged": self._balance["exchanged"],
            "inflow": float(acc[drv.ACC_INFLOW]),
            "outflow": float(acc[drv.ACC_OUTFLOW]),
            "entrained": float(acc[drv.ACC_ENTRAINED]),
            "in_domain": self.total_volume(),
        }
        b["imbalance"] = b["in_domain"] - (
            b["released"]
            + b["added"]
            + b["exchanged"]
            + b["inflow"]
            + b["entrained"]
            - b["outflow"]
        )
        return b

    @property
    def max_courant(self) -> float:
        """Largest Courant number of the steps taken (``dt`` times the CFL rate)."""
        return float(self._acc[drv.ACC_COURANT])

    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        return (
            f"DepthAveragedFlow(grid={self._grid.shape}, rheology={self.rheology!r}, "
            f"order={self.order}, time={self._time:g})"
        )
