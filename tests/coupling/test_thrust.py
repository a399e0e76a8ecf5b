"""The continuum's thrust on a zone's pile (:mod:`runout.coupling._thrust`).

Against the bed-step reaction written out by hand, ``ρ g (W² − W_f²) / 2`` per unit
length of face, to round-off; the grains below the continuum's surface in the face's
zone cell take all of it, in proportion to their mass, and nothing else does.
"""

from __future__ import annotations

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.constants import GRAVITY
from runout.coupling._thrust import InletThrust
from runout.dem import LinearSpringDashpot, Simulation
from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb

RHO = 1590.0
DX = 2.0


def _scene(depth: float, step: float):
    """A level channel of 2 m cells (one core row), ``depth`` m of continuum at rest in
    the cell at x = 6 m, a zone from x = 8 m whose first cell's bed is raised by
    ``step`` m (its pile)."""
    grid = RasterModelGrid((3, 10), xy_spacing=DX)
    grid.add_zeros("topographic__elevation", at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    x, y = grid.x_of_node, grid.y_of_node
    h[(x == 6.0) & (y == 2.0)] = depth
    flow = DepthAveragedFlow(grid, Coulomb(friction_angle=30.0, density=RHO))
    core = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE
    nodes = np.flatnonzero(core & (x >= 8.0))
    index = np.full(grid.number_of_nodes, -1, dtype=np.int64)
    index[nodes] = np.arange(nodes.size)
    first = nodes[grid.x_of_node[nodes] == 8.0]
    flow.set_bed_offset(first, step)
    return grid, flow, nodes, index


@pytest.mark.parametrize(("depth", "step"), [(1.0, 2.0), (1.0, 0.4), (0.5, 0.0)])
def test_face_thrust_is_the_bed_step_reaction(depth, step):
    grid, flow, nodes, index = _scene(depth, step)
    thrust = InletThrust(nodes, index, grid, RHO)
    force, surface = thrust.face_forces(flow)
    wet = np.flatnonzero(np.any(force != 0.0, axis=1))
    below = max(depth - step, 0.0)  # the part above the step flows on
    expected = 0.5 * RHO * GRAVITY * (depth**2 - below**2) * DX
    if expected == 0.0:
        assert wet.size == 0
        return
    assert wet.size == 1  # the one wet cell's face, along +x (into the zone)
    assert force[wet[0], 0] == pytest.approx(expected, rel=1e-12)
    assert force[wet[0], 1] == 0.0
    assert surface[wet[0]] == pytest.approx(depth, rel=1e-12)


def test_grains_below_the_surface_take_the_thrust_by_mass():
    grid, flow, nodes, index = _scene(1.0, 2.0)
    thrust = InletThrust(nodes, index, grid, RHO)
    sim = Simulation(dim=3, gravity=(0.0, 0.0, -GRAVITY))
    mat = LinearSpringDashpot(normal_stiffness=1e6, damping_ratio=0.3, friction=0.5)
    # in the pile's cell (x 7-9 m): two grains below the continuum's surface (1 m), one
    # above it; one grain in the next cell
    pos = [(7.5, 2.0, 0.3), (8.5, 2.0, 0.5), (8.0, 2.0, 1.6), (10.0, 2.0, 0.3)]
    radii = [0.2, 0.3, 0.2, 0.2]
    sim.add_particles(pos, radii, density=2650.0, material=mat)
    force = thrust.grain_forces(flow, sim)
    expected = 0.5 * RHO * GRAVITY * 1.0**2 * DX
    assert force[:, 0].sum() == pytest.approx(expected, rel=1e-12)
    assert np.all(force[:, 1:] == 0.0)
    assert force[2, 0] == 0.0 and force[3, 0] == 0.0
    mass = sim.masses
    assert force[0, 0] / force[1, 0] == pytest.approx(mass[0] / mass[1], rel=1e-12)
    assert thrust.applied == pytest.approx(expected, rel=1e-12)
    assert thrust.dropped == 0.0


def test_thrust_without_grains_to_take_it_is_reported_as_dropped():
    grid, flow, nodes, index = _scene(1.0, 2.0)
    thrust = InletThrust(nodes, index, grid, RHO)
    sim = Simulation(dim=3, gravity=(0.0, 0.0, -GRAVITY))
    mat = LinearSpringDashpot(normal_stiffness=1e6, damping_ratio=0.3, friction=0.5)
    sim.add_particles([(12.0, 2.0, 0.3)], [0.2], density=2650.0, material=mat)
    force = thrust.grain_forces(flow, sim)
    assert np.all(force == 0.0)
    assert thrust.dropped == pytest.approx(0.5 * RHO * GRAVITY * DX, rel=1e-12)
