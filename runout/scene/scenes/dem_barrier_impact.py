"""Boulders and gravel released on a 2-D slope profile hit a check dam: the impact load.

A granular slug (polydisperse disks from a grain-size curve) is poured onto a bed profile
through points (a natural cubic spline, as in the seed's Annex V), flows down and hits a
rigid rectangular barrier. The force on the barrier is recorded over time — the headline
result of a barrier study — and written with the particle snapshots to ``dem_barrier.nc``;
the last snapshot goes to ParaView as ``dem_barrier.vtk``.

Run from the repository root::

    python examples/dem_barrier_impact.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from runout.dem import (
    BedProfile,
    Box,
    GrainSizeCurve,
    LinearSpringDashpot,
    Simulation,
    random_packing,
)


def main(out_dir: str = ".") -> None:
    out = Path(out_dir)
    # slope: 30° steepening to 35°, then a flat run-out, through points (m)
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    z = np.array([3.2, 2.55, 1.85, 1.15, 0.5, 0.1, 0.0])
    bed = BedProfile(x, z, bc_type="natural")
    rock = LinearSpringDashpot.from_restitution(2e5, 0.4, friction=0.6, rolling_friction=0.05)
    concrete = LinearSpringDashpot.from_restitution(5e5, 0.2, friction=0.5)
    sim = Simulation(dim=2, gravity=(0.0, -9.81), dt_fraction=0.2, disk_thickness=0.05)
    sim.add_wall(bed, material=rock)
    dam = sim.add_wall(Box(center=(5.2, 0.3), half_extents=(0.1, 0.3)), material=concrete)
    curve = GrainSizeCurve([0.02, 0.04, 0.08], [0.0, 50.0, 100.0])
    pos, rad = random_packing((0.2, 3.3), (1.2, 3.9), solid_fraction=0.4, curve=curve, rng=4)
    sim.add_particles(pos, rad, density=2650.0, material=rock)
    print(
        f"{sim.n_particles} particles, dt = {sim.dt:.3g} s "
        f"({sim.dt / sim.critical_time_step():.2f} of critical)"
    )
    sim.run(4.0, record_interval=0.02, progress=False)
    ds = sim.results()
    fx = np.abs(ds["wall_mean_force"].sel(wall=dam, wall_axis="x").values)
    peak = float(np.nanmax(fx))
    t_peak = float(ds["time"].values[int(np.nanargmax(fx))])
    print(
        f"peak horizontal load on the barrier: {peak:.1f} N per 0.05 m thickness "
        f"at t = {t_peak:.2f} s"
    )
    e = sim.energy()
    print("energy balance residual (relative):", f"{sim.energy_balance(relative=True):.2e}")
    print({k: round(v, 2) for k, v in e.items()})
    ds.to_netcdf(out / "dem_barrier.nc")
    sim.write_vtk(out / "dem_barrier.vtk")
    print(f"wrote {out / 'dem_barrier.nc'} and {out / 'dem_barrier.vtk'}")


if __name__ == "__main__":
    main(*sys.argv[1:])
