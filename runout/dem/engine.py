"""The time-stepping kernel: contact forces, walls, fluid, integration and bookkeeping.

One call of :func:`advance` runs ``nsteps`` steps without returning to Python. A step is

1. rebuild the Verlet list if flagged (largest displacement since the last build above half
   the skin), carrying the contact histories over (:mod:`runout.dem.neighbours`). With
   spatial sorting on, the particles are first renumbered in the order of their cells, so
   that neighbours in space are neighbours in memory: :func:`advance` returns the cell
   order, the caller permutes all per-particle arrays in one place
   (:meth:`runout.dem.state.ParticleState.permute`: the state, the wall-contact histories
   and the ids in ``order`` alike) and calls again; the pair histories follow through the
   renumbering when the list is built;
2. :func:`pair_forces` — every listed pair once (parallel over chunks of rows ``i`` of the
   half list); a pair's force and torques are added to ``i`` and ``j`` in the buffer of the
   thread that computes it (``pbuf[thread]``, per-thread buffers: no two threads write the
   same memory; one buffer on the serial path);
3. :func:`particle_update` — parallel over particles: each one *gathers* its force from the
   per-thread buffers (and clears them), adds its wall and obstacle contacts, gravity,
   buoyancy, drag and the external forces, and integrates (below). With one thread the
   result does not depend on the chunking; with several the summation order of a
   particle's contacts may differ from run to run (round-off only);
4. serial bookkeeping of the per-chunk sums: wall forces, energy, blow-up checks.

The parts live in their own modules: the buffer layouts in :mod:`runout.dem._layout`, the
rebuild in :mod:`runout.dem._rebuild`, the pair forces in :mod:`runout.dem._pairs`, the
particle update of a chunk in :mod:`runout.dem._integrate` and the bookkeeping in
:mod:`runout.dem._reductions`; this module holds :func:`advance`, which runs them, and
:func:`particle_update`, the parallel driver of the particle update.

Integration (the seed's iv.12–iv.16, corrected)
-----------------------------------------------
The equation of motion with mass-proportional (Rayleigh) damping is
``m a + α m v = F + m g`` (and ``I ω̇ + α I ω = M``). Central differences put velocities at
half steps: ``v_n = (v_{n+½} + v_{n−½})/2`` (iv.13) and ``a_n = (v_{n+½} − v_{n−½})/dt``
— the seed's (iv.14) prints the difference the other way round, which is the wrong sign.
Substituting gives

    v_{n+½} = [v_{n−½} (1 − α dt/2) + (F_n/m + g) dt] / (1 + α dt/2),

which is the seed's (iv.15) (it follows from the corrected iv.14), and
``x_{n+1} = x_n + v_{n+½} dt`` (iv.16). Spheres need no orientation, so the seed's
small-angle Euler-angle update (iv.18) is not used at all.

Cundall's local non-viscous damping (optional) replaces each component of the total force
``F_a`` by ``F_a − α_l |F_a| sign(v_a)``.

Energy at ``t_n``: translational and rotational kinetic energy ``½ m v_{n−½}·v_{n+½}``
(the leapfrog's conserved "shadow" kinetic energy — exact for a linear spring), gravity
``−(m − ρ_f V) g·x_n`` on unwrapped positions, elastic energy of the normal and tangential
(and rolling) springs, and the cumulative work of dashpots, friction sliding, mass and
local damping, the fluid drag and the external forces.

The work of a force over ``[t_{n−1}, t_n]`` is the trapezoid
``½ (F_{n−1} + F_n)·v_{n−½} dt``. Its two halves are summed over the particles when they
are known: ``½ F_n·v_{n−½} dt`` before the velocity update of step n, and
``½ F_n·v_{n+½} dt`` after it (carried in ``ebuf`` to the next step, where
``v_{n+½}`` is the ``v_{n'−½}`` of step ``n' = n + 1``), so that no force of the previous
step is stored per particle.

The contact dissipation of the interval, ``−W_c − ΔE_el``, is booked when a dissipative
contact is active at either end of it: in the step where the last such contact opened, the
carried half ``½ F_{n−1}·v_{n−½} dt`` of its dashpot force and the release of its elastic
energy are still to be booked (leaving them out cost a first-order, ``2 ζ ω dt`` relative,
loss per impact).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from runout.dem._integrate import _update_rows
from runout.dem._layout import (
    CHUNK,
    E_FIELDS,
    F_ELIM,
    NBUF,
    NRP,
    NRU,
    OK,
    P_WORST,
    R_BAD,
    R_FAR,
    RENUMBER,
    SCHUNK,
)
from runout.dem._pairs import _pair_rows, pair_forces
from runout.dem._rebuild import _rebuild
from runout.dem._reductions import (
    _image_energy,
    _inverse_masses,
    blow_up,
    book_step,
    chunk_sums,
    contact_checks,
    energy_growth,
)

__all__ = ["E_FIELDS", "advance", "pair_forces", "particle_update"]


@njit(cache=True, parallel=True, error_model="numpy")
def particle_update(state, pbuf, walls, fpar, ipar, wcount, wfn, bad, red, wred, store):
    """Gather, walls, body forces, damping and integration of every particle (parallel).

    Chunk ``c``'s sums in ``red[c]``: kinetic (shadow) translational and rotational
    energy, gravitational energy, kinetic energy at the new half step, elastic normal and
    tangential energy, dashpot and friction work of the wall contacts, the first and second
    halves of the trapezoidal works of the contact, mass-damping, local-damping and fluid
    forces, the gravitational energy at the new positions, and the counts of particles
    beyond half the skin and in a bad state (``R_*`` indices). ``wred[c, wall]``: the force
    of the wall on the chunk's particles. ``state``, ``walls``: the particle and the wall
    arrays (:func:`advance`).
    """
    n = state[0].shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        i0 = np.int64(c) * CHUNK
        i1 = min(np.int64(n), i0 + CHUNK)
        _update_rows(
            i0, i1, state, pbuf, walls, fpar, ipar, wcount, wfn, bad, red[c], wred[c], store
        )


@njit(cache=True, error_model="numpy")
def advance(
    nsteps, state, pairs, pp, walls, fpar, ipar, ebuf, wimp, winst, wpeak, wcount, wfn, bad,
    status, renum,
):  # fmt: skip
    """Run ``nsteps`` steps (see the module docstring).

    ``ipar``: 0–2 periodic flags, 3 dim, 4 fluid on, 5 rebuild flag (in/out),
    6 rebuild count (out), 7 step count (out), 8 use the parallel kernels,
    9 ``ebuf`` holds the second halves of the last step's works, 10 number of threads
    (per-thread force buffers), 11 renumber the particles in cell order at rebuilds,
    12 renumbering count (kept by the caller), 13 steps of the caller's chunk already
    taken before this call (the time stamp of the energies is ``fpar[19] + (ipar[13] +
    it) dt``), 14 add the external forces ``fext``.
    ``fpar``: 0 dt, 1–3 gravity, 4 mass damping
    α, 5 local damping, 6 skin, 7–9 box origin, 10–12 box lengths, 13 fluid density,
    14 fluid viscosity, 15 overlap limit (fraction of the radius), 16 energy growth limit,
    17 reference energy, 18 reference gravitational energy, 19 start time, 20 kinetic
    energy of the particles moving with the fluid, 21 contact energy limit (``F_ELIM``;
    0: no stop), 22–23 the largest ``W/E_ref`` of an opened contact and ``(dt/dt_c)²`` of an
    active one so far (in/out), 24–28 the details of a contact check's stop (work,
    reference energy, steps of the contact, ``(dt/dt_c)²``, wall index or −1;
    :func:`runout.dem._reductions.contact_checks`).
    ``state``: the particle arrays as one tuple, in the order of
    :data:`runout.dem.state.KERNEL_FIELDS`: ``(x, v, w, rad, mass, inertia, vol, density,
    fixed, mat, image, xb, ufl, fext, pe, order)``
    (:meth:`runout.dem.state.ParticleState.kernel_arrays`); ``order[i]`` is the particle id
    of row ``i``. ``pairs``: the half Verlet list and its
    per-pair arrays, ``(ptr, nbr, psh, ht, hr, pst, pau)`` (CSR rows, neighbours, periodic
    image codes, tangential springs, rolling angles, overlap and normal force, and the
    energy audit of the contact: ``PS_*``, ``PA_*`` columns of :mod:`runout.dem._layout`).
    ``renum``: the
    new row of every old row when the caller renumbered the particles since the last list
    was built (empty: none).

    ``walls``: the walls and their contacts as one tuple ``(wtype, wip, wfp, wdata, woff,
    wlen, wslot, wnslot, wpp, wht, whr, whn, wha, scratch)`` — per wall its type, integer and
    float parameters, its data ``wdata[woff:woff + wlen]``, its first history slot and
    number of slots; ``wpp[material, wall]`` the contact parameters; per particle the
    wall-contact histories (2-D, row ``i * n_slots + slot``: tangential spring, rolling
    angle, normal) and the contacts of one step
    (:meth:`runout.dem.simulation.Simulation._wall_args`).

    ``wimp``, ``winst``: impulse (cumulative) and force of the particles on every wall at
    the last step; ``wpeak[wall, c]``: the largest force magnitude on the wall since
    column ``c`` was last reset by the caller.

    On a blow-up ``status`` gets ``(code, step, particle, other particle)`` and the run
    stops after that step. When spatial sorting finds the particles out of cell order at a
    rebuild, the call returns before that step with ``status[0] = RENUMBER`` and the cell
    order ``perm``: the caller permutes every per-particle array
    (:class:`runout.dem.state.ParticleState`) and calls again for the remaining steps with
    ``renum``. Returns the (possibly rebuilt) ``pairs``, the requested renumbering and the
    cell grid of the last list built in the call,
    ``(pairs, perm, (box, nc, cell_start, cell_particles))`` (``perm`` empty when none; the
    grid's arrays empty when no list was built).
    """
    # the arrays of state (in the order of KERNEL_FIELDS) used here
    x, v, rad, mass, inertia, vol = state[0], state[1], state[3], state[4], state[5], state[6]
    fixed, image = state[8], state[10]
    n = x.shape[0]
    nw = walls[0].shape[0]
    periodic = np.zeros(3, dtype=np.bool_)
    for a in range(3):
        periodic[a] = ipar[a] != 0
    lo = fpar[7:10].copy()
    length = fpar[10:13].copy()
    dt = fpar[0]
    skin = fpar[6]
    olim = fpar[15]
    elim = fpar[F_ELIM]
    status[0] = OK
    noperm = np.zeros(0, dtype=np.int64)
    # the cell grid of the last list built in this call (empty: none built)
    grid = (np.zeros((0, 3)), np.zeros(0, dtype=np.int64), noperm, noperm)
    par = ipar[8] != 0
    sort = ipar[11] != 0
    # per-thread force buffers (force, torque, contact count, Σ|F_n|), cleared by the gather
    pbuf = np.zeros((max(ipar[10], 1) if par else 1, n, NBUF))
    # periodic image shifts of the pairs (codes of scan_pairs)
    shtab = np.zeros((27, 3))
    for c in range(27):
        k = (c // 9 - 1, (c // 3) % 3 - 1, c % 3 - 1)
        for a in range(3):
            if periodic[a]:
                shtab[c, a] = -k[a] * length[a]
    nch = (n + CHUNK - 1) // CHUNK if par else (n + SCHUNK - 1) // SCHUNK
    redp = np.zeros((nch, NRP))
    redu = np.zeros((nch, NRU))
    wred = np.zeros((nch, nw, 3))
    tot = np.zeros(NRU)
    im = np.empty(n)
    ia = np.empty(n)
    _inverse_masses(mass, inertia, rad, fixed, im, ia)
    pg_img = _image_energy(mass, vol, fixed, image, fpar, ipar)
    for i in range(n):
        bad[i] = 0
    # flags read from an array: plain bool values (a literal True/False would make Numba
    # compile the kernels a second time for the literal type)
    flags = np.zeros(1, dtype=np.bool_)
    for a in range(pp.shape[0]):
        for b in range(pp.shape[1]):
            if pp[a, b, 6] > 0.0:
                flags[0] = True
    rolling = flags[0]
    # the energy audits of pairs closed at a rebuild of the step (P_* columns)
    rb = np.zeros(NRP)
    for it in range(nsteps):
        store = it == nsteps - 1  # per-particle energy shares at the last step
        rb[:] = 0.0
        rb[P_WORST] = -np.inf
        if ipar[5] != 0:
            npairs, perm, ngrid = _rebuild(
                state, pairs, renum, lo, length, periodic, skin, sort, par, elim, rb
            )
            if perm.shape[0] > 0:
                # renumbering needed: the caller permutes the particles and calls again
                status[0] = RENUMBER
                status[1] = ipar[7]
                status[2] = -1
                status[3] = -1
                return pairs, perm, grid
            pairs = npairs
            grid = ngrid
            renum = noperm  # used up: later lists start from this one
            pg_img = _image_energy(mass, vol, fixed, image, fpar, ipar)
            ipar[5] = 0
            ipar[6] += 1
        if par:
            pair_forces(state, im, ia, pairs, shtab, pbuf, pp, dt, olim, elim, rolling, redp)
            particle_update(state, pbuf, walls, fpar, ipar, wcount, wfn, bad, redu, wred, store)
        elif n > 0:
            # serial: rows of the half list and particle updates fused chunk by chunk —
            # particle i's force is complete once rows <= i are done (later rows only hold
            # pairs of higher particles), and it is not read again in this step, so it is
            # integrated while its data are still in the cache
            for ch in range(nch):
                c0 = np.int64(ch) * SCHUNK
                c1 = min(np.int64(n), c0 + SCHUNK)
                _pair_rows(
                    c0, c1, state, im, ia, pairs, shtab, pbuf[0], pp, dt, olim, elim, rolling,
                    redp[ch],
                )  # fmt: skip
                _update_rows(
                    c0,
                    c1,
                    state,
                    pbuf,
                    walls,
                    fpar,
                    ipar,
                    wcount,
                    wfn,
                    bad,
                    redu[ch],
                    wred[ch],
                    store,
                )
        e_n, e_t, d_dash, d_fric, nover = chunk_sums(redp, redu, wred, tot, winst, wimp, wpeak, dt)
        book_step(ebuf, tot, e_n, e_t, d_dash, d_fric, pg_img, fpar, ipar, it, dt)
        # blow-up checks
        if tot[R_BAD] > 0 or nover > 0:
            blow_up(bad, pairs[0], pairs[1], pairs[5], rad, nover, ipar, status)
            return pairs, noperm, grid
        if contact_checks(redp, redu, rb, fpar, ipar, status):
            return pairs, noperm, grid
        if energy_growth(ebuf, tot, pg_img, fpar, mass, v, ipar, status):
            return pairs, noperm, grid
        if tot[R_FAR] > 0:
            ipar[5] = 1
        ipar[9] = 1
    return pairs, noperm, grid
