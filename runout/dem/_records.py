"""Contact queries, records and results of :class:`~runout.dem.simulation.Simulation`.

The contacts of the last force evaluation (per particle, as id pairs), snapshots of the
state (:meth:`record`) and their Dataset (:meth:`results`), and VTK output.
"""

from __future__ import annotations

import numpy as np

from runout.dem._energy_ledger import ENERGY_PARTS
from runout.dem.neighbours import brute_force_pairs

__all__ = ["Records"]


class Records:
    """Contact queries, snapshots and results.

    A part of :class:`~runout.dem.simulation.Simulation` (a mixin).
    """

    @property
    def _pcount(self) -> np.ndarray:
        """Contacts of every particle at the last force evaluation (internal order)."""
        n = self.n_particles
        ii = np.repeat(np.arange(n), np.diff(self._ptr))
        on = self._pst[:, 0] > 0.0
        return (
            self._p.wcount
            + np.bincount(ii[on], minlength=n)
            + np.bincount(self._nbr[on], minlength=n)
        )

    def _contact_force_sums(self) -> np.ndarray:
        """Σ|F_n| over the contacts of every particle at the last force evaluation."""
        n = self.n_particles
        ii = np.repeat(np.arange(n), np.diff(self._ptr))
        on = self._pst[:, 0] > 0.0
        fn = np.abs(self._pst[on, 1])
        return (
            self._p.wfn
            + np.bincount(ii[on], weights=fn, minlength=n)
            + np.bincount(self._nbr[on], weights=fn, minlength=n)
        )

    def _pairs_by_id(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """Internal pairs as particle-id pairs ``(i, j)``, ``i < j``, sorted by (i, j)."""
        if self._renumbered:
            a, b = self._p.order[ii], self._p.order[jj]
            ii, jj = np.minimum(a, b), np.maximum(a, b)
            srt = np.lexsort((jj, ii))
            ii, jj = ii[srt], jj[srt]
        return np.column_stack([ii, jj]).astype(np.int64)

    def neighbour_pairs(self) -> np.ndarray:
        """Particle-id pairs ``(i, j)``, ``i < j``, of the current Verlet list, (npairs, 2)."""
        ii = np.repeat(np.arange(self.n_particles), np.diff(self._ptr))
        return self._pairs_by_id(ii, self._nbr)

    def contact_pairs(self) -> np.ndarray:
        """Particle-id pairs ``(i, j)`` in contact at the last force evaluation, (ncontacts, 2)."""
        ii = np.repeat(np.arange(self.n_particles), np.diff(self._ptr))
        on = self._pst[:, 0] > 0.0
        return self._pairs_by_id(ii[on], self._nbr[on])

    def brute_force_pairs(self, extra: float = 0.0) -> np.ndarray:
        """O(N²) reference: pairs closer than ``R_i + R_j + extra`` (tests)."""
        length = self._fpar[10:13].copy()
        pairs = brute_force_pairs(
            self._p.x, self._p.rad, extra, self._fpar[7:10].copy(), length, self._periodic
        )
        if pairs.size:
            keep = ~(self._p.fixed[pairs[:, 0]] & self._p.fixed[pairs[:, 1]])
            pairs = pairs[keep]
        return self._pairs_by_id(pairs[:, 0], pairs[:, 1])

    def record(self) -> None:
        """Take a snapshot of the state (kept for :meth:`results`)."""
        span = self.time - self._t_last_record
        imp = self._wimp - self._wimp_last
        mean_force = imp / span if span > 0 else self._winst.copy()
        peak = self._wpeak[:, 1].copy() if span > 0 else np.linalg.norm(self._winst, axis=1)
        self._wpeak[:, 1] = 0.0
        self._wimp_last = self._wimp.copy()
        self._t_last_record = self.time
        n = self.n_particles
        cnt = self._by_id(self._pcount).astype(float)
        pfn = self._by_id(self._contact_force_sums())
        with np.errstate(invalid="ignore", divide="ignore"):
            mfn = np.where(cnt > 0, pfn / np.maximum(cnt, 1), 0.0)
        e = (
            self._energy_dict(self._ebuf)
            if self.n_steps
            else (self._probe_energy() if n else {k: 0.0 for k in (*ENERGY_PARTS, "total", "time")})
        )
        self._records.append(
            {
                "time": self.time,
                "positions": self.positions,
                "unwrapped": self.unwrapped_positions,
                "velocities": self.velocities,
                "spins": self.spins,
                "radii": self.radii,
                "coordination": cnt,
                "mean_normal_force": mfn,
                "wall_force": self._winst[:, self._axes].copy(),
                "wall_mean_force": mean_force[:, self._axes].copy(),
                "wall_force_peak": peak,
                "energy": e,
                "n": n,
                "ids": self.particle_ids,
            }
        )

    def results(self, layout: str = "auto"):
        """The snapshots as an :class:`xarray.Dataset`.

        Each snapshot (:meth:`record`) keeps the ids present and their state, so records
        keep working while particles come and go.

        Parameters
        ----------
        layout : {"auto", "wide", "long"}
            ``"wide"``: ``particle`` × ``time`` (coordinate ``particle``: the ids recorded
            at least once; NaN where a particle is absent — the layout of runs without
            removals). ``"long"``: one row per particle and snapshot along ``record``, with
            the coordinates ``particle_id`` and ``time`` (and ``snapshot``, its index) along
            it; per-snapshot variables (energies, wall forces, ``n_particles``) over
            ``snapshot`` with ``snapshot_time``. ``"auto"`` (default): wide until a
            particle has been removed, long after. E.g. the track of particle 7 in the long
            layout: ``ds.isel(record=np.flatnonzero(ds.particle_id.values == 7))``.
        """
        from runout.dem.output import records_to_dataset

        return records_to_dataset(self, layout)

    def write_vtk(self, path) -> None:
        """Write the current particles as a legacy VTK file (points with radius, velocity)."""
        from runout.dem.output import write_vtk

        write_vtk(path, self.positions, self.radii, self.velocities, self.spins, dim=self.dim)
