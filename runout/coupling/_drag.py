"""The rate-dependent part of the continuum's basal resistance, applied to a zone's grains.

Outside a zone the continuum resists with its rheology's closure ``τ_b(h, U)``; inside
it the grains resist through their contacts, whose contact and rolling friction make a
sliding layer a Coulomb material of friction ``μ_eff``
(:func:`runout.coupling.calibrate_friction`). The contacts carry the rate-independent
part of the resistance; nothing in them carries the part that grows with the speed
(Voellmy's turbulent friction, the viscous or collisional stress of the other laws), so
without it the grains of a Voellmy flow accelerate where the continuum flows at its
steady speed (in ``examples/check_dam_coupled.toml``: from 5–6 m/s at the zone's inlet
to 14 m/s at the dam). This module applies that part to the grains as an external force
(:attr:`runout.dem.Simulation.external_forces`, integrated with the contact forces and
booked in the DEM's energy as ``external_work``).

*What is applied.* The rate-dependent stress is the closure less its static value,
``τ_r(h, U) = τ_b(h, U) − τ_b(h, 0)``, evaluated with the rheology's own Numba form
(:func:`runout.rheology.kernels.basal_resistance`): for Voellmy ``ρ g U² / ξ``; for
Quadratic, Bingham, Johnson and Chen the stress above the yield value; all of it for
Newtonian and Bagnold; zero for Coulomb and Frictionless (no force is set: such zones
run exactly as without this module). It is a stress on the bed under a column of
bed-normal thickness ``h`` and mass ``ρ h`` per unit of bed area; spread over that mass it
is the acceleration ``a = τ_r / (ρ h)`` along ``−U/|U|``, which every grain of the column
receives: grain ``i`` of mass ``m_i`` gets ``F_i = −m_i a U/|U|``. For Voellmy
``a = g |U| U / (ξ h)``. The force on a column, ``Σ m_i a``, is then ``τ_r`` times its bed
area, the continuum's basal stress.

*Which velocity and which thickness.* ``U`` is the column's velocity, not the grain's:
the closure is a function of the depth-averaged velocity, and its power on the column,
``Σ F_i·u_i = −M a U/|U|·Ū``, is the continuum's ``τ_r |U|``; a drag on each grain's own
velocity would make the resistance depend on the grains' fluctuations (the mean of
``|u_i| u_i`` exceeds ``|Ū| Ū``) and damp them, which no depth-averaged closure does. The
columns are the zone's cells: each grain belongs to the node nearest its centre (the
coarse-graining of :meth:`ZoneRun.coarse_grain`), ``U`` is the mass-weighted mean 3-D
velocity of the column's grains and ``h = V_b cosθ / (Δx Δy)`` its bed-normal bulk
thickness (``V_b`` the grains' bulk volume, ``θ`` the terrain's slope at the node).
``h`` is at least one grain diameter (:data:`MIN_THICKNESS_DIAMETERS`): a cell holding a
few grains is patches of a layer one grain thick (a monolayer of spheres has the bulk
thickness ``0.52 d / φ ≈ 0.86 d`` at ``φ = 0.6``), not a film thinner than a grain, which
would take the drag to infinity as ``h → 0``.

*Grains off the bed.* A grain in free flight (thrown off the pile, falling over a dam)
feels no basal resistance: a grain counts in its column and receives the drag only when
its lowest point is at most its column's thickness plus one diameter above the bed
(:data:`FLIGHT_CLEARANCE_DIAMETERS`), measured along the bed's normal from the terrain
the continuum sees (the structures that are part of the terrain file included, so that
grains on a dam's crest are on the bed). The column's thickness for that test is of all
its grains; ``h`` and ``U`` are then those of its grains on the bed.

*Time.* The force is computed at the start of each stretch of DEM steps and held over
it. An explicit drag ``a = k |U| U`` held over ``Δt`` is stable and accurate when ``Δt`` is
short against the relaxation time ``τ = |U| / a`` (Voellmy: ``τ = ξ h / (g |U|)``; in the
check-dam example ``ξ = 300`` m/s² and the stream entering the zone ``h ≈ 0.4`` m at
``|U| ≈ 5`` m/s give 2.4 s, and 0.4 m grains on the one-diameter floor at the 14 m/s they
reached without the drag 0.87 s, against exchanges of at most ``0.5 Δx / u_max``, 0.1 s
at 5 m/s and 0.036 s at 14 m/s on its 1 m cells). The DEM's run to the continuum's time
is split into stretches of at most :data:`HOLD_FRACTION` of the least relaxation time of
the zone's columns (and at least :data:`MIN_HOLD_STEPS` DEM steps), and the force is
taken semi-implicitly, ``a = a_r / (1 + Δt / τ)``: for a pure drag that is the mean
deceleration of the exact solution over the stretch, ``|U|`` is never reversed within
it whatever ``Δt``, and a steady state is shifted by a factor ``1 + Δt/τ`` on ``τ_r``,
at most 1.05 (2.5 % on a Voellmy steady speed) unless the 20-step floor is longer than
5 % of ``τ`` (a relaxation time under 400 DEM steps: then stable, less accurate). In
``tests/coupling/test_drag.py`` (stretches of 0.05 s against ``τ`` ≈ 1 s) the layer
settles 1.6 % above the steady speed.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import NDArray

from runout.constants import GRAVITY
from runout.coupling._insertion import bed_height
from runout.rheology import kernels as rk

__all__ = [
    "FLIGHT_CLEARANCE_DIAMETERS",
    "HOLD_FRACTION",
    "MIN_HOLD_STEPS",
    "MIN_THICKNESS_DIAMETERS",
    "BasalDrag",
    "is_rate_dependent",
    "rate_dependent_acceleration",
    "warn_unrepresented",
]

HOLD_FRACTION = 0.05
"""The longest stretch of DEM steps a drag force is held over, as a fraction of the
least relaxation time ``|U| / a`` of the zone's columns."""

MIN_HOLD_STEPS = 20
"""The fewest DEM steps a drag force is held over (the semi-implicit form keeps a
longer stretch stable)."""

MIN_THICKNESS_DIAMETERS = 1.0
"""The least column thickness ``h`` in the drag, in grain diameters."""

FLIGHT_CLEARANCE_DIAMETERS = 1.0
"""A grain whose lowest point is more than its column's thickness plus this many
diameters above the bed is in free flight: no drag, not counted in the column."""

_RATE_FREE = (rk.FRICTIONLESS, rk.COULOMB)
_YIELD = (rk.BINGHAM, rk.JOHNSON, rk.QUADRATIC, rk.CHEN)


def is_rate_dependent(rheology) -> bool:
    """Whether a rheology's basal resistance has a part that grows with the speed (every
    model but Coulomb and Frictionless)."""
    kind, _ = rheology.numba_form()
    return int(kind) not in _RATE_FREE


def rate_dependent_acceleration(
    rheology, thickness: NDArray, speed: NDArray, slope_cos: NDArray
) -> NDArray:
    """The acceleration ``τ_r / (ρ h)`` (m/s², opposing the motion) of columns.

    ``τ_r(h, U) = τ_b(h, U) − τ_b(h, 0)``, the closure less its static value, from the
    rheology's Numba form; for Voellmy ``g U² / (ξ h)``.

    Parameters
    ----------
    rheology : runout.rheology.Rheology
        The continuum's rheology.
    thickness : ndarray
        Bed-normal thickness ``h`` (m), > 0.
    speed : ndarray
        Column speed ``|U|`` (m/s), >= 0.
    slope_cos : ndarray
        Cosine of the bed's slope (enters the static part only).

    Returns
    -------
    ndarray
        ``τ_r / (ρ h)`` per column, >= 0.
    """
    kind, params = rheology.numba_form()
    h = np.ascontiguousarray(thickness, dtype=np.float64)
    u = np.ascontiguousarray(speed, dtype=np.float64)
    c = np.ascontiguousarray(slope_cos, dtype=np.float64)
    if int(kind) == rk.VOELLMY:  # closed form, without the cancellation of μσ
        return GRAVITY * u * u / (params[2] * h)
    moving = rk.basal_resistance_array(kind, params, h, u, c)
    static = rk.basal_resistance_array(kind, params, h, np.zeros_like(u), c)
    return np.maximum(moving - static, 0.0) / (params[0] * h)


def warn_unrepresented(rheology, label: str) -> None:
    """Warn when the grains cannot carry the static part of a rheology: a yield stress or
    cohesion (Bingham, Johnson, Quadratic, Chen) — their contacts resist by friction
    only, the rate-dependent part is applied as the basal drag."""
    kind, params = rheology.numba_form()
    kind = int(kind)
    if kind not in _YIELD:
        return
    tau0 = float(params[1])
    if tau0 <= 0.0:
        return
    warnings.warn(
        f"{label}: the grains carry {type(rheology).__name__}'s rate-dependent basal "
        f"resistance as a drag, but not its yield stress ({tau0:g} Pa): their contacts "
        "resist with Coulomb friction only (the rheology's friction, else 0.5)",
        UserWarning,
        stacklevel=3,
    )


class BasalDrag:
    """The rate-dependent basal resistance of a zone's columns on its grains.

    Parameters
    ----------
    rheology : runout.rheology.Rheology
        The continuum's rheology (rate-dependent: see :func:`is_rate_dependent`).
    nodes : ndarray of int
        The zone's nodes (the columns).
    index : ndarray of int
        At-node: the zone's column of each node, −1 outside.
    grid : landlab.RasterModelGrid
        The continuum's grid; its ``topographic__elevation`` now is the bed the flight
        test measures from.
    slope_cos : ndarray
        Cosine of the terrain's slope at the zone's nodes.
    bulk_density : float
        The mixture's bulk density ``ρ`` (kg/m³): a grain of mass ``m`` carries the bulk
        volume ``m / ρ``.
    diameter : float
        The grains' diameter (m; the mean by volume of a mixture): the floor of ``h``.
    """

    def __init__(
        self,
        rheology,
        nodes: NDArray[np.int64],
        index: NDArray[np.int64],
        grid,
        slope_cos: NDArray[np.float64],
        bulk_density: float,
        diameter: float,
    ) -> None:
        self.rheology = rheology
        self.nodes = np.asarray(nodes)
        self.index = np.asarray(index)
        self.grid = grid
        nr, nc = grid.shape
        self.bed = (
            np.asarray(grid.at_node["topographic__elevation"], dtype=float).reshape(nr, nc).copy(),
            float(grid.x_of_node[0]),
            float(grid.y_of_node[0]),
            float(grid.dx),
            float(grid.dy),
        )
        self.cth = np.asarray(slope_cos, dtype=float)
        self.bulk_density = float(bulk_density)
        self.h_min = MIN_THICKNESS_DIAMETERS * float(diameter)
        self.area = float(grid.dx * grid.dy)
        self.relaxation = math.inf
        """The least relaxation time ``|U| / a`` (s) of the columns at the last update."""
        self.grounded = 0
        """Grains that received the drag at the last update."""
        self.extra = None
        """Further external forces (N, 3) added to the drag over the next run (the inlet's
        thrust, :mod:`runout.coupling._thrust`), row-aligned with the grains; or None."""

    def columns(self, sim) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Each grain's column and whether it is on the bed; each column's ``h`` and ``U``.

        Returns
        -------
        at : ndarray of int
            Column of each grain (row-aligned with ``sim.particle_ids``; 0 for a grain
            whose nearest node is outside the zone).
        on_bed : ndarray of bool
            Whether the grain is on the bed (not in free flight) and in the zone.
        h : ndarray
            Bed-normal bulk thickness of each column's grains on the bed (m), unfloored.
        u : ndarray
            Mass-weighted mean 3-D velocity of those grains, (k, 3) (m/s).
        """
        k = self.nodes.size
        pos, vel, rad = sim.positions, sim.velocities, sim.radii
        col = self.index[self.grid.find_nearest_node((pos[:, 0], pos[:, 1]), mode="clip")]
        # a grain that crossed out of the zone during the DEM's run is released at the
        # next exchange: until then it is in no column and feels no drag
        inside = col >= 0
        at = np.where(inside, col, 0)
        vb = np.where(inside, sim.masses / self.bulk_density, 0.0)
        cth = self.cth[at]
        h_all = np.bincount(at, weights=vb, minlength=k) / self.area * self.cth
        lift = (pos[:, 2] - bed_height(*self.bed, pos[:, 0], pos[:, 1])) * cth - rad
        reach = np.maximum(h_all[at], self.h_min) + FLIGHT_CLEARANCE_DIAMETERS * 2.0 * rad
        on_bed = inside & (lift <= reach)
        w = np.where(on_bed, vb, 0.0)
        vol = np.bincount(at, weights=w, minlength=k)
        h = vol / self.area * self.cth
        safe = np.where(vol > 0.0, vol, 1.0)
        u = np.column_stack(
            [np.bincount(at, weights=w * vel[:, a], minlength=k) / safe for a in range(3)]
        )
        return at, on_bed, h, u

    def update(self, sim, span: float) -> int:
        """Set the grains' drag for the next stretch of DEM steps; return its length.

        The stretch is at most ``span`` (s, the time left to the exchange), at most
        :data:`HOLD_FRACTION` of the least relaxation time of the columns and at least
        :data:`MIN_HOLD_STEPS` steps; the force is the semi-implicit
        ``a_r / (1 + Δt / τ)`` over it (see the module's docstring).

        Returns
        -------
        int
            DEM steps to take with this force (at least one while ``span`` holds one).
        """
        dt = sim.dt
        n_left = max(math.floor(span / dt + 0.5), 0)
        if n_left == 0:
            return 0
        at, on_bed, h, u = self.columns(sim)
        speed = np.sqrt((u * u).sum(axis=1))
        wet = (h > 0.0) & (speed > 0.0)
        accel = np.zeros(h.size)
        if np.any(wet):
            hh = np.maximum(h[wet], self.h_min)
            accel[wet] = rate_dependent_acceleration(self.rheology, hh, speed[wet], self.cth[wet])
        pull = accel > 0.0
        tau = np.full(h.size, math.inf)
        tau[pull] = speed[pull] / accel[pull]
        self.relaxation = float(tau.min()) if tau.size else math.inf
        hold = HOLD_FRACTION * self.relaxation
        n = n_left if not math.isfinite(hold) else min(n_left, max(MIN_HOLD_STEPS, int(hold / dt)))
        # semi-implicit over the stretch: a / (1 + Δt / τ), along −U/|U|
        factor = np.zeros(h.size)
        factor[pull] = accel[pull] / (1.0 + n * dt / tau[pull]) / speed[pull]
        grain = np.where(on_bed, factor[at], 0.0)
        force = -(sim.masses * grain)[:, None] * u[at]
        self.grounded = int(np.count_nonzero(on_bed & (grain > 0.0)))
        # (plus the inlet's thrust, row-aligned, set by the zone before this DEM run)
        sim.external_forces = force if self.extra is None else force + self.extra
        return n

    def run(self, sim, t: float) -> None:
        """Advance ``sim`` to time ``t`` (s) at its own step, the drag set anew for every
        stretch of steps (:meth:`update`); as many steps as ``round((t − time) / dt)``."""
        n_total = math.floor((t - sim.time) / sim.dt + 0.5)
        while n_total > 0:
            n = self.update(sim, n_total * sim.dt)
            sim.step(n)
            n_total -= n
