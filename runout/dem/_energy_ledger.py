"""The energy ledger of :class:`~runout.dem.simulation.Simulation`: the energy parts, the
balance and the open-system parts (energy added and removed with particles, the work of a
change of the time step).

The kernel books the energy of every step in ``ebuf`` (:mod:`runout.dem._layout`); here
are the reference at the first step, the energy of particles entering and leaving between
steps, and the user-facing :meth:`energy` and :meth:`energy_balance`.
"""

from __future__ import annotations

import numpy as np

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
)
from runout.dem.materials import LAW_LINEAR

__all__ = ["EnergyLedger"]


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


class EnergyLedger:
    """Energy parts, the balance and the open-system ledger.

    A part of :class:`~runout.dem.simulation.Simulation` (a mixin).
    """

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

    def _energy_dict(self, ebuf, cumulative=True) -> dict:
        d = {name: float(ebuf[idx]) for name, idx in zip(ENERGY_PARTS, _EIDX, strict=True)}
        if not cumulative:
            for name in ENERGY_PARTS[5:]:
                d[name] = 0.0
        d["total"] = _ledger_total(d)
        d["dissipated_contacts_direct"] = float(ebuf[E_DEST]) if cumulative else 0.0
        d["time"] = float(ebuf[E_TIME])
        return d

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
