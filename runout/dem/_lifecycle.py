"""Particle lifecycle of :class:`~runout.dem.simulation.Simulation`: adding and removing
particles, their ids and the internal order.

Ids are given in increasing order and never reused; the state arrays are held in the
internal (cell) order and shown in ascending id order (``_rank``). Adding checks the
overlaps of the new particles through the cell grid of the last list build; removing
compacts every per-particle and per-pair array and books what leaves in the energy ledger.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from runout.dem.materials import Material
from runout.dem.neighbours import build_verlet, grid_overlaps

__all__ = ["ParticleLifecycle", "RemovedParticles"]


def _as_ids(ids) -> np.ndarray:
    arr = np.asarray(ids)
    if arr.size and arr.dtype.kind not in "iu":
        raise ValueError(f"particle ids must be integers, got {arr.dtype} values")
    return arr.astype(np.int64).ravel()


@dataclass(frozen=True)
class RemovedParticles:
    """What :meth:`Simulation.remove_particles` took out, in the order of the ids given.

    Attributes
    ----------
    ids : ndarray of int64, (k,)
    masses, radii, volumes : ndarray, (k,)
        kg, m, m³.
    positions, velocities : ndarray, (k, dim)
        Centres (wrapped into the box on periodic axes) and velocities (last half step).
    spins : ndarray
        (k, 3) in 3-D, (k,) counter-clockwise in 2-D (rad/s).
    time : float
        Simulation time of the removal (s).
    """

    ids: np.ndarray
    masses: np.ndarray
    radii: np.ndarray
    volumes: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    spins: np.ndarray
    time: float


def _as_points(a, n_expected, dim, name) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1 and n_expected == 1 and arr.size == dim:
        arr = arr.reshape(1, dim)
    if arr.shape != (n_expected, dim):
        raise ValueError(f"{name} must have shape ({n_expected}, {dim}), got {arr.shape}")
    bad = ~np.all(np.isfinite(arr), axis=1)
    if bad.any():
        raise ValueError(f"{name} of particle {int(np.flatnonzero(bad)[0])} is not finite")
    return arr


class ParticleLifecycle:
    """Adding and removing particles; particle ids and rows.

    A part of :class:`~runout.dem.simulation.Simulation` (a mixin).
    """

    def add_particles(
        self,
        positions,
        radii,
        density=2500.0,
        velocities=None,
        spins=None,
        material: Material | None = None,
        *,
        fixed: bool = False,
        overlap_tolerance: float = 0.01,
    ) -> np.ndarray:
        """Add particles; returns their ids.

        Ids (int64) are given in increasing order and never reused. Row ``i`` of every
        state array (:attr:`positions`, :attr:`velocities`, …) belongs to
        ``particle_ids[i]``, rows in ascending id order. Until a particle is removed the
        ids equal the row indices (as they always did); after :meth:`remove_particles` they
        do not — a caller that indexes the state arrays with ids must then go through
        :meth:`rows_of` (the first removal warns about it with a ``FutureWarning``).

        Parameters
        ----------
        positions : array_like, (N, dim)
            Centres.
        radii : float or array_like (N,)
            Radii (> 0).
        density : float or array_like (N,)
            Densities (> 0, kg/m³).
        velocities : array_like (N, dim), optional
        spins : array_like, optional
            (N, 3) in 3-D, (N,) in 2-D (rad/s).
        material : LinearSpringDashpot or HertzMindlin
            Contact material of these particles.
        fixed : bool
            Frozen particles (they do not move; e.g. a rough base).
        overlap_tolerance : float
            Largest initial overlap allowed, as a fraction of the smaller radius.

        Returns
        -------
        ndarray of int64
            The ids of the new particles.

        Raises
        ------
        ValueError
            On a non-positive or non-finite radius or density, non-finite positions or
            velocities, a particle outside the domain, or an overlap beyond the tolerance;
            the message names the particle (index in this call; an existing particle by
            its id).
        """
        if material is None:
            raise ValueError("add_particles needs a material (LinearSpringDashpot or HertzMindlin)")
        pos = np.asarray(positions, dtype=float)
        if pos.ndim == 1 and pos.size == self.dim:
            pos = pos.reshape(1, self.dim)
        if pos.ndim != 2 or pos.shape[1] != self.dim:
            raise ValueError(f"positions must have shape (N, {self.dim}), got {pos.shape}")
        n = pos.shape[0]
        pos = _as_points(pos, n, self.dim, "position")
        rad = np.broadcast_to(np.asarray(radii, dtype=float), (n,)).copy()
        for k in range(n):
            if not (math.isfinite(rad[k]) and rad[k] > 0):
                raise ValueError(
                    f"radius of particle {k} must be positive and finite, got {rad[k]!r}"
                )
        rho = np.broadcast_to(np.asarray(density, dtype=float), (n,)).copy()
        for k in range(n):
            if not (math.isfinite(rho[k]) and rho[k] > 0):
                raise ValueError(
                    f"density of particle {k} must be positive and finite, got {rho[k]!r}"
                )
        vel = (
            np.zeros((n, self.dim))
            if velocities is None
            else _as_points(velocities, n, self.dim, "velocity")
        )
        if spins is None:
            spn = np.zeros((n, 3))
        elif self.dim == 2:
            s = np.broadcast_to(np.asarray(spins, dtype=float), (n,))
            if not np.all(np.isfinite(s)):
                raise ValueError(
                    f"spin of particle {int(np.flatnonzero(~np.isfinite(s))[0])} is not finite"
                )
            spn = np.zeros((n, 3))
            spn[:, 1] = -s
        else:
            spn = _as_points(spins, n, 3, "spin")
        x3 = np.zeros((n, 3))
        x3[:, self._axes] = pos
        v3 = np.zeros((n, 3))
        v3[:, self._axes] = vel
        if self._domain:
            for k in range(n):
                lo = self._lo[self._axes]
                hi = self._hi[self._axes]
                if (
                    np.any(pos[k] < lo)
                    or np.any(pos[k] > hi)
                    or np.any((pos[k] == hi) & self._periodic[self._axes])
                ):
                    raise ValueError(f"particle {k} at {pos[k].tolist()} is outside the domain")
        if self.dim == 2 and self.disk_thickness is not None:
            vol = math.pi * rad**2 * self.disk_thickness
            mass = rho * vol
            inertia = 0.5 * mass * rad**2
        else:
            vol = 4.0 / 3.0 * math.pi * rad**3
            mass = rho * vol
            inertia = 0.4 * mass * rad**2
        # overlaps, against the new and the existing particles
        n0 = self._p.n
        if n0 + n > 1:
            length = self._fpar[10:13]
            ii, nbr = self._touching(x3, rad)  # combined rows: existing, then these
            if nbr.size:
                old = ii < n0
                xa = np.empty((ii.size, 3))
                ra = np.empty(ii.size)
                xa[old] = self._p.x[ii[old]]
                ra[old] = self._p.rad[ii[old]]
                xa[~old] = x3[ii[~old] - n0]
                ra[~old] = rad[ii[~old] - n0]
                rb = rad[nbr - n0]
                d = xa - x3[nbr - n0]
                d -= np.where(self._periodic, length * np.rint(d / length), 0.0)
                ov = ra + rb - np.sqrt((d * d).sum(1))
                rel = ov / np.minimum(ra, rb)
                badk = np.flatnonzero(rel > overlap_tolerance)
                if badk.size:
                    k = badk[0]
                    a, b = int(ii[k]), int(nbr[k])
                    raise ValueError(
                        f"particle {b - n0} overlaps "
                        + (
                            f"particle {a - n0} of this call"
                            if a >= n0
                            else f"existing particle {int(self._p.order[a])}"
                        )
                        + f" by {rel[k]:.3g} of its radius (tolerance {overlap_tolerance})"
                    )
        mi = self._material_index(material)
        if fixed:
            v3[:] = 0.0
            spn[:] = 0.0
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        self._p.append(
            n,
            x=x3,
            v=v3,
            w=spn,
            rad=rad,
            mass=mass,
            inertia=inertia,
            vol=vol,
            density=rho,
            fixed=bool(fixed),
            mat=mi,
            xb=x3,
            order=ids,
        )
        # the wall contacts of the last step are forgotten until the next step
        self._p.wcount[:] = 0
        self._p.wfn[:] = 0.0
        self._p.bad[:] = 0
        # the new ids exceed all others: they are the last rows, internal and user-facing
        self._rank = np.concatenate([self._rank, np.arange(n0, n0 + n)])
        self._renumbered = self._renumbered or bool(np.any(ids != np.arange(n0, n0 + n)))
        # pad the neighbour rows of the new particles (no old neighbours)
        self._ptr = np.concatenate([self._ptr, np.full(n, self._ptr[-1])])
        self._ipar[5] = 1
        if self._ledger_running():
            # their entry is booked at their first step (energy()["energy_added"])
            self._p.fresh[self._p.n - n :] = True
        else:
            self._e0 = None
            self._ipar[9] = 0
        return ids

    # Indexed overlap check of added particles: the cell grid of the last neighbour-list
    # build holds every particle that existed then, binned where it was (at xb). Each has
    # moved less than half the skin since, unless a rebuild is due or particles were moved
    # by hand: then the largest move since is measured (O(N), but vectorised and far
    # cheaper than a search). Particles added since are checked directly. Before the first
    # step, and for large batches, all particles are searched as before.
    def _touching(self, x3: np.ndarray, rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs ``(a, b)``, ``a < b``, sorted, of touching spheres with ``b`` one of the new
        ones; rows ``0 … n0 − 1`` are the existing particles (internal), ``n0 + q`` new one
        ``q``."""
        p = self._p
        n0, k = p.n, x3.shape[0]
        length = self._fpar[10:13].copy()
        grid = self._grid
        pending = n0 - grid[4] if grid is not None else 0
        if grid is None or pending * k > 10**6 or k > max(n0, 1000):
            allx = np.concatenate([p.x, x3])
            allr = np.concatenate([p.rad, rad])
            ptr, nbr = build_verlet(
                allx,
                allr,
                np.zeros(n0 + k, dtype=np.bool_),
                0.0,
                self._fpar[7:10].copy(),
                length,
                self._periodic,
            )
            ii = np.repeat(np.arange(n0 + k), np.diff(ptr))
            keep = nbr >= n0
            return ii[keep], nbr[keep]
        box, nc, cell_start, cell_particles, n_grid, rmax = grid
        if self._grid_ok:
            drift = 0.5 * self._fpar[6]
        else:
            d = p.x[:n_grid] - p.xb[:n_grid]
            drift = float(np.sqrt((d * d).sum(1).max())) if n_grid else 0.0
        reach = float(rad.max()) + rmax + drift
        q, j = grid_overlaps(
            x3, rad, p.x, p.rad, box, nc, cell_start, cell_particles, reach, length, self._periodic
        )
        a_parts = [j]
        b_parts = [n0 + q]
        if pending:  # added since the grid was built
            d = x3[:, None, :] - p.x[None, n_grid:, :]
            d -= np.where(self._periodic, length * np.rint(d / length), 0.0)
            cut = rad[:, None] + p.rad[None, n_grid:]
            qq, pp = np.nonzero((d * d).sum(-1) < cut * cut)
            a_parts.append(n_grid + pp)
            b_parts.append(n0 + qq)
        if k > 1:  # among themselves
            ptr, nbr = build_verlet(
                x3,
                rad,
                np.zeros(k, dtype=np.bool_),
                0.0,
                self._fpar[7:10].copy(),
                length,
                self._periodic,
            )
            a_parts.append(n0 + np.repeat(np.arange(k), np.diff(ptr)))
            b_parts.append(n0 + nbr)
        a = np.concatenate(a_parts).astype(np.int64)
        b = np.concatenate(b_parts).astype(np.int64)
        srt = np.lexsort((b, a))
        return a[srt], b[srt]

    # The state arrays are in the internal order (cell order when spatially sorted):
    # internal row i holds particle id _p.order[i]. The user-facing rows are in ascending
    # id order; user row r is internal row _rank[r] and holds id particle_ids[r].
    def _sync_order(self):
        """Recompute ``_rank`` from the ids (after a renumbering, an addition or a removal)."""
        self._nsorts = int(self._ipar[12])
        order = self._p.order
        n = order.size
        ident = np.arange(n)
        self._renumbered = bool(np.any(order != ident))  # ids differ from internal rows
        if self._removed_any:
            self._rank = np.argsort(order, kind="stable")
        else:  # ids are 0 … N−1
            self._rank = np.empty_like(order)
            self._rank[order] = ident
        self._sorted = bool(np.any(self._rank != ident))  # user rows differ from internal

    def _by_id(self, a: np.ndarray) -> np.ndarray:
        """Rows of an internal per-particle array in user-row (ascending id) order (a copy)."""
        return a[self._rank] if self._sorted else a.copy()

    @property
    def particle_ids(self) -> np.ndarray:
        """Particle ids (int64, ascending), row-aligned with every state array.

        Row ``i`` of :attr:`positions`, :attr:`velocities`, :attr:`spins`, :attr:`radii`,
        :attr:`masses`, :attr:`external_forces` … belongs to particle ``particle_ids[i]``.
        Ids are given by :meth:`add_particles` in increasing order and never reused; until a
        particle is removed they equal the row indices.
        """
        return self._p.order[self._rank] if self._sorted else self._p.order.copy()

    def rows_of(self, ids) -> np.ndarray:
        """Rows of the state arrays that hold the particles ``ids`` (in the order given).

        Raises
        ------
        ValueError
            If an id is not (or no longer) in the simulation, or not an integer.
        """
        ids = _as_ids(ids)
        have = self.particle_ids
        if ids.size == 0:
            return np.zeros(0, dtype=np.int64)
        rows = np.minimum(np.searchsorted(have, ids), max(have.size - 1, 0))
        missing = np.ones(ids.size, bool) if have.size == 0 else have[rows] != ids
        if np.any(missing):
            bad = int(ids[np.flatnonzero(missing)[0]])
            raise ValueError(f"particle id {bad} is not in the simulation")
        return rows.astype(np.int64)

    def remove_particles(self, ids) -> RemovedParticles:
        """Remove particles; returns what they carried out, in the order of ``ids``.

        Every per-particle array is compacted (the state, the wall-contact histories, the
        internal spatial-sort order) and so is every per-contact array: the pairs of a
        removed particle leave the neighbour list, the pairs of the others keep their
        tangential and rolling histories, and no list rebuild is forced (the list stays
        valid). The ids of the other particles do not change, but their rows do: after a
        removal ``particle_ids[i]`` (or :meth:`rows_of`) says which particle row ``i``
        holds — the ids :meth:`add_particles` returned are then no longer row indices
        (a ``FutureWarning`` says so at the first removal).

        Parameters
        ----------
        ids : int or array_like of int
            Particle ids (as returned by :meth:`add_particles`), each at most once.

        Returns
        -------
        RemovedParticles
            ``ids``, ``masses``, ``radii``, ``volumes``, ``positions`` (wrapped into the box
            on periodic axes), ``velocities`` and ``spins`` (as the properties of the same
            names) of the removed particles, and the ``time``.

        Raises
        ------
        ValueError
            If an id is not in the simulation, is given twice or is not an integer.
        """
        ids = _as_ids(ids)
        uniq, counts = np.unique(ids, return_counts=True)
        if np.any(counts > 1):
            raise ValueError(f"particle id {int(uniq[np.argmax(counts > 1)])} is given twice")
        rows = self.rows_of(ids)
        internal = self._rank[rows]
        p = self._p
        if self.dim == 2:
            spins = -p.w[internal, 1]
        else:
            spins = p.w[internal].copy()
        out = RemovedParticles(
            ids=ids.copy(),
            masses=p.mass[internal].copy(),
            radii=p.rad[internal].copy(),
            volumes=p.vol[internal].copy(),
            positions=p.x[internal][:, self._axes],
            velocities=p.v[internal][:, self._axes],
            spins=spins,
            time=float(self.time),
        )
        if ids.size == 0:
            return out
        if not self._removed_any:
            warnings.warn(
                "particles were removed: from now on the ids returned by add_particles are "
                "not row indices of the state arrays; rows follow Simulation.particle_ids "
                "(use Simulation.rows_of(ids) to find a particle's row)",
                FutureWarning,
                stacklevel=2,
            )
        self._book_exits(internal)
        keep = np.ones(p.n, dtype=bool)
        keep[internal] = False
        self._compact(keep)
        return out

    def _compact(self, keep: np.ndarray) -> None:
        """Keep the particles ``keep`` (internal rows): per-particle and per-pair arrays."""
        n = self._p.n
        new_index = np.cumsum(keep) - 1
        ii = np.repeat(np.arange(n), np.diff(self._ptr))
        sel = keep[ii] & keep[self._nbr]
        n_new = int(keep.sum())
        counts = np.bincount(new_index[ii[sel]], minlength=n_new)
        self._ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._nbr = new_index[self._nbr[sel]].astype(np.int64)
        self._psh = self._psh[sel]
        self._ht = self._ht[sel]
        self._hr = self._hr[sel]
        self._pst = self._pst[sel]
        self._pau = self._pau[sel]
        self._p.take(np.flatnonzero(keep))
        if self._grid is not None:
            box, nc, cell_start, cell_particles, n_grid, _ = self._grid
            cp = np.where(cell_particles >= 0, cell_particles, 0)
            cp = np.where((cell_particles >= 0) & keep[cp], new_index[cp], -1)
            self._grid = (box, nc, cell_start, cp, int(keep[:n_grid].sum()), self._grid[5])
        self._removed_any = True
        self._sync_order()
