"""Inflow hydrographs of :class:`~runout.depthavg.DepthAveragedFlow` (mixed into it)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from runout.depthavg._layout import PAD

__all__ = ["InflowMixin"]


class InflowMixin:
    """Inflow hydrographs at nodes and their table for the kernels."""

    # -- sources -------------------------------------------------------------------------
    def add_inflow(self, nodes: Sequence[int], times: Sequence[float], discharges: Sequence[float]):
        """Add an inflow hydrograph at nodes.

        Parameters
        ----------
        nodes : sequence of int
            Core node ids that receive the inflow, in equal shares.
        times : sequence of float
            Increasing times (s) of the hydrograph.
        discharges : sequence of float
            Total volume discharge (m³/s) at those times, >= 0; linear in between and
            zero outside ``[times[0], times[-1]]``. The material enters at rest.
        """
        nodes = np.atleast_1d(np.asarray(nodes, dtype=np.int64))
        times = np.asarray(times, dtype=float)
        q = np.asarray(discharges, dtype=float)
        if nodes.size == 0:
            raise ValueError("add_inflow needs at least one node")
        if np.any((nodes < 0) | (nodes >= self._grid.number_of_nodes)):
            raise ValueError(f"inflow nodes must be node ids of the grid, got {nodes.tolist()}")
        if np.any(np.asarray(self._grid.status_at_node)[nodes] != self._grid.BC_NODE_IS_CORE):
            raise ValueError("inflow nodes must be core nodes")
        if times.ndim != 1 or times.size < 2 or times.shape != q.shape:
            raise ValueError("times and discharges must be 1-D of the same length >= 2")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(q))):
            raise ValueError("times and discharges must be finite")
        if np.any(np.diff(times) <= 0.0):
            raise ValueError("hydrograph times must increase strictly")
        if np.any(q < 0.0):
            raise ValueError("discharges must be >= 0 m³/s")
        self._inflows.append((nodes, times, q))
        self._inflow_table = None

    def _inflow_arrays(self) -> tuple:
        if self._inflow_table is None:
            ncols = self._layout.ncols
            if not self._inflows:
                empty_i = np.zeros(0, dtype=np.int64)
                self._inflow_table = (
                    empty_i,
                    empty_i,
                    np.zeros(1, dtype=np.int64),
                    np.zeros((0, 2)),
                    np.zeros((0, 2)),
                    empty_i,
                )
                self._inflow_end = 0.0
            else:
                nodes = np.concatenate([n for n, _, _ in self._inflows])
                offsets = np.cumsum([0] + [n.size for n, _, _ in self._inflows]).astype(np.int64)
                width = max(t.size for _, t, _ in self._inflows)
                times = np.zeros((len(self._inflows), width))
                q = np.zeros((len(self._inflows), width))
                lengths = np.zeros(len(self._inflows), dtype=np.int64)
                for k, (_, t, d) in enumerate(self._inflows):
                    times[k, : t.size] = t
                    q[k, : t.size] = d
                    lengths[k] = t.size
                self._inflow_table = (
                    (nodes // ncols + PAD).astype(np.int64),
                    (nodes % ncols + PAD).astype(np.int64),
                    offsets,
                    times,
                    q,
                    lengths,
                )
                self._inflow_end = max(float(t[-1]) for _, t, _ in self._inflows)
        return self._inflow_table
