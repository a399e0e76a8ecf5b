"""Volume bookkeeping at open and looped edges, and the rheology parameter slots.

Defects found by reading (issue 13): the volume booked as ``added`` when the user edits
``flow__thickness`` counted the ghost copies at open and looped edges; ``moving_volume``
counted them too; the kernels' parameter tuple was fixed at 8 entries whatever
``PARAMETER_SLOTS`` said.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Voellmy


def _edge_grid(looped: bool) -> RasterModelGrid:
    """A 12 × 20 strip on a 10° slope towards +x whose material touches the x edges."""
    grid = RasterModelGrid((12, 20), xy_spacing=1.0)
    grid.add_field("topographic__elevation", -math.tan(math.radians(10.0)) * grid.x_of_node,
                   at="node")  # fmt: skip
    h = grid.add_zeros("flow__thickness", at="node")
    if looped:
        grid.set_looped_boundaries(True, False)
    else:
        grid.set_closed_boundaries_at_grid_edges(False, True, False, True)  # open in x
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    h[core & (grid.y_of_node > 2.5) & (grid.y_of_node < 8.5)] = 0.5
    return grid


@pytest.mark.parametrize("looped", [False, True], ids=["open", "looped"])
def test_added_volume_excludes_ghost_copies(looped):
    """Material added by editing the thickness is booked exactly, ghosts or not."""
    grid = _edge_grid(looped)
    flow = DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.1, turbulence_coefficient=500))
    flow.run_one_step(0.5)
    before = flow.total_volume()
    node = int(np.flatnonzero(grid.status_at_node == grid.BC_NODE_IS_CORE)[40])
    cth = 1.0 / math.sqrt(1.0 + math.tan(math.radians(10.0)) ** 2)
    grid.at_node["flow__thickness"][node] += 0.2
    flow.run_one_step(0.0)  # the edit is read in, nothing moves
    added = flow.mass_balance()["added"]
    expected = 0.2 / cth * grid.dx * grid.dy  # bed-normal 0.2 m over the bed area
    assert added == pytest.approx(expected, rel=1e-12)
    assert flow.total_volume() - before == pytest.approx(expected, rel=1e-12)
    assert abs(flow.mass_balance()["imbalance"]) < 1e-9 * flow.total_volume()


@pytest.mark.parametrize("looped", [False, True], ids=["open", "looped"])
def test_moving_volume_counts_core_cells_only(looped):
    """Every cell moves on the slope: the moving volume is the whole volume, no more."""
    grid = _edge_grid(looped)
    flow = DepthAveragedFlow(grid, Voellmy(friction_coefficient=0.05, turbulence_coefficient=500))
    flow.run_one_step(0.5)
    assert flow.moving_volume() == pytest.approx(flow.total_volume(), rel=1e-12)


def test_parameter_tuple_follows_parameter_slots():
    """The kernels' parameter tuple has PARAMETER_SLOTS entries, and a module whose
    PARAMETER_SLOTS differs from the tuple it builds refuses to import."""
    from runout.depthavg import _stage

    p = np.arange(_stage.PARAMETER_SLOTS, dtype=float) + 1.0
    assert _stage.parameter_tuple.py_func(p) == tuple(p)
    path = Path(_stage.__file__)
    source = path.read_text()
    line = f"PARAMETER_SLOTS = {_stage.PARAMETER_SLOTS}"
    assert source.count(line) == 1
    spec = importlib.util.spec_from_loader("runout_stage_variant", loader=None)
    module = importlib.util.module_from_spec(spec)
    module.__file__ = str(path)
    changed = source.replace(line, f"PARAMETER_SLOTS = {_stage.PARAMETER_SLOTS + 1}")
    with pytest.raises(ImportError, match="PARAMETER_SLOTS"):
        exec(compile(changed, str(path), "exec"), module.__dict__)
