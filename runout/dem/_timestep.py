"""The time step of :class:`~runout.dem.simulation.Simulation`: the critical step of the
particles, materials, walls and fluid, the default or fixed step and its check.
"""

from __future__ import annotations

import math

import numpy as np

from runout.dem._critical import linear_critical_step
from runout.dem.materials import HertzMindlin

__all__ = ["TimeStep"]


class TimeStep:
    """The critical, default and fixed time step.

    A part of :class:`~runout.dem.simulation.Simulation` (a mixin).
    """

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
        # it depends on the particles (ids are never reused: added ones raise _next_id,
        # removed ones lower the count), the materials and walls (only ever appended) and
        # the fluid (frozen): cached, as it is checked at every step() call
        key = (self._next_id, self.n_particles, len(self._materials), len(self._walls), self.fluid)
        cached = getattr(self, "_critical_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        best = self._critical_time_step()
        self._critical_cache = (key, best)
        return best

    def _critical_time_step(self) -> float:
        """:meth:`critical_time_step`, computed."""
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
                        best = min(best, linear_critical_step(p[1], p[2], p[3], min(cands)))
                for w in range(len(self._walls)):
                    p = self._wpp[a, w]
                    if p[0] == HertzMindlin.law:
                        continue
                    best = min(best, linear_critical_step(p[1], p[2], p[3], la[0]))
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
