"""Ritter and Mangeney dam breaks against their exact solutions."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import mangeney, ritter
from runout.rheology import Coulomb, Frictionless
from tests.depthavg.scenes import channel, core_row, release

RESOLUTIONS = (100, 200, 400)


def _ritter_error(n: int, order: int) -> float:
    grid = channel(n, 20.0, -10.0)
    x = grid.x_of_node
    release(grid, x < 0.0, 1.0)
    flow = DepthAveragedFlow(grid, Frictionless(), order=order, cfl=0.45, wet_threshold=1e-6)
    flow.run_until(1.0)
    h = core_row(grid, "flow__thickness")
    exact, _ = ritter(x[n + 3 : 2 * n + 3], 1.0, 1.0)
    return float(np.abs(h - exact).sum() / np.abs(exact).sum())


@pytest.mark.parametrize(("order", "min_order", "finest"), [(1, 0.6, 0.010), (2, 0.8, 0.0025)])
def test_ritter_converges(order, min_order, finest):
    errors = np.array([_ritter_error(n, order) for n in RESOLUTIONS])
    observed = np.log2(errors[:-1] / errors[1:])
    print(f"Ritter order {order}: L1 {errors}, observed order {observed}")
    assert np.all(observed > min_order)
    assert errors[-1] < finest


def test_ritter_along_y_equals_along_x():
    """The y sweep is the x sweep transposed (catches index mix-ups between directions)."""
    n = 80
    gx = channel(n, 20.0, -10.0)
    release(gx, gx.x_of_node < 0.0, 1.0)
    gy = RasterModelGrid((n + 2, 3), xy_spacing=gx.dx, xy_of_lower_left=(0.0, gx.x_of_node[0]))
    gy.add_zeros("topographic__elevation", at="node")
    gy.add_zeros("flow__thickness", at="node")
    gy.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release(gy, gy.y_of_node < 0.0, 1.0)
    for grid in (gx, gy):
        DepthAveragedFlow(grid, Frictionless(), order=2).run_until(0.8)
    hx = core_row(gx, "flow__thickness")
    hy = gy.at_node["flow__thickness"].reshape(n + 2, 3)[1:-1, 1]
    np.testing.assert_allclose(hy, hx, rtol=0, atol=1e-12)
    vy = gy.at_node["flow__velocity_y"].reshape(n + 2, 3)[1:-1, 1]
    np.testing.assert_allclose(vy, core_row(gx, "flow__velocity_x"), rtol=0, atol=1e-12)


def test_radial_dam_break_keeps_its_symmetry():
    grid = RasterModelGrid((41, 41), xy_spacing=0.25, xy_of_lower_left=(-5.0, -5.0))
    grid.add_zeros("topographic__elevation", at="node")
    r = np.hypot(grid.x_of_node, grid.y_of_node)
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    release(grid, r < 2.0, 1.0)
    DepthAveragedFlow(grid, Frictionless(), order=2).run_until(0.5)
    h = grid.at_node["flow__thickness"].reshape(41, 41)
    np.testing.assert_allclose(h, h.T, atol=1e-12)
    np.testing.assert_allclose(h, h[::-1, :], atol=1e-12)
    np.testing.assert_allclose(h, h[:, ::-1], atol=1e-12)


SLOPE, FRICTION = 30.0, 20.0


def _mangeney_run(n: int, order: int):
    grid = channel(n, 30.0, -15.0, slope=SLOPE, closed_ends=(True, False))
    c = math.cos(math.radians(SLOPE))
    xi_nodes = grid.x_of_node / c
    release(grid, xi_nodes < 0.0, 1.0)
    flow = DepthAveragedFlow(
        grid, Coulomb(friction_angle=FRICTION), order=order, cfl=0.45, wet_threshold=1e-6
    )
    flow.run_until(1.0)
    xi = xi_nodes[n + 3 : 2 * n + 3]
    return xi, core_row(grid, "flow__thickness"), core_row(grid, "flow__speed")


@pytest.mark.parametrize(("order", "l1_tol", "front_tol"), [(1, 0.012, 0.35), (2, 0.004, 0.2)])
def test_mangeney_inclined_dam_break(order, l1_tol, front_tol):
    """Coulomb dam break on a 30° plane with 20° friction, slope-parallel coordinates."""
    xi, h, speed = _mangeney_run(600, order)
    exact, u_exact = mangeney(xi, 1.0, 1.0, SLOPE, FRICTION)
    fan = xi > -8.0  # away from the upslope wall
    l1 = np.abs(h - exact)[fan].sum() / exact[fan].sum()
    front, exact_front = xi[h > 0.05].max(), xi[exact > 0.05].max()
    print(f"Mangeney order {order}: L1 {l1:.4f}, front {front:.3f} vs {exact_front:.3f}")
    assert l1 < l1_tol
    assert abs(front - exact_front) < front_tol
    # the undisturbed reservoir slides as a block at m t
    block = (xi > -8.0) & (xi < -4.0)
    np.testing.assert_allclose(speed[block], u_exact[block], rtol=0.01)


def _smooth_wave(n: int, order: int, t_end: float = 1.0) -> np.ndarray:
    """A periodic channel of length 10 m, h = 1 + 0.2 sin(2πx/L) at rest, at ``t_end``.

    The initial cell values are the exact cell averages; the wave steepens but stays
    smooth (it would break at t ≈ 5 s).
    """
    length, amplitude = 10.0, 0.2
    dx = length / n
    grid = RasterModelGrid((3, n + 2), xy_spacing=dx, xy_of_lower_left=(-0.5 * dx, 0.0))
    grid.add_zeros("topographic__elevation", at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_looped_boundaries(False, True)
    grid.status_at_node[grid.nodes_at_top_edge] = grid.BC_NODE_IS_CLOSED
    grid.status_at_node[grid.nodes_at_bottom_edge] = grid.BC_NODE_IS_CLOSED
    k = 2.0 * math.pi / length
    x = grid.x_of_node
    mean_sin = (np.cos(k * (x - dx / 2)) - np.cos(k * (x + dx / 2))) / (k * dx)
    h[grid.core_nodes] = (1.0 + amplitude * mean_sin)[grid.core_nodes]
    DepthAveragedFlow(grid, Frictionless(), order=order, cfl=0.45).run_until(
        t_end, stop_at_rest=False
    )
    return core_row(grid, "flow__thickness").copy()


@pytest.mark.parametrize(("order", "min_order"), [(1, 0.95), (2, 1.85)])
def test_smooth_wave_converges_at_the_design_order(order, min_order):
    """Self-convergence on a smooth solution: the gap between successive resolutions
    (the finer one averaged onto the coarser cells) shrinks at the scheme's order."""
    sizes = (50, 100, 200, 400)
    runs = [_smooth_wave(n, order) for n in sizes]
    gaps = np.array(
        [np.abs(c - f.reshape(-1, 2).mean(axis=1)).mean() for c, f in itertools.pairwise(runs)]
    )
    observed = np.log2(gaps[:-1] / gaps[1:])
    print(f"smooth wave order {order}: gaps {gaps}, observed order {observed}")
    assert np.all(observed > min_order)
