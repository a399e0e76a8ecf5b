"""Numba discrete element method: particles, contacts, walls, integrator.

Spheres in 3-D and disks in the x–z plane in 2-D, a linked-cell + Verlet contact search,
linear spring–dashpot and Hertz–Mindlin contact laws with Coulomb friction, cohesion and
rolling resistance, planes, obstacles, spline bed profiles and landlab heightfields,
periodic boundaries, an optional interstitial fluid, energy bookkeeping and blow-up
detection. See :class:`Simulation`.

Example
-------
>>> from runout.dem import Simulation, LinearSpringDashpot, Plane
>>> sim = Simulation(dim=3, gravity=(0.0, 0.0, -9.81))
>>> steel = LinearSpringDashpot(normal_stiffness=1e5, damping_ratio=0.2)
>>> ids = sim.add_particles([[0.0, 0.0, 0.1]], 0.05, density=7800.0, material=steel)
>>> sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=steel)
0
>>> sim.run(0.5)
"""

from runout.dem.errors import InstabilityError
from runout.dem.fluid import Fluid
from runout.dem.generation import (
    GrainSizeCurve,
    pour_and_settle,
    random_packing,
)
from runout.dem.materials import (
    HertzMindlin,
    LinearSpringDashpot,
    damping_ratio_from_restitution,
    restitution_from_damping_ratio,
    tsuji_alpha,
    tsuji_restitution,
)
from runout.dem.output import write_vtk, write_vtk_series
from runout.dem.simulation import RemovedParticles, Simulation
from runout.dem.walls import BedProfile, Box, Cylinder, Heightfield, Plane

__all__ = [
    "BedProfile",
    "Box",
    "Cylinder",
    "Fluid",
    "GrainSizeCurve",
    "Heightfield",
    "HertzMindlin",
    "InstabilityError",
    "LinearSpringDashpot",
    "Plane",
    "RemovedParticles",
    "Simulation",
    "damping_ratio_from_restitution",
    "pour_and_settle",
    "random_packing",
    "restitution_from_damping_ratio",
    "tsuji_alpha",
    "tsuji_restitution",
    "write_vtk",
    "write_vtk_series",
]
