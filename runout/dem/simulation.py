"""The user-facing :class:`Simulation`: construction and runs.

The parts of the class live in their own modules: the particle lifecycle (adding and
removing particles, ids) in :mod:`runout.dem._lifecycle`, the state in id order and the wall
forces in :mod:`runout.dem._state_views`, materials and walls in :mod:`runout.dem._packing`,
the time step in :mod:`runout.dem._timestep`, the energy ledger in
:mod:`runout.dem._energy_ledger` and contact queries and records in
:mod:`runout.dem._records`. This module builds the simulation and runs the kernel
(:func:`runout.dem.engine.advance`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from runout.dem import engine
from runout.dem._critical import HERTZ_STEPS_PER_CONTACT, hertz_resolution_limit
from runout.dem._energy_ledger import EnergyLedger
from runout.dem._layout import (
    CONTACT_ENERGY,
    CONTACT_STEP,
    E_FIELDS,
    F_DEREF,
    F_DQ,
    F_DSTEPS,
    F_DW,
    F_DWALL,
    F_ELIM,
    F_QMAX,
    F_WORST,
    NFPAR,
    NPA,
    NPS,
    NWA,
    RENUMBER,
)
from runout.dem._lifecycle import ParticleLifecycle, RemovedParticles
from runout.dem._packing import Packing
from runout.dem._records import Records
from runout.dem._state_views import StateViews
from runout.dem._timestep import TimeStep
from runout.dem.errors import InstabilityError
from runout.dem.fluid import Fluid
from runout.dem.materials import LAW_HERTZ, Material
from runout.dem.state import ParticleState
from runout.dem.walls import Wall

__all__ = ["RemovedParticles", "Simulation"]

_REASONS = {
    1: "non-finite state",
    2: "overlap",
    3: "energy growth",
    CONTACT_STEP: "contact past its critical step",
    CONTACT_ENERGY: "contact created energy",
}


class Simulation(ParticleLifecycle, StateViews, Packing, TimeStep, EnergyLedger, Records):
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
    contact_energy_limit : float
        Per-contact energy audit: every contact (pair or wall) sums the work its normal
        force does on the particles, ``W = Σ ½ (F_{n−1} + F_n)(δ_{n−1} − δ_n)`` over its
        life (for the leapfrog and a head-on contact, its exact share of the change of the
        half-step kinetic energy: ``(e² − 1) ½ m* v²`` for a binary impact). A passive
        spring–dashpot or Hertz contact does no positive net work; when a contact opens
        with ``W`` above this fraction of its reference energy ``E_ref`` (the largest of
        the normal relative kinetic energy ``½ m* v_n²`` at its onset, the largest elastic
        energy it stored and half the outgoing ``½ m* v_n²`` at its opening), the run
        stops with
        :class:`~runout.dem.errors.InstabilityError` (reason ``"contact created
        energy"``). 0 disables the stop. The default 0.5: for an elastic linear contact the
        leapfrog conserves ``K (1 − (ω dt)² φ (1 − φ))`` inside the contact (``φ`` the
        fraction of a step between the contact's start or end and the next step), so a
        contact gains at most ``(ω dt)²/4 / (1 − (ω dt)²/4)`` of the incoming energy:
        0.042 at ``ω dt = 0.4`` (the default ``dt_fraction`` 0.2 on the stiffest, lightest
        contact; ``2 (ω dt)² = 0.32`` is a looser bound); measured over onset phases and
        ζ = 0 … 0.9 on a wall impact: at most 0.025 at 0.2 × critical, 0.05 at 0.7 ×, and
        0.17–1.24 at 0.9 × critical (where the ζ = 0.2 impact rebounds with e = 1.77).
        The largest ratio so far is :attr:`contact_energy_ratio`. (The last term of
        ``E_ref`` is for a contact kicked open within one step by another contact, as in
        dense flows: it releases its spring over the whole, larger, separation of that
        step, an exit error ``½ F_n |δ_{n+1}|`` small beside the motion it was kicked with
        but not beside the little energy it stored — measured 0.65–1.02 × the latter in
        the 2-D chute and the coupled runs of ``tests/coupling``. Halved, it never
        weakens the check of a binary impact: it exceeds ``E_in`` only when
        ``K_out > 2 E_in``, i.e. ``W > E_in``, and then ``W > ¼ K_out``.)

        Independently of it, every active contact is checked against its own critical
        step (its linearised oscillator: ``2/ω (√(1 + ζ²) − ζ)`` with the contact's
        effective mass and, for a Hertz contact, the tangent stiffness
        ``2 E* √(R* δ)`` at its overlap, :mod:`runout.dem._critical`): a contact past it
        stops the run (reason ``"contact past its critical step"``). For the stability
        limit this matters only with ``allow_unstable`` (a fixed ``dt`` above
        :meth:`critical_time_step`, which is taken over the lightest particles): such a
        run stops when a contact that forms is past its limit, and runs when the light
        particles never touch. The largest ``dt/dt_c`` so far is
        :attr:`contact_step_ratio`.
    hertz_steps_per_contact : float
        Hertz contacts are also held to a resolution limit, reached within the stability
        limit and with the default ``dt_fraction`` too when impacts are fast or grains
        soft: a Hertz contact whose ``ω dt`` (``ω² = 2 E* √(R* δ)/m*`` at its overlap)
        exceeds ``4.030 / hertz_steps_per_contact`` stops the run (reason ``"contact past
        its critical step"``; ``4.030 = ω_max t_c`` of an elastic impact at any speed, so
        this is the fewest steps an elastic impact of that contact may take, the
        ``fraction_h`` of LIGGGHTS's ``check/timestep/gran`` inverted). Below it the
        leapfrog's rebound energy error ``e² − e_exact²`` stays under 0.02 of the impact's
        energy at restitution 0.1 … 1 (at 5–11 steps per contact it reached +0.02 … +0.20
        unnoticed; :mod:`runout.dem._critical`). With the default ``dt = 0.2 ×`` the
        Rayleigh step it binds on a rigid wall at impact speeds of 1.3–1.4 % of the shear
        wave speed ``√(G/ρ)`` (37 m/s for glass, 0.5 m/s for grains softened to
        E = 10 MPa), between two equal grains at twice that: lower ``dt_fraction`` (the
        message gives an upper bound) or, to accept the error, lower this. 0: the
        stability limit only.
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
        contact_energy_limit: float = 0.5,
        hertz_steps_per_contact: float = HERTZ_STEPS_PER_CONTACT,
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
        self._fpar = np.zeros(NFPAR)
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
        self.contact_energy_limit = contact_energy_limit
        self._hertz_steps = self._checked_hertz_steps(hertz_steps_per_contact)
        self._fpar[F_WORST] = -math.inf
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
        self._pst = np.zeros((0, NPS))  # overlap and normal force of each pair (PS_*)
        self._pau = np.zeros((0, NPA))  # energy audit of each pair (PA_*)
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

    def _pairs(self) -> tuple[np.ndarray, ...]:
        """The per-pair arrays of the half list (CSR), in the internal numbering."""
        return (self._ptr, self._nbr, self._psh, self._ht, self._hr, self._pst, self._pau)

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
                p.kernel_arrays(),
                pairs,
                self._pp,
                self._wall_args(p),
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
            pairs = out[0]
            if p is self._p and out[2][1].size:  # a list was built: keep its grid
                self._last_grid = (*out[2], p.n)
            if status[0] != RENUMBER:
                return pairs
            perm = out[1]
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

    def _wall_args(self, p: ParticleState) -> tuple[np.ndarray, ...]:
        """The ``walls`` tuple of :func:`engine.advance` for the state ``p``."""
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
            p.wha.reshape(-1, NWA),
            p.scratch,
        )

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
        self._ptr, self._nbr, self._psh, self._ht, self._hr, self._pst, self._pau = pairs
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
        details = {}
        if code in (CONTACT_STEP, CONTACT_ENERGY):
            wall = int(self._fpar[F_DWALL]) if other < 0 else -1
            details["wall"] = wall
            where = f"the contact of particle {who} with " + (
                f"particle {other}" if other >= 0 else f"wall {wall}"
            )
        if iwho >= 0:
            pos = self._p.x[iwho, self._axes]
            where += f" at {np.array2string(pos, precision=4)}"
        if code == CONTACT_STEP:
            ratio = math.sqrt(self._fpar[F_DQ])
            details["step_ratio"] = ratio
            where += (
                f": dt is {ratio:.4g} × this contact's own critical step (its linearised "
                "oscillator, the effective mass of the pair and, for Hertz, the stiffness at "
                "its overlap"
            )
            if self._materials and self._materials[0].law == LAW_HERTZ and self._hertz_steps:
                where += (
                    ", or the resolution limit of hertz_steps_per_contact = "
                    f"{self._hertz_steps:g} if smaller: ω dt ≤ "
                    f"{hertz_resolution_limit(self._hertz_steps):.3g}); dt must come "
                    f"below {self._fpar[0] / ratio:.4g} s (dt_fraction "
                    f"{self._fpar[0] / ratio / self.critical_time_step():.3g}) and lower "
                    "still if the overlap, and with it the stiffness, was still growing "
                    "(the check stops at the first step past the limit)"
                )
            else:
                where += ")"
        elif code == CONTACT_ENERGY:
            w, eref, nst = self._fpar[F_DW], self._fpar[F_DEREF], int(self._fpar[F_DSTEPS])
            details.update(energy_created=w, reference_energy=eref, contact_steps=nst)
            where += (
                f": its normal force did {w:.4g} J of work over the contact's {nst} steps, "
                f"{w / eref:.3g} × its reference energy E_ref = {eref:.4g} J (limit "
                f"contact_energy_limit = {self._fpar[F_ELIM]:g}): the contact is resolved in "
                "too few steps"
            )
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
            details=details,
        )

    @property
    def contact_energy_limit(self) -> float:
        """The per-contact energy audit's limit (the keyword of the same name; 0: off)."""
        return float(self._fpar[F_ELIM])

    @contact_energy_limit.setter
    def contact_energy_limit(self, value: float) -> None:
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"contact_energy_limit must be >= 0, got {value!r}")
        self._fpar[F_ELIM] = float(value)

    @staticmethod
    def _checked_hertz_steps(value: float) -> float:
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ValueError(f"hertz_steps_per_contact must be >= 0, got {value!r}")
        return float(value)

    @property
    def hertz_steps_per_contact(self) -> float:
        """The Hertz contacts' resolution limit (the keyword of the same name; 0: off)."""
        return self._hertz_steps

    @hertz_steps_per_contact.setter
    def hertz_steps_per_contact(self, value: float) -> None:
        self._hertz_steps = self._checked_hertz_steps(value)
        self._pack_materials()

    @property
    def contact_energy_ratio(self) -> float:
        """The largest ``W/E_ref`` of a contact that has opened so far (``−inf``: none).

        ``W``: the work of the contact's normal force on the particles over its life,
        ``E_ref``: its reference energy (see ``contact_energy_limit``). Negative for a
        dissipative contact (``e² − 1`` for a binary impact), up to round-off 0 for an
        elastic one resolved in many steps.
        """
        return float(self._fpar[F_WORST])

    @property
    def contact_step_ratio(self) -> float:
        """The largest ``dt/dt_c`` of an active contact so far (0: none), ``dt_c`` the
        contact's own critical step (see ``contact_energy_limit``; for a Hertz contact the
        resolution limit of ``hertz_steps_per_contact`` where it is smaller)."""
        return math.sqrt(float(self._fpar[F_QMAX]))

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
