"""Small grids shared by the depth-averaged solver tests."""

from __future__ import annotations

import math

import numpy as np
from landlab import RasterModelGrid

from runout.rheology import Bingham


def channel(
    n: int,
    length: float,
    x0: float,
    *,
    slope: float = 0.0,
    rows: int = 3,
    closed_ends: tuple[bool, bool] = (True, True),
) -> RasterModelGrid:
    """A one-cell-wide channel of ``n`` core cells along x (walls on the sides).

    ``slope`` (degrees) tilts the bed down towards +x; ``length`` and ``x0`` are the
    slope-parallel length of the core and the slope-parallel position of its left
    edge, so map spacing is ``length / n · cosθ``.
    """
    c = math.cos(math.radians(slope))
    dx = length / n * c
    grid = RasterModelGrid((rows, n + 2), xy_spacing=dx, xy_of_lower_left=(x0 * c - 0.5 * dx, 0.0))
    grid.add_field(
        "topographic__elevation", -grid.x_of_node * math.tan(math.radians(slope)), at="node"
    )
    grid.add_zeros("flow__thickness", at="node")
    right, top, left, bottom = closed_ends[1], True, closed_ends[0], True
    grid.set_closed_boundaries_at_grid_edges(right, top, left, bottom)
    return grid


def core_row(grid: RasterModelGrid, name: str) -> np.ndarray:
    """Values of a field along the middle row of a channel, core nodes only."""
    nrows, ncols = grid.shape
    return grid.at_node[name].reshape(nrows, ncols)[nrows // 2, 1:-1]


def rough_basin(shape=(30, 40), spacing=0.5, seed=1) -> RasterModelGrid:
    """A closed basin with random smooth bumps and noise (for lake-at-rest tests)."""
    rng = np.random.default_rng(seed)
    grid = RasterModelGrid(shape, xy_spacing=spacing)
    x, y = grid.x_of_node, grid.y_of_node
    z = np.zeros_like(x)
    lx, ly = shape[1] * spacing, shape[0] * spacing
    for _ in range(12):
        cx, cy = rng.uniform(0, lx), rng.uniform(0, ly)
        r, a = rng.uniform(1, 4), rng.uniform(-0.5, 0.8)
        z += a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / r**2)
    z += 0.05 * rng.standard_normal(z.size)
    grid.add_field("topographic__elevation", z, at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def release(grid: RasterModelGrid, where: np.ndarray, thickness: float) -> None:
    """Put ``thickness`` (bed-normal) on the core nodes where ``where`` holds."""
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    grid.at_node["flow__thickness"][core & where] = thickness


def slump(length: float, height: float, dx: float, extent: float) -> RasterModelGrid:
    """A column ``length`` m long and ``height`` m high against the closed west wall of a
    flat channel ``extent`` m long (one row of ``dx`` cells between walls, closed ends)."""
    n = round(extent / dx)
    grid = RasterModelGrid((3, n + 2), xy_spacing=dx, xy_of_lower_left=(-dx, 0.0))
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release(grid, grid.x_of_node < length, height)
    return grid


BINGHAM_MUD = Bingham(yield_stress=400.0, viscosity=300.0, density=2000.0)
"""The mud of the Bingham slump (tests/depthavg/test_yield_equilibria.py and
benchmarks/depthavg_bingham_creep.py)."""
BINGHAM_COLUMN = (4.0, 1.0, 0.05)
"""Its column: length (m), height (m), and the cell size (m)."""
