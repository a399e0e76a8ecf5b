"""The interface a flow model offers the scene runner and the result writer.

:class:`runout.depthavg.DepthAveragedFlow` implements it, and so must any model the
runner drives (the coupled continuum–DEM model included): the runner builds the model,
adds the inflows, calls :meth:`FlowModel.run_until` with a callback at every snapshot,
and the writer reads the grid fields (:data:`runout.fields.PEAK_FIELDS`, the thickness
and velocities) and the volumes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

from runout.fields import PEAK_FIELDS

__all__ = ["PEAK_FIELDS", "FlowModel", "check_run_until", "next_output_time"]


def check_run_until(now: float, t_end: float, output_interval: float | None) -> None:
    """Refuse ``run_until`` arguments a flow model cannot run: an end time before ``now``
    or not finite, an output interval that is not a positive finite time."""
    if not (math.isfinite(t_end) and t_end >= now):
        raise ValueError(f"t_end must be a finite time >= the current time {now}, got {t_end!r}")
    if output_interval is not None and not (
        output_interval > 0.0 and math.isfinite(output_interval)
    ):
        raise ValueError(f"output_interval must be a positive time in s, got {output_interval!r}")


def next_output_time(now: float, t_end: float, output_interval: float | None) -> float:
    """The next output time ``k · output_interval`` after ``now`` (``t_end`` at the most)."""
    if output_interval is None:
        return t_end
    k = math.floor(now / output_interval + 1e-9) + 1
    return min(t_end, k * output_interval)


@runtime_checkable
class FlowModel(Protocol):
    """What the runner and the result writer rely on.

    Attributes
    ----------
    grid : landlab.RasterModelGrid
        The grid whose at-node fields hold the state and :data:`PEAK_FIELDS`.
    time : float
        Simulated time (s).
    steps : int
        Time steps taken.
    """

    @property
    def grid(self) -> Any: ...

    @property
    def time(self) -> float: ...

    @property
    def steps(self) -> int: ...

    def run_until(
        self,
        t_end: float,
        output_interval: float | None = None,
        callback: Callable[[Any], object] | None = None,
        progress: bool | None = None,
        stop_at_rest: bool = True,
    ) -> float:
        """Run to ``t_end`` or rest; ``callback(model)`` at every output time."""
        ...

    def total_volume(self) -> float:
        """Volume of material in the domain (m³)."""
        ...

    def moving_volume(self) -> float:
        """Volume of material moving faster than the rest speed (m³)."""
        ...

    def mass_balance(self) -> dict[str, float]:
        """Volumes (m³) of the balance, with ``imbalance`` at round-off."""
        ...

    def add_inflow(
        self, nodes: Sequence[int], times: Sequence[float], discharges: Sequence[float]
    ) -> None:
        """Add an inflow hydrograph at nodes."""
        ...
