"""Exceptions of the DEM module."""

from __future__ import annotations

__all__ = ["InstabilityError"]


class InstabilityError(RuntimeError):
    """A run went unstable and was stopped.

    Attributes
    ----------
    step : int
        Step count (since the start of the simulation) at which it was detected.
    time : float
        Simulation time at that step (s).
    particle : int
        The particle named in the message (the first non-finite one, the one in the deepest
        overlap, or the fastest one for energy growth).
    other : int
        The other particle of the deepest overlap or of the contact (−1 if none or a
        wall).
    reason : str
        ``"non-finite state"``, ``"overlap"``, ``"energy growth"`` (the global check:
        kinetic plus elastic energy above ``energy_growth_limit`` × the energy available),
        ``"contact past its critical step"`` (an active contact whose own linearised
        oscillator is integrated past its stability limit) or ``"contact created energy"``
        (a contact that opened having done more positive work than
        ``contact_energy_limit`` × its reference energy); see
        :class:`~runout.dem.simulation.Simulation`.
    details : dict
        For the two contact checks: ``wall`` (the wall's index, −1 for a pair),
        ``step_ratio`` (dt over the contact's critical step), or ``energy_created`` (J),
        ``reference_energy`` (J) and ``contact_steps``.
    """

    def __init__(
        self,
        message: str,
        *,
        step: int,
        time: float,
        particle: int,
        other: int,
        reason: str,
        details: dict | None = None,
    ):
        super().__init__(message)
        self.details = {} if details is None else dict(details)
        self.step = step
        self.time = time
        self.particle = particle
        self.other = other
        self.reason = reason
