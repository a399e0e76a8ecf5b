"""The user-facing :class:`Simulation`: state, materials, walls, time step, runs, records."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from runout.dem import engine
from runout.dem._layout import (
    E_AC,
    E_ADDED,
    E_AF,
    E_AL,
    E_AM,
    E_AX,
    E_DDASH,
    E_DEST,
    E_DFRIC,
    E_DLOCAL,
    E_DMASS,
    E_EN,
    E_ET,
    E_FIELDS,
    E_KR,
    E_KT,
    E_PG,
    E_REMOVED,
    E_TIME,
    E_UD,
    E_UF,
    E_WDT,
    E_WEXT,
    E_WFLUID,
    PE_AC,
    PE_AF,
    PE_AL,
    PE_AM,
    PE_AX,
    PE_BC,
    PE_BF,
    PE_BL,
    PE_BM,
    PE_BX,
    PE_EWN,
    PE_EWT,
    PE_KR,
    PE_KT,
    PE_PG,
    RENUMBER,
)
from runout.dem.errors import InstabilityError
from runout.dem.fluid import Fluid
from runout.dem.materials import (
    LAW_LINEAR,
    NPARAM,
    HertzMindlin,
    LinearSpringDashpot,
    Material,
    pair_parameters,
    wall_parameters,
)
from runout.dem.neighbours import brute_force_pairs, build_verlet, grid_overlaps
from runout.dem.state import ParticleState
from runout.dem.walls import NFPAR, NIPAR, Wall

__all__ = ["RemovedParticles", "Simulation"]

_REASONS = {1: "non-finite state", 2: "overlap", 3: "energy growth"}
ENERGY_PARTS = (
    "kinetic_translational",
    "kinetic_rotational",
    "gravitational",
    "elastic_normal",
    "elastic_tangential",
    "dissipated_dashpot",
    "dissipated_friction",
    "dissipated_mass_damping",
    "dissipated_local_damping",
    "fluid_work",
    "external_work",
    "energy_added",
    "energy_removed",
    "time_step_work",
)
_EIDX = (
    E_KT,
    E_KR,
    E_PG,
    E_EN,
    E_ET,
    E_DDASH,
    E_DFRIC,
    E_DMASS,
    E_DLOCAL,
    E_WFLUID,
    E_WEXT,
    E_ADDED,
    E_REMOVED,
    E_WDT,
)


def _ledger_total(d: dict) -> float:
    """The conserved total of an energy dict: stock and dissipated energy, minus the work
    done on the particles from outside and the energy added, plus the energy removed."""
    return (
        sum(d[k] for k in ENERGY_PARTS[:9])
        - d["fluid_work"]
        - d["external_work"]
        - d["energy_added"]
        + d["energy_removed"]
        - d["time_step_work"]
    )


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


class Simulation:
    """A discrete element simulation of spheres (3-D) or disks in the x–z plane (2-D).

    Parameters
    ----------
    dim : {2, 3}
        3: spheres; 2: disks in the x–z plane (positions ``(x, z)``, gravity ``(gx, gz)``,
        spins scalar, counter-clockwise positive seen with x to the right and z up).
    gravity : sequence of float, optional
        Gravitational acceleration (m/s²); default ``(0, 0, −9.81)`` or ``(0, −9.81)``.
    dt : float, optional
        Time step (s). None: ``dt_fraction`` times :meth:`critical_time_step`, updated when
        particles are added. A fixed step above the critical one raises ``ValueError`` on
        the next :meth:`step`/:meth:`run` unless ``allow_unstable``.
    domain : (lo, hi), optional
        Box corners (``dim`` numbers each). Needed for periodic axes; particles must be
        added inside it.
    periodic : sequence of bool, optional
        Periodic axes (``dim`` flags); the box length there must exceed
        ``2 (2 R_max + skin)``.
    skin : float, optional
        Verlet skin; default 0.1 × the largest particle diameter.
    mass_damping : float
        Mass-proportional (Rayleigh) damping coefficient ``α`` (1/s) of the seed's
        eq. iv.12.
    local_damping : float
        Cundall's local non-viscous damping coefficient (0 to 1), for quasi-static
        settling.
    dt_fraction : float
        Fraction of the critical step used when ``dt`` is None.
    allow_unstable : bool
        Allow a fixed ``dt`` above the critical one (for stability studies).
    fluid : Fluid, optional
        Interstitial fluid (buoyancy and drag).
    disk_thickness : float, optional
        2-D only: disks of this thickness (mass ``ρ π R² t``, inertia ``m R²/2``); default:
        the mass and inertia of a sphere of the same radius.
    overlap_limit : float
        A run stops when an overlap exceeds this fraction of the smaller radius.
    energy_growth_limit : float
        A run stops when the kinetic plus elastic energy exceeds this multiple of the
        energy available (initial kinetic + elastic energy, the gravitational energy released
        since and the fluid work); 0 disables the check.
    parallel : bool, optional
        Use the multi-threaded kernels (Numba ``prange``, as many threads as
        ``numba.get_num_threads()``). None: when there are at least
        ``PARALLEL_THRESHOLD`` particles and more than one thread; below that a thread
        start-up per step costs more than it saves.
    spatial_sort : bool, optional
        Renumber the particles internally in the order of their contact-detection cells at
        every neighbour-list rebuild, so that particles close in space are close in memory
        (the cost per particle-step then stays flat as N grows). The user-facing particle
        ids (:attr:`particle_ids`, what :meth:`add_particles` returns) and the row order
        of :attr:`positions` and of the results (ascending ids) never change with it.
        None: when there are at least ``SORT_THRESHOLD`` particles (below that
        everything fits in the cache).
    """

    PARALLEL_THRESHOLD = 2000
    SORT_THRESHOLD = 4000

    def __init__(
        self,
        dim: int = 3,
        gravity: Sequence[float] | None = None,
        dt: float | None = None,
        *,
        domain: tuple[Sequence[float], Sequence[float]] | None = None,
        periodic: Sequence[bool] | None = None,
        skin: float | None = None,
        mass_damping: float = 0.0,
        local_damping: float = 0.0,
        dt_fraction: float = 0.2,
        allow_unstable: bool = False,
        fluid: Fluid | None = None,
        disk_thickness: float | None = None,
        overlap_limit: float = 0.25,
        energy_growth_limit: float = 1e3,
        parallel: bool | None = None,
        spatial_sort: bool | None = None,
    ):
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        self.dim = dim
        self._axes = [0, 2] if dim == 2 else [0, 1, 2]
        if gravity is None:
            gravity = (0.0, -9.81) if dim == 2 else (0.0, 0.0, -9.81)
        self._gravity = self._to3(gravity, "gravity")
        self._fpar = np.zeros(24)
        self._ipar = np.zeros(16, dtype=np.int64)
        self._fpar[1:4] = self._gravity
        if not (math.isfinite(mass_damping) and mass_damping >= 0):
            raise ValueError(f"mass_damping must be >= 0, got {mass_damping!r}")
        if not (0.0 <= local_damping < 1.0):
            raise ValueError(f"local_damping must be in [0, 1), got {local_damping!r}")
        if not (0.0 < dt_fraction <= 1.0):
            raise ValueError(f"dt_fraction must be in (0, 1], got {dt_fraction!r}")
        self._fpar[4] = mass_damping
        self._fpar[5] = local_damping
        self._fpar[15] = overlap_limit
        self._fpar[16] = energy_growth_limit
        self.dt_fraction = dt_fraction
        self.allow_unstable = bool(allow_unstable)
        self._user_dt = None
        if dt is not None:
            self.dt = dt
        self._skin = skin
        if skin is not None and not (skin > 0 and math.isfinite(skin)):
            raise ValueError(f"skin must be positive, got {skin!r}")
        per = [False] * dim if periodic is None else [bool(p) for p in periodic]
        if len(per) != dim:
            raise ValueError(f"periodic needs {dim} flags, got {periodic!r}")
        self._periodic = np.zeros(3, dtype=bool)
        self._periodic[self._axes] = per
        self._lo = np.zeros(3)
        self._hi = np.zeros(3)
        self._domain = domain is not None
        if domain is not None:
            lo = self._to3(domain[0], "domain lower corner")
            hi = self._to3(domain[1], "domain upper corner")
            if dim == 2:
                lo[1], hi[1] = -np.inf, np.inf
            if np.any(hi[self._axes] <= lo[self._axes]):
                raise ValueError("domain upper corner must exceed the lower corner")
            self._lo, self._hi = lo, hi
        elif any(per):
            raise ValueError("periodic axes need a domain")
        length = np.where(self._periodic, self._hi - self._lo, 1.0)
        self._fpar[7:10] = np.where(self._periodic, self._lo, 0.0)
        self._fpar[10:13] = length
        self._ipar[0:3] = self._periodic.astype(np.int64)
        self._ipar[3] = dim
        if fluid is not None and not isinstance(fluid, Fluid):
            raise TypeError("fluid must be a runout.dem.Fluid")
        self.fluid = fluid
        if fluid is not None:
            self._ipar[4] = 1
            self._fpar[13] = fluid.density
            self._fpar[14] = fluid.viscosity
        if disk_thickness is not None:
            if dim != 2:
                raise ValueError("disk_thickness is for 2-D simulations")
            if not (disk_thickness > 0 and math.isfinite(disk_thickness)):
                raise ValueError("disk_thickness must be positive")
        self.disk_thickness = disk_thickness
        self.parallel = parallel
        self.spatial_sort = spatial_sort

        self.time = 0.0
        self._nsteps = 0
        self._p = ParticleState()  # every per-particle array, in the internal order
        self._rank = np.zeros(0, dtype=np.int64)  # user row -> internal row
        self._next_id = 0  # ids are never reused
        self._removed_any = False
        # (box, nc, cell_start, cell_particles, rows, largest radius) of the last list build
        self._grid = None
        self._grid_ok = False  # every particle in it within half the skin of where it was binned
        self._last_grid = None
        self._nsorts = 0
        self._sorted = False  # user rows are not the internal rows
        self._renumbered = False  # ids are not the internal rows
        self._ptr = np.zeros(1, dtype=np.int64)
        self._nbr = np.zeros(0, dtype=np.int64)
        self._ht = np.zeros((0, 3))
        self._hr = np.zeros((0, 3))
        self._psh = np.zeros(0, dtype=np.int8)  # periodic image of each pair
        self._pst = np.zeros((0, 2))  # (overlap, normal force) of each pair
        self._materials: list[Material] = []
        self._walls: list[Wall] = []
        self._wall_mats: list[Material] = []
        self._wall_packs: list = []
        self._ebuf = np.zeros(E_FIELDS)
        self._e0: dict | None = None
        self._dt_last = 0.0  # the time step of the last step
        self._status = np.zeros(4, dtype=np.int64)
        self._records: list[dict] = []
        self._pack_walls()
        self._pack_materials()
        self._ipar[5] = 1

    # ------------------------------------------------------------------ helpers
    def _to3(self, v, name) -> np.ndarray:
        a = np.asarray(v, dtype=float).ravel()
        if a.shape != (self.dim,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be {self.dim} finite numbers, got {v!r}")
        out = np.zeros(3)
        out[self._axes] = a
        return out

    def _material_index(self, m: Material) -> int:
        if not isinstance(m, LinearSpringDashpot | HertzMindlin):
            raise TypeError(f"material must be LinearSpringDashpot or HertzMindlin, got {m!r}")
        for k, old in enumerate(self._materials):
            if old == m:
                return k
        if self._materials and self._materials[0].law != m.law:
            raise ValueError(
                "all particle materials of a simulation must use the same contact law "
                f"({type(self._materials[0]).__name__} already in use, got {type(m).__name__})"
            )
        self._materials.append(m)
        self._pack_materials()
        return len(self._materials) - 1

    def _pack_materials(self):
        nm = max(len(self._materials), 1)
        pp = np.zeros((nm, nm, NPARAM))
        for a, ma in enumerate(self._materials):
            for b, mb in enumerate(self._materials):
                pp[a, b] = pair_parameters(ma, mb)
        self._pp = pp
        self._pack_wall_params()

    def _pack_wall_params(self):
        nm = max(len(self._materials), 1)
        nw = len(self._walls)
        wpp = np.zeros((nm, nw, NPARAM))
        for a, ma in enumerate(self._materials):
            for w, mw in enumerate(self._wall_mats):
                wpp[a, w] = wall_parameters(mw, ma)
        if not self._materials:
            for w, mw in enumerate(self._wall_mats):
                wpp[0, w] = wall_parameters(mw, mw)
        self._wpp = wpp

    def _pack_walls(self):
        nw = len(self._walls)
        self._wtype = np.zeros(nw, dtype=np.int64)
        self._wip = np.zeros((nw, NIPAR), dtype=np.int64)
        self._wfp = np.zeros((nw, NFPAR))
        self._woff = np.zeros(nw, dtype=np.int64)
        self._wlen = np.zeros(nw, dtype=np.int64)
        self._wslot = np.zeros(nw, dtype=np.int64)
        self._wnslot = np.zeros(nw, dtype=np.int64)
        datas = []
        off = 0
        soff = 0
        for k, (wt, ip, fp, data, ns) in enumerate(self._wall_packs):
            self._wtype[k] = wt
            self._wip[k] = ip
            self._wfp[k] = fp
            self._woff[k] = off
            self._wlen[k] = data.size
            self._wslot[k] = soff
            self._wnslot[k] = ns
            datas.append(data)
            off += data.size
            soff += ns
        self._wdata = np.concatenate(datas) if datas else np.zeros(0)
        self._nslots = soff
        self._p.set_slots(soff)
        self._wimp = (
            np.zeros((nw, 3))
            if not hasattr(self, "_wimp")
            else np.vstack([self._wimp, np.zeros((nw - self._wimp.shape[0], 3))])
        )
        self._winst = np.zeros((nw, 3))
        # the largest |force| on every wall since wall_force_peaks() (column 0) and since the
        # last record (column 1) reset them
        old = getattr(self, "_wpeak", np.zeros((0, 2)))
        self._wpeak = np.vstack([old, np.zeros((nw - old.shape[0], 2))])
        self._wimp_last = self._wimp.copy()
        self._t_last_record = self.time if hasattr(self, "time") else 0.0

    # ------------------------------------------------------------------ building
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

    def add_wall(self, wall: Wall, material: Material) -> int:
        """Add a wall or obstacle with its contact material; returns its index.

        The force the particles exert on each wall is recorded (see :meth:`results`).
        """
        if not isinstance(wall, Wall):
            raise TypeError(f"wall must be a runout.dem wall, got {wall!r}")
        if not isinstance(material, LinearSpringDashpot | HertzMindlin):
            raise TypeError(
                f"material must be LinearSpringDashpot or HertzMindlin, got {material!r}"
            )
        pack = wall.pack(self.dim)
        self._walls.append(wall)
        self._wall_mats.append(material)
        self._wall_packs.append(pack)
        self._pack_walls()
        self._pack_wall_params()
        self._e0 = None
        return len(self._walls) - 1

    # ------------------------------------------------------------------ state
    @property
    def n_particles(self) -> int:
        """Number of particles."""
        return self._p.n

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
        self._p.take(np.flatnonzero(keep))
        if self._grid is not None:
            box, nc, cell_start, cell_particles, n_grid, _ = self._grid
            cp = np.where(cell_particles >= 0, cell_particles, 0)
            cp = np.where((cell_particles >= 0) & keep[cp], new_index[cp], -1)
            self._grid = (box, nc, cell_start, cp, int(keep[:n_grid].sum()), self._grid[5])
        self._removed_any = True
        self._sync_order()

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

    # ------------------------------------------------------------------ time step
    def critical_time_step(self) -> float:
        """The critical time step of the current particles, materials and walls (s).

        Linear contacts: ``2/ω (√(1 + ζ²) − ζ)`` with ``ω = √(k_n/m*)`` — the stability
        limit of the central-difference scheme for a damped oscillator, ``2 √(m*/k_n)``
        without damping — taken over the lightest effective mass of every contact type
        (``m₁m₂/(m₁ + m₂)`` of the two lightest particles that can touch, the lightest mass
        on walls and fixed particles), and the tangential mode ``ω_t = √(3.5 k_t/m*)``.
        Hertz contacts: the Rayleigh step ``π R √(ρ/G) / (0.1631 ν + 0.8766)`` of the
        smallest particle.
        A fluid adds the drag relaxation limit ``2 m / (3π μ_f d)``. In dense packings a
        particle with z contacts vibrates up to about √z faster, which the default
        ``dt_fraction`` allows for.
        """
        if self.n_particles == 0:
            raise ValueError("critical_time_step needs particles")
        mob = ~self._p.fixed
        if not mob.any():
            return math.inf
        best = math.inf
        law = self._materials[0].law
        if law == HertzMindlin.law:
            for k, m in enumerate(self._materials):
                sel = mob & (self._p.mat == k)
                if not sel.any():
                    continue
                r = self._p.rad[sel].min()
                rho = self._p.density[sel][np.argmin(self._p.rad[sel])]
                g = m.shear_modulus
                nu = m.poisson_ratio
                best = min(best, math.pi * r * math.sqrt(rho / g) / (0.1631 * nu + 0.8766))
        else:

            def lim(k, kt, zeta, meff):
                w = math.sqrt(k / meff)
                dt_n = 2.0 / w * (math.sqrt(1.0 + zeta * zeta) - zeta)
                dt_t = 2.0 / math.sqrt(3.5 * kt / meff) if kt > 0 else math.inf
                return min(dt_n, dt_t)

            def lightest(k, n_):
                sel = np.sort(self._p.mass[mob & (self._p.mat == k)])
                return sel[:n_]

            for a in range(len(self._materials)):
                la = lightest(a, 2)
                if la.size == 0:
                    continue
                for b in range(len(self._materials)):
                    lb = lightest(b, 2)
                    cands = []
                    if a == b and la.size >= 2:
                        cands.append(la[0] * la[1] / (la[0] + la[1]))
                    elif a != b and lb.size:
                        cands.append(la[0] * lb[0] / (la[0] + lb[0]))
                    if np.any(self._p.fixed & (self._p.mat == b)):
                        cands.append(la[0])
                    if cands:
                        p = self._pp[a, b]
                        best = min(best, lim(p[1], p[2], p[3], min(cands)))
                for w in range(len(self._walls)):
                    p = self._wpp[a, w]
                    if p[0] == HertzMindlin.law:
                        continue
                    best = min(best, lim(p[1], p[2], p[3], la[0]))
        if self.fluid is not None and self.fluid.viscosity > 0:
            tau = self._p.mass[mob] / (
                3.0 * math.pi * self.fluid.viscosity * 2.0 * self._p.rad[mob]
            )
            best = min(best, 2.0 * float(tau.min()))
        return best

    @property
    def dt(self) -> float:
        """The time step (s): the fixed one, or ``dt_fraction`` × the critical step."""
        if self._user_dt is not None:
            return self._user_dt
        if self.n_particles == 0:
            raise ValueError("the default time step needs particles")
        return self.dt_fraction * self.critical_time_step()

    @dt.setter
    def dt(self, value):
        if value is None:
            self._user_dt = None
            return
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"dt must be positive and finite, got {value!r}")
        self._user_dt = float(value)

    def _check_dt(self) -> float:
        crit = self.critical_time_step()
        if self._user_dt is None and not math.isfinite(crit):
            raise ValueError(
                "no contact, wall or fluid sets a time scale for the default time step: "
                "give dt explicitly"
            )
        dt = self.dt
        if self._user_dt is not None and dt > crit and not self.allow_unstable:
            raise ValueError(
                f"time step {dt:.6g} s is above the critical time step {crit:.6g} s "
                f"(ratio {dt / crit:.3g}); use a smaller dt, dt=None, or allow_unstable=True"
            )
        return dt

    # ------------------------------------------------------------------ running
    def _skin_value(self) -> float:
        if self._skin is not None:
            return self._skin
        return 0.2 * float(self._p.rad.max()) if self.n_particles else 0.0

    def _prepare(self):
        if self.n_particles == 0:
            raise ValueError("the simulation has no particles")
        skin = self._skin_value()
        if self._periodic.any():
            cut = 2.0 * float(self._p.rad.max()) + skin
            for a in np.flatnonzero(self._periodic):
                if self._hi[a] - self._lo[a] <= 2.0 * cut:
                    raise ValueError(
                        f"periodic box length along axis {'xyz'[a]} must exceed twice the "
                        f"cut-off {cut:.6g}"
                    )
        dt = self._check_dt()
        self._fpar[0] = dt
        import numba

        par = self.parallel
        if par is None:
            par = self.n_particles >= self.PARALLEL_THRESHOLD and numba.get_num_threads() > 1
        self._ipar[8] = int(bool(par))
        self._ipar[10] = numba.get_num_threads()
        srt = self.spatial_sort
        if srt is None:
            srt = self.n_particles >= self.SORT_THRESHOLD
        self._ipar[11] = int(bool(srt))
        self._fpar[6] = skin
        return dt

    def _energy_reference(self):
        """Energy at the first step, and the references of the blow-up check.

        Mid-run (after :meth:`add_wall`) the balance restarts at the next step: the
        reference keeps the cumulative parts booked so far, and that step books no work.
        """
        e = self._probe_energy()
        if self.n_steps > 0:
            cum = self._energy_dict(self._ebuf)
            for k in ENERGY_PARTS[5:]:
                e[k] = cum[k]
            e["total"] = _ledger_total(e)
            self._ipar[9] = 0
        self._p.fresh[:] = False  # in the reference
        self._e0 = e
        self._fpar[17] = (
            e["kinetic_translational"]
            + e["kinetic_rotational"]
            + e["elastic_normal"]
            + e["elastic_tangential"]
        )
        kin = 0.5 * float(np.sum(self._p.mass * (self._p.v**2).sum(1))) + 0.5 * float(
            np.sum(self._p.inertia * (self._p.w**2).sum(1))
        )
        self._fpar[17] = max(self._fpar[17], kin)
        self._fpar[18] = e["gravitational"]
        self._ebuf[E_EN] = e["elastic_normal"]
        self._ebuf[E_ET] = e["elastic_tangential"]
        self._diss0 = self._ebuf.copy()

    # ------------------------------------------------------------- open-system ledger
    # Particles enter and leave between steps. The kernel keeps every particle's share of
    # the energy sums of the last step (ParticleState.pe); the pair energies follow from the
    # overlaps and springs of the pair list. A removed particle takes its kinetic,
    # gravitational and wall-contact energy, the elastic energy of its pair contacts and its
    # share of the half-step works carried to the next step out of the ledger
    # (energy_removed). An added particle enters at its first force evaluation, like the
    # whole system does at the first step: its kinetic, gravitational and contact energy
    # then are energy_added, and its first half-step works (which belong to no interval)
    # are taken back out of that step's dissipation and works.
    def _ledger_running(self) -> bool:
        return self._e0 is not None and self.n_steps > 0

    def _pair_elastic(self, on: np.ndarray) -> tuple[float, float]:
        """Elastic normal and tangential (and rolling) energy of the pairs ``on`` (a mask
        over the pair list) in contact at the last force evaluation."""
        p = self._p
        k = np.flatnonzero(on & (self._pst[:, 0] > 0.0))
        if k.size == 0:
            return 0.0, 0.0
        ii = np.repeat(np.arange(p.n), np.diff(self._ptr))[k]
        jj = self._nbr[k]
        par = self._pp[p.mat[ii], p.mat[jj]]
        delta = self._pst[k, 0]
        rstar = p.rad[ii] * p.rad[jj] / (p.rad[ii] + p.rad[jj])
        linear = par[:, 0] == LAW_LINEAR
        sq = np.sqrt(rstar * delta)
        fn_el = np.where(linear, par[:, 1] * delta, 4.0 / 3.0 * par[:, 1] * sq * delta)
        kt = np.where(linear, par[:, 2], 8.0 * par[:, 2] * sq)
        en = par[:, 13] * fn_el * delta
        et = 0.5 * kt * (self._ht[k] ** 2).sum(1)
        kr = par[:, 7] * kt * rstar**2
        roll = (par[:, 6] > 0.0) & (kr > 0.0)
        et = et + np.where(roll, 0.5 * kr * (self._hr[k] ** 2).sum(1), 0.0)
        return float(en.sum()), float(et.sum())

    def _on_pairs(self, mask: np.ndarray) -> np.ndarray:
        """Pairs of the list with at least one particle in ``mask`` (internal rows)."""
        ii = np.repeat(np.arange(self._p.n), np.diff(self._ptr))
        return mask[ii] | mask[self._nbr]

    def _book_exits(self, rows: np.ndarray) -> None:
        """Book the energy the particles ``rows`` (internal) carry out (before compaction)."""
        if not self._ledger_running():
            return
        p = self._p
        gone = np.zeros(p.n, dtype=bool)
        gone[rows] = True
        gone &= ~p.fresh  # added since the last step: never booked in
        en, et = self._pair_elastic(self._on_pairs(gone))
        sh = p.pe[gone].sum(axis=0)
        eb = self._ebuf
        eb[E_KT] -= sh[PE_KT]
        eb[E_KR] -= sh[PE_KR]
        eb[E_PG] -= sh[PE_PG]
        eb[E_EN] -= sh[PE_EWN] + en
        eb[E_ET] -= sh[PE_EWT] + et
        for e_idx, pe_idx in ((E_AC, PE_AC), (E_AM, PE_AM), (E_AL, PE_AL), (E_AF, PE_AF)):
            eb[e_idx] -= sh[pe_idx]
        eb[E_AX] -= sh[PE_AX]
        eb[E_REMOVED] += sh[PE_KT] + sh[PE_KR] + sh[PE_PG] + sh[PE_EWN] + sh[PE_EWT] + en + et
        self._fpar[18] -= sh[PE_PG]  # the blow-up check's gravitational reference

    def _book_time_step_change(self, dt: float) -> None:
        """The time step changes (the default one, as particles come and go).

        The shadow kinetic energy changes by the trapezoid of every force over the step
        across the change, ``½ (F_n dt_old + F_{n+1} dt_new)·v_{n+½}``, but the
        gravitational energy by ``m g·v_{n+½} dt_old``: the difference,
        ``½ Σ (m − ρ_f V) g·v_{n+½} (dt_new − dt_old)``, is work the change does.
        """
        p = self._p
        sel = ~p.fixed & ~p.fresh
        mg = p.mass[sel] - (self.fluid.density * p.vol[sel] if self.fluid is not None else 0.0)
        gv = p.v[sel] @ self._gravity
        self._ebuf[E_WDT] += 0.5 * float(np.sum(mg * gv)) * (dt - self._dt_last)

    def _prime_entries(self) -> None:
        """Before the first step of added particles: their energy enters the blow-up
        check's references (the exact entry is booked after the step)."""
        p = self._p
        f = p.fresh & ~p.fixed
        mg = p.mass[f] - (self.fluid.density * p.vol[f] if self.fluid is not None else 0.0)
        self._fpar[17] += 0.5 * float(np.sum(p.mass[f] * (p.v[f] ** 2).sum(1)))
        self._fpar[17] += 0.5 * float(np.sum(p.inertia[f] * (p.w[f] ** 2).sum(1)))
        self._fpar[18] -= float(np.sum(mg * (p.x[f] @ self._gravity)))

    def _book_entries(self) -> None:
        """After the first step of the added particles: book what they brought in."""
        p = self._p
        f = p.fresh
        en, et = self._pair_elastic(self._on_pairs(f))
        sh = p.pe[f].sum(axis=0)
        eb = self._ebuf
        e_new = sh[PE_EWN] + sh[PE_EWT] + en + et  # elastic energy of their contacts
        eb[E_ADDED] += sh[PE_KT] + sh[PE_KR] + sh[PE_PG] + e_new
        # that step booked their first half-step contact work and counted the elastic
        # energy of their contacts as a change: both were brought in, not dissipated
        if eb[E_UD] + eb[E_UF] > 0.0:
            corr = sh[PE_BC] + e_new
            eb[E_DDASH] += corr * eb[E_UD]
            eb[E_DFRIC] += corr * eb[E_UF]
        eb[E_DMASS] += sh[PE_BM]
        eb[E_DLOCAL] += sh[PE_BL]
        eb[E_WFLUID] -= sh[PE_BF]
        eb[E_WEXT] -= sh[PE_BX]
        self._fpar[17] += e_new
        p.fresh[:] = False

    def _probe_energy(self) -> dict:
        """Energy at the current time from one trial step on a copy of the state."""
        ebuf = np.zeros(E_FIELDS)
        fpar = self._fpar.copy()
        fpar[16] = 0.0
        fpar[15] = np.inf
        ipar = self._ipar.copy()
        fpar[19] = self.time
        self._run_kernel(
            1,
            self._p.copy(),
            tuple(a.copy() for a in self._pairs()),
            fpar,
            ipar,
            ebuf,
            np.zeros_like(self._wimp),
            np.zeros_like(self._winst),
            np.zeros_like(self._wpeak),
            np.zeros(4, dtype=np.int64),
        )
        return self._energy_dict(ebuf, cumulative=False)

    def _pairs(self) -> tuple[np.ndarray, ...]:
        """The per-pair arrays of the half list (CSR), in the internal numbering."""
        return (self._ptr, self._nbr, self._psh, self._ht, self._hr, self._pst)

    def _run_kernel(self, nsteps, p, pairs, fpar, ipar, ebuf, wimp, winst, wpeak, status, offset=0):
        """:func:`engine.advance` for ``nsteps`` steps of the state ``p``.

        Applies the renumberings the kernel asks for (:meth:`ParticleState.permute`) and
        continues; returns the pair arrays. ``status[0]`` is non-zero after a blow-up.
        ``offset``: steps of the caller's chunk (which started at ``fpar[19]``) taken before.
        """
        start = int(ipar[7])
        renum = np.zeros(0, dtype=np.int64)  # new row of every row of the pair list
        built = int(ipar[6])  # lists built when renum was set
        ipar[13] = offset
        while True:
            out = engine.advance(
                nsteps - (int(ipar[13]) - offset),
                *p.kernel_arrays(),
                *pairs,
                self._pp,
                *self._wall_args(p),
                fpar,
                ipar,
                ebuf,
                wimp,
                winst,
                wpeak,
                p.wcount,
                p.wfn,
                p.bad,
                status,
                renum,
            )
            pairs = out[:6]
            if p is self._p and out[7][1].size:  # a list was built: keep its grid
                self._last_grid = (*out[7], p.n)
            if status[0] != RENUMBER:
                return pairs
            perm = out[6]
            new_of_old = np.empty(p.n, dtype=np.int64)
            new_of_old[perm] = np.arange(p.n)
            # composed with a renumbering that no list has used yet
            fresh = renum.size == 0 or int(ipar[6]) != built
            renum = new_of_old if fresh else new_of_old[renum]
            built = int(ipar[6])
            p.permute(perm)
            ipar[12] += 1
            ipar[13] = offset + int(ipar[7]) - start
            status[0] = 0

    def _wall_args(self, p: ParticleState):
        return (
            self._wtype,
            self._wip,
            self._wfp,
            self._wdata,
            self._woff,
            self._wlen,
            self._wslot,
            self._wnslot,
            self._wpp,
            # 2-D views: row i * n_slots + slot (no per-contact array objects in the kernel)
            p.wht.reshape(-1, 3),
            p.whr.reshape(-1, 3),
            p.whn.reshape(-1, 3),
            p.scratch,
        )

    def _energy_dict(self, ebuf, cumulative=True) -> dict:
        d = {name: float(ebuf[idx]) for name, idx in zip(ENERGY_PARTS, _EIDX, strict=True)}
        if not cumulative:
            for name in ENERGY_PARTS[5:]:
                d[name] = 0.0
        d["total"] = _ledger_total(d)
        d["dissipated_contacts_direct"] = float(ebuf[E_DEST]) if cumulative else 0.0
        d["time"] = float(ebuf[E_TIME])
        return d

    def _advance(self, nsteps: int):
        if nsteps <= 0:
            return
        dt = self._prepare()
        if self._e0 is None:
            self._energy_reference()
        elif self._ledger_running() and dt != self._dt_last:
            self._book_time_step_change(dt)
        self._dt_last = dt
        done = 0
        chunk = nsteps
        if self.fluid is not None and callable(self.fluid.velocity):
            chunk = int(self.fluid.update_interval)
        while done < nsteps:
            m = min(chunk, nsteps - done)
            if self.fluid is not None:
                u = self.fluid.velocity_at(self.positions, self.time, self.dim)
                self._p.ufl[np.ix_(self._rank, self._axes)] = u
                # the fluid can bring the particles up to its speed: energy it may supply
                self._fpar[20] = max(self._fpar[20], float(np.sum(self.masses * (u**2).sum(1))))
            self._fpar[19] = self.time
            first = 0
            if self._ledger_running() and self._p.fresh.any():
                # the first step of added particles on its own: their entry is booked
                self._prime_entries()
                self._kernel_chunk(1, 0, dt)
                self._book_entries()
                first = 1
            if m > first:
                self._kernel_chunk(m - first, first, dt)
            self._nsteps += m
            self.time += m * dt
            done += m

    def _kernel_chunk(self, m: int, offset: int, dt: float) -> None:
        """``m`` steps of the current chunk, ``offset`` of its steps taken already."""
        self._last_grid = None
        pairs = self._run_kernel(
            m,
            self._p,
            self._pairs(),
            self._fpar,
            self._ipar,
            self._ebuf,
            self._wimp,
            self._winst,
            self._wpeak,
            self._status,
            offset,
        )
        self._ptr, self._nbr, self._psh, self._ht, self._hr, self._pst = pairs
        if self._last_grid is not None:
            g = self._last_grid
            self._grid = (*g, float(self._p.rad[: g[4]].max()) if g[4] else 0.0)
        self._grid_ok = self._grid is not None and self._ipar[5] == 0
        if self._ipar[12] != self._nsorts:
            self._sync_order()
        if self._status[0] != 0:
            taken = int(self._status[1]) - self._nsteps
            self._nsteps = int(self._status[1])
            self.time += taken * dt
            self._raise_instability()

    def _raise_instability(self):
        code, step, iwho, iother = (int(s) for s in self._status)
        reason = _REASONS.get(code, "unknown")
        self.record()
        # internal rows -> particle ids
        who = int(self._p.order[iwho]) if iwho >= 0 else -1
        other = int(self._p.order[iother]) if iother >= 0 else -1
        where = f"particle {who}"
        if code == 2 and other >= 0:
            where += f" (overlap with particle {other})"
        if iwho >= 0:
            pos = self._p.x[iwho, self._axes]
            where += f" at {np.array2string(pos, precision=4)}"
        raise InstabilityError(
            f"DEM run became unstable at step {step} (t = {self.time:.6g} s, dt = "
            f"{self._fpar[0]:.4g} s, {self._fpar[0] / self.critical_time_step():.3g} × critical):"
            f" {reason} at {where}. The records up to this point are kept "
            "(Simulation.results()).",
            step=step,
            time=self.time,
            particle=who,
            other=other,
            reason=reason,
        )

    def step(self, n: int = 1) -> None:
        """Advance ``n`` time steps."""
        self._advance(int(n))

    def run(
        self, t_end: float, record_interval: float | None = None, *, progress: bool = False
    ) -> None:
        """Run until ``time >= t_end``, recording a snapshot every ``record_interval`` s.

        A snapshot is taken at the start (if none yet) and at the end. On a blow-up the run
        stops with :class:`~runout.dem.errors.InstabilityError`; the snapshots so far, plus
        one of the state at the blow-up, stay in :meth:`results`.
        """
        dt = self.dt
        if not self._records:
            self.record()
        total = max(math.ceil((t_end - self.time) / dt - 1e-9), 0)
        if record_interval is None:
            every = total
        else:
            every = max(round(record_interval / dt), 1)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="step")
        done = 0
        while done < total:
            m = min(every, total - done)
            self._advance(m)
            done += m
            self.record()
            if bar is not None:
                bar.update(m)
        if bar is not None:
            bar.close()

    # ------------------------------------------------------------------ energy
    def energy(self) -> dict:
        """Energy parts (J) at the last force evaluation (``"time"``), or now before any step.

        Keys: kinetic_translational, kinetic_rotational, gravitational (with buoyancy),
        elastic_normal, elastic_tangential (tangential and rolling springs),
        dissipated_dashpot, dissipated_friction, dissipated_mass_damping,
        dissipated_local_damping (cumulative since the start), fluid_work (work done by the
        fluid drag, cumulative), external_work (work done by :attr:`external_forces`,
        cumulative, trapezoidal like the contact work), energy_added and energy_removed
        (cumulative: the kinetic, gravitational and contact elastic energy of particles
        added after the first step, at their first force evaluation, and of removed
        particles, at the last force evaluation before their removal — their share of the
        elastic energy of contacts with others included), time_step_work (what changes of
        the default time step did: ``½ Σ (m − ρ_f V) g·v (dt_new − dt_old)``, the
        mismatch of the shadow kinetic and the gravitational energy across the change;
        zero at a fixed ``dt``), total (the stock and dissipated energies, minus the fluid
        and external work, the time-step work and the energy added, plus the energy
        removed: constant up to the integration error), time, and
        dissipated_contacts_direct.

        The contact dissipation is measured as the work the contact forces did on the
        particles (trapezoidal over each step, which with the kinetic energy
        ``½ m v_{n−½}·v_{n+½}`` is the leapfrog's exact work–energy identity) minus the change
        of the elastic energy, and split between dashpots and friction in proportion to the
        per-contact estimates; ``dissipated_contacts_direct`` is the sum of those per-contact
        estimates (from half-step velocities), an independent O(dt) check. A step is booked
        when a dissipative contact is active at either of its ends (the step in which a
        contact opens still holds the second half of its last work and the release of its
        elastic energy), so the balance of damped or frictional contacts closes to
        round-off at any time step; only elastic contacts (no dashpot, sticking) leave their
        integration error in :meth:`energy_balance`.
        """
        if self.n_steps == 0:
            self._prepare()
            return self._probe_energy()
        return self._energy_dict(self._ebuf)

    def energy_balance(self, relative: bool = False) -> float:
        """Residual of the energy balance: ``total(t) − total(0)``.

        ``total`` books the energy of particles that were added and removed (see
        :meth:`energy`), so the balance stays closed while particles come and go. Adding a
        wall after the first step restarts it (the step after the addition books no work).

        With ``relative``, divided by the largest of the initial total energy magnitude,
        kinetic + elastic energy, the energies dissipated or released since and the
        magnitude of the external work.
        """
        if self._e0 is None or self.n_steps == 0:
            return 0.0
        e = self.energy()
        res = e["total"] - self._e0["total"]
        if not relative:
            return res
        scale = max(
            abs(
                self._e0["kinetic_translational"]
                + self._e0["kinetic_rotational"]
                + self._e0["elastic_normal"]
                + self._e0["elastic_tangential"]
            ),
            abs(e["gravitational"] - self._e0["gravitational"]),
            sum(e[k] for k in ENERGY_PARTS[5:9]),
            abs(e["external_work"]),
            1e-300,
        )
        return res / scale

    # ------------------------------------------------------------------ contacts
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

    # ------------------------------------------------------------------ output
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
