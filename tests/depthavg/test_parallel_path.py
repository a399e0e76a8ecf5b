"""The parallel kernels against the serial twins.

On two threads the driver runs the serial twins below :data:`PARALLEL_MIN_CELLS`
active cells and the row-chunked parallel kernels above (on one thread, the serial
twins always). A wide channel whose rows all carry the same 1-D dam break must
reproduce, in every row, the one-row channel run on two threads (serial twins) to
round-off, on one and on two threads: on two threads this catches lost writes in
parallel regions, chunk-boundary errors of the row sweep (its row buffers and the
y slopes carried from row to row) and a wrong CFL measure (the time steps would
differ); on one thread, errors of the serial sweep over many rows.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from runout.depthavg import DepthAveragedFlow
from runout.depthavg._driver import PARALLEL_MIN_CELLS
from runout.rheology import Frictionless, Voellmy
from tests.depthavg.scenes import channel, core_row, release

N = 200  # cells along the channel, half of them released
ROWS = PARALLEL_MIN_CELLS // (N // 2) + 12  # released cells alone exceed the threshold


def _run(rows: int, order: int, threads: int, rheology):
    grid = channel(N, 20.0, -10.0, slope=10.0, rows=rows)
    release(grid, grid.x_of_node < 0.0, 1.0)
    flow = DepthAveragedFlow(grid, rheology, order=order, threads=threads)
    flow.run_until(0.8, stop_at_rest=False)
    return grid, flow


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize(
    "rheology",
    [Frictionless(), Voellmy(friction_coefficient=0.1, turbulence_coefficient=500.0)],
    ids=["frictionless", "voellmy"],
)
def test_parallel_rows_equal_the_serial_channel(order, rheology):
    most = min(2, numba.config.NUMBA_NUM_THREADS)
    narrow, serial = _run(3, order, most, rheology)
    reference = {name: core_row(narrow, name) for name in ("flow__thickness", "flow__speed_max")}
    assert serial.steps > 50
    for threads in sorted({1, most}):
        wide, flow = _run(ROWS, order, threads, rheology)
        assert flow.steps == serial.steps
        for name, expected in reference.items():
            rows = wide.at_node[name].reshape(wide.shape)[1:-1, 1:-1]
            expected_rows = np.broadcast_to(expected, rows.shape)
            message = f"{name}, {threads} thread(s)"
            np.testing.assert_allclose(rows, expected_rows, rtol=0, atol=1e-12, err_msg=message)
        balance = flow.mass_balance()
        assert abs(balance["imbalance"]) <= 1e-12 * balance["released"]
