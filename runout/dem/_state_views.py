"""The per-particle state of :class:`~runout.dem.simulation.Simulation` in id order, and
the wall force readouts.

Properties (copies) of positions, velocities, spins, external forces, radii, masses and
inertias, row-aligned with ``particle_ids``; the step and rebuild counts; the forces,
force peaks and impulses of the particles on the walls.
"""

from __future__ import annotations

import numpy as np

from runout.dem._layout import PA_EREF, PA_STEPS, PS_DELTA
from runout.dem._lifecycle import _as_points

__all__ = ["StateViews"]


class StateViews:
    """The state in id order; step counts; wall forces, peaks and impulses.

    A part of :class:`~runout.dem.simulation.Simulation` (a mixin).
    """

    @property
    def n_particles(self) -> int:
        """Number of particles."""
        return self._p.n

    def _unwrap(self) -> np.ndarray:
        length = np.where(self._periodic, self._hi - self._lo, 0.0)
        return self._p.x + self._p.image * length

    @property
    def positions(self) -> np.ndarray:
        """Particle centres, (N, dim) (a copy; periodic axes wrapped into the box)."""
        return self._by_id(self._p.x)[:, self._axes]

    @positions.setter
    def positions(self, value):
        pos = _as_points(value, self.n_particles, self.dim, "position")
        self._p.x[np.ix_(self._rank, self._axes)] = pos
        self._ipar[5] = 1
        self._grid_ok = False
        # a move by hand is no work of the contacts in progress: their energy audit is void
        # (E_ref = inf: never judged; the audit of a contact that starts later is kept)
        self._pau[self._pst[:, PS_DELTA] > 0.0, PA_EREF] = np.inf
        wha = self._p.wha
        wha[wha[..., 2 + PA_STEPS] > 0.0, 2 + PA_EREF] = np.inf

    @property
    def unwrapped_positions(self) -> np.ndarray:
        """Particle centres with the periodic crossings undone, (N, dim)."""
        return self._unwrap()[self._rank][:, self._axes]

    @property
    def velocities(self) -> np.ndarray:
        """Particle velocities (at the last half step), (N, dim)."""
        return self._by_id(self._p.v)[:, self._axes]

    @velocities.setter
    def velocities(self, value):
        vel = _as_points(value, self.n_particles, self.dim, "velocity")
        self._p.v[np.ix_(self._rank, self._axes)] = vel
        self._p.v[self._p.fixed] = 0.0

    @property
    def spins(self) -> np.ndarray:
        """Angular velocities: (N, 3) in 3-D; (N,) counter-clockwise in 2-D."""
        if self.dim == 2:
            return -self._by_id(self._p.w[:, 1])
        return self._by_id(self._p.w)

    @spins.setter
    def spins(self, value):
        if self.dim == 2:
            s = -np.broadcast_to(np.asarray(value, float), (self.n_particles,))
            self._p.w[self._rank, 1] = s
        else:
            self._p.w[self._rank] = _as_points(value, self.n_particles, 3, "spin")
        self._p.w[self._p.fixed] = 0.0

    @property
    def external_forces(self) -> np.ndarray:
        """External forces on the particles, (N, dim) (N), row-aligned with :attr:`particle_ids`.

        Added to each particle's force at every step until changed (e.g. the drag or the
        pressure of a continuum around it); zero for new particles, dropped with removed
        ones, ignored for fixed ones. Their work enters :meth:`energy` as
        ``external_work``. A copy: assign the whole array to change it.
        """
        return self._by_id(self._p.fext)[:, self._axes]

    @external_forces.setter
    def external_forces(self, value):
        f = _as_points(value, self.n_particles, self.dim, "external force")
        self._p.fext[np.ix_(self._rank, self._axes)] = f
        self._ipar[14] = int(bool(np.any(self._p.fext != 0.0)))

    @property
    def radii(self) -> np.ndarray:
        """Particle radii, (N,)."""
        return self._by_id(self._p.rad)

    @property
    def masses(self) -> np.ndarray:
        """Particle masses, (N,)."""
        return self._by_id(self._p.mass)

    @property
    def inertias(self) -> np.ndarray:
        """Moments of inertia, (N,)."""
        return self._by_id(self._p.inertia)

    @property
    def n_steps(self) -> int:
        """Steps taken so far."""
        return int(self._ipar[7])

    @property
    def n_rebuilds(self) -> int:
        """Verlet-list rebuilds so far."""
        return int(self._ipar[6])

    @property
    def wall_forces(self) -> np.ndarray:
        """Force of the particles on each wall at the last step, (n_walls, dim) (N)."""
        return self._winst[:, self._axes].copy()

    def wall_force_peaks(self, reset: bool = True) -> np.ndarray:
        """The largest force magnitude on each wall since the last call, (n_walls,) (N).

        The magnitude ``|F|`` of the force of the particles on the wall (as
        :attr:`wall_forces`) is checked at every step; this returns the largest one since
        the previous call with ``reset`` (or since the start, or since the wall was
        added), and with ``reset`` starts the next interval. Records keep their own
        per-interval peaks (``wall_force_peak`` in :meth:`results`), independent of these
        calls.
        """
        out = self._wpeak[:, 0].copy()
        if reset:
            self._wpeak[:, 0] = 0.0
        return out

    @property
    def wall_impulses(self) -> np.ndarray:
        """Time integral of the force on each wall since the start, (n_walls, dim) (N s)."""
        return self._wimp[:, self._axes].copy()
