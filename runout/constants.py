"""Physical constants shared by all parts of runout (SI units)."""

GRAVITY: float = 9.81
"""Gravitational acceleration used throughout runout (m/s²)."""


class SolverDefaults:
    """Defaults of the depth-averaged solver's settings, in one place.

    :class:`runout.depthavg.DepthAveragedFlow`'s keywords, the scene's ``[run]``
    table (:class:`runout.scene.schema.RunConfig`) and its parser all take their
    defaults from :data:`SOLVER_DEFAULTS` (this module is light: no solver import).
    """

    __slots__ = ()
    cfl: float = 0.4
    order: int = 1
    wet_threshold: float = 1e-4
    arrival_threshold: float = 0.01
    entrainment_coefficient: float = 0.0
    rest_speed: float = 1e-3
    stop_energy_fraction: float = 0.0
    curvature: bool = True
    seal_deposits: bool = True
    limiter_theta: float = 1.5


SOLVER_DEFAULTS = SolverDefaults()
"""The defaults of the depth-averaged solver (see :class:`SolverDefaults`)."""
