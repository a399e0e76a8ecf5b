"""The interface a flow model offers the scene runner and the result writer.

:class:`runout.depthavg.DepthAveragedFlow` implements it, and so must any model the
runner drives (the coupled continuum–DEM model included): the runner builds the model,
adds the inflows, calls :meth:`FlowModel.run_until` with a callback at every snapshot,
and the writer reads the grid fields (:data:`runout.fields.PEAK_FIELDS`, the thickness
and velocities) and the volumes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

from runout.fields import PEAK_FIELDS

__all__ = ["PEAK_FIELDS", "FlowModel"]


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
