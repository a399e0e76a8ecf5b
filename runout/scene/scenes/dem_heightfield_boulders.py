"""Boulders rolling down a landlab terrain (heightfield wall) in 3-D.

A synthetic valley (a tilted V) on a ``RasterModelGrid`` with ``topographic__elevation``;
a few boulders start on the flanks and roll into the channel. Shows the heightfield wall
(sphere–triangle contacts that are right on faces, edges and vertices) and rolling
resistance for angular blocks.

Run from the repository root::

    python examples/dem_heightfield_boulders.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from landlab import RasterModelGrid

from runout.dem import Heightfield, HertzMindlin, Simulation


def main() -> None:
    grid = RasterModelGrid((60, 30), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", 0.4 * y + 0.5 * np.abs(x - 15.0), at="node")
    granite = HertzMindlin(
        youngs_modulus=5e8, poisson_ratio=0.25, restitution=0.3, friction=0.7, rolling_friction=0.1
    )
    sim = Simulation(dim=3)  # the default dt_fraction 0.2 resolves the boulders' Hertz impacts
    sim.add_wall(Heightfield(grid), material=granite)
    rng = np.random.default_rng(0)
    starts = np.column_stack([rng.uniform(8, 22, 6), rng.uniform(50, 56, 6), np.zeros(6)])
    radii = rng.uniform(0.4, 0.8, 6)
    # 5 cm clear of the flank along its normal (a vertical gap of r + 5 cm would leave the
    # boulders overlapping a flank that slopes at atan 0.64 = 33°)
    clearance = (radii + 0.05) * np.sqrt(1.0 + 0.4**2 + 0.5**2)
    starts[:, 2] = 0.4 * starts[:, 1] + 0.5 * np.abs(starts[:, 0] - 15.0) + clearance
    sim.add_particles(starts, radii, density=2700.0, material=granite)
    print(f"dt = {sim.dt:.3g} s (Rayleigh step {sim.critical_time_step():.3g} s)")
    sim.run(5.0, record_interval=0.5)
    ds = sim.results()
    print("final positions (m):")
    print(np.round(ds["position"].isel(time=-1).values, 2))
    print("max speed (m/s):", float(np.linalg.norm(ds["velocity"].values, axis=-1).max()))


if __name__ == "__main__":
    main()
