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
from typing import ClassVar

import numpy as np
from landlab import Component, RasterModelGrid

from runout.constants import SOLVER_DEFAULTS as D
from runout.depthavg import _bounds as B
from runout.depthavg import _driver as drv
from runout.depthavg._exchange import ExchangeMixin
from runout.depthavg._fields import FieldsMixin
from runout.depthavg._layout import PAD, build_geometry, build_layout
from runout.depthavg._reconstruct import CORE
from runout.depthavg._running import RunMixin
from runout.depthavg._sources import InflowMixin
from runout.depthavg._stage import PARAMETER_SLOTS
from runout.fields import FIELDS
from runout.rheology import Rheology

__all__ = ["DepthAveragedFlow"]


def _field_doc(units: str, doc: str, intent: str = "out", optional: bool = False) -> dict:
    return {
        "dtype": float,
        "intent": intent,
        "optional": optional,
        "units": units,
        "mapping": "node",
        "doc": doc,
    }


class DepthAveragedFlow(RunMixin, FieldsMixin, InflowMixin, ExchangeMixin, Component):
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
    seal_deposits : bool
        Leave deposits sealed at rest out of the CFL rate (first order, adaptive step,
        no inflow or entrainment; see :mod:`runout.depthavg._sealing`): once most of
        the material has stopped, the step is set by what still moves, up to
        ``1 / cfl`` times longer. On by default; ``False`` gives every occupied cell's
        rate, as before.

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
        name: _field_doc(FIELDS[name].landlab_units, FIELDS[name].doc, intent, optional)
        for name, intent, optional in (
            ("topographic__elevation", "inout", False),
            ("flow__thickness", "inout", False),
            ("flow__velocity_x", "inout", True),
            ("flow__velocity_y", "inout", True),
            ("flow__speed", "out", False),
            ("flow__thickness_max", "out", False),
            ("flow__speed_max", "out", False),
            ("flow__pressure_max", "out", False),
            ("flow__arrival_time", "out", False),
            ("deposit__thickness", "out", False),
            ("erodible__thickness", "inout", True),
        )
    }

    def __init__(
        self,
        grid: RasterModelGrid,
        rheology: Rheology,
        *,
        cfl: float = D.cfl,
        order: int = D.order,
        wet_threshold: float = D.wet_threshold,
        arrival_threshold: float = D.arrival_threshold,
        entrainment_coefficient: float = D.entrainment_coefficient,
        fixed_dt: float | None = None,
        rest_speed: float = D.rest_speed,
        stop_energy_fraction: float = D.stop_energy_fraction,
        limiter_theta: float = D.limiter_theta,
        max_dt: float = math.inf,
        threads: int | None = None,
        curvature: bool = D.curvature,
        track_fluxes: bool = False,
        seal_deposits: bool = D.seal_deposits,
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
        self.seal_deposits = bool(seal_deposits)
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
        bounds = B.new_bounds(NY, NX, PAD)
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

    # -- running -------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._time

    @property
    def steps(self) -> int:
        """Number of time steps taken."""
        return self._steps

    # -- diagnostics ---------------------------------------------------------------------
    def total_volume(self) -> float:
        """Volume of material in the domain (m³): bed-normal thickness × bed area."""
        V = self._state[0]
        return float(V[self._layout.status == CORE].sum()) * self._grid.dx * self._grid.dy

    def moving_volume(self) -> float:
        """Volume (m³) of material moving faster than ``rest_speed``."""
        V, PX, PY = self._state
        bounds = self._active[4]
        j0, j1 = int(bounds[B.ROW_FIRST]), int(bounds[B.ROW_END])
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
        """Largest Courant number of the steps taken (``dt`` times the CFL rate).

        With ``seal_deposits`` the rate leaves out the cells of deposits sealed at rest,
        which run at a Courant number of at most 1 and do not change.
        """
        return float(self._acc[drv.ACC_COURANT])

    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        return (
            f"DepthAveragedFlow(grid={self._grid.shape}, rheology={self.rheology!r}, "
            f"order={self.order}, time={self._time:g})"
        )
