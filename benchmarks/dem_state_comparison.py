"""Bit-for-bit comparison of DEM runs between two source trees (refactor check).

Runs a few scenes (a bounce, a periodic sheared bed with spatial sorting and rolling
resistance, a 2-D pour into a barrier, boulders on a heightfield, a settling suspension in
a fluid, a scene with particles added mid-run and, in trees that can, one with particles
removed and added mid-run under external forces) and stores the final positions,
velocities, spins, the energy parts and the recorded results of each. ``compare`` reports,
for each array, whether two stored runs are identical (``np.array_equal``) and the largest
difference otherwise.

Run from the repository root, once per tree::

    git archive <commit> runout | tar -x -C /tmp/before
    PYTHONPATH=/tmp/before python benchmarks/dem_state_comparison.py save /tmp/before.npz
    PYTHONPATH=. python benchmarks/dem_state_comparison.py save /tmp/after.npz
    python benchmarks/dem_state_comparison.py compare /tmp/before.npz /tmp/after.npz

The parallel kernels are switched off (their summation order may differ between runs).
Use ``--only`` to skip arrays an intended change alters (e.g. ``--only state`` compares
positions, velocities and spins only).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def _bounce():
    from runout.dem import LinearSpringDashpot, Plane, Simulation

    sim = Simulation(dim=3, parallel=False)
    rock = LinearSpringDashpot.from_restitution(2e5, 0.5, friction=0.5)
    sim.add_particles(
        [[0.0, 0.0, 0.5]],
        0.05,
        density=2650.0,
        velocities=[[0.3, 0.0, 0.0]],
        spins=[[0.0, 2.0, 0.0]],
        material=rock,
    )
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=rock)
    sim.run(0.6, record_interval=0.1)
    return sim


def _sheared_bed():
    from runout.dem import LinearSpringDashpot, Plane, Simulation, random_packing

    rng = np.random.default_rng(5)
    pos, rad = random_packing(
        (0, 0, 0.0),
        (1.0, 1.0, 0.3),
        solid_fraction=0.25,
        radius=0.04,
        periodic=(True, True, False),
        rng=5,
    )
    rad = rad * rng.uniform(0.7, 1.0, rad.size)
    perm = rng.permutation(rad.size)
    pos, rad = pos[perm], rad[perm]
    mat = LinearSpringDashpot(
        normal_stiffness=1e5,
        damping_ratio=0.3,
        friction=0.5,
        tangential_damping_ratio=0.1,
        rolling_friction=0.05,
    )
    sim = Simulation(
        dim=3,
        gravity=(5.0, 0.0, -30.0),
        domain=((0, 0, -0.1), (1.0, 1.0, 2.0)),
        periodic=(True, True, False),
        dt_fraction=0.1,
        skin=0.004,
        spatial_sort=True,
        parallel=False,
    )
    sim.add_particles(
        pos, rad, density=2500.0, material=mat, velocities=rng.normal(0, 0.3, pos.shape)
    )
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.run(0.1, record_interval=0.025)
    return sim


def _barrier_2d():
    from runout.dem import (
        Box,
        GrainSizeCurve,
        LinearSpringDashpot,
        Plane,
        Simulation,
        random_packing,
    )

    rock = LinearSpringDashpot.from_restitution(2e5, 0.3, friction=0.6, rolling_friction=0.02)
    sim = Simulation(dim=2, dt_fraction=0.2, disk_thickness=0.05, parallel=False)
    sim.add_wall(Plane(point=(0.0, 0.0), normal=(0.3, 1.0)), material=rock)
    sim.add_wall(Box(center=(1.6, 0.0), half_extents=(0.05, 0.3)), material=rock)
    curve = GrainSizeCurve([0.02, 0.03, 0.05], [0.0, 50.0, 100.0])
    pos, rad = random_packing((0.0, 0.3), (0.6, 0.7), solid_fraction=0.4, curve=curve, rng=4)
    sim.add_particles(pos, rad, density=2650.0, material=rock)
    sim.run(0.3, record_interval=0.1)
    return sim


def _heightfield():
    from landlab import RasterModelGrid

    from runout.dem import Heightfield, HertzMindlin, Simulation

    grid = RasterModelGrid((12, 10), xy_spacing=1.0)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", 0.4 * y + 0.3 * np.abs(x - 4.5), at="node")
    granite = HertzMindlin(
        youngs_modulus=5e8, poisson_ratio=0.25, restitution=0.3, friction=0.7, rolling_friction=0.1
    )
    sim = Simulation(dim=3, dt_fraction=0.3, parallel=False)
    sim.add_wall(Heightfield(grid), material=granite)
    rng = np.random.default_rng(0)
    starts = np.column_stack([[2.0, 4.0, 6.0, 3.5], [8.0, 7.5, 8.5, 9.8], np.zeros(4)])
    radii = rng.uniform(0.3, 0.5, 4)
    starts[:, 2] = 0.4 * starts[:, 1] + 0.3 * np.abs(starts[:, 0] - 4.5) + radii + 0.05
    sim.add_particles(starts, radii, density=2700.0, material=granite)
    sim.run(1.0, record_interval=0.25)
    return sim


def _fluid():
    from runout.dem import Fluid, LinearSpringDashpot, Plane, Simulation, random_packing

    mat = LinearSpringDashpot(normal_stiffness=1e4, damping_ratio=0.2, friction=0.4)
    sim = Simulation(dim=3, fluid=Fluid(density=1000.0, viscosity=1e-3), parallel=False)
    pos, rad = random_packing((0, 0, 0.0), (0.1, 0.1, 0.1), solid_fraction=0.2, radius=0.006)
    sim.add_particles(pos, rad, density=2650.0, material=mat)
    for p, n in [((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)), ((0.1, 0, 0), (-1, 0, 0))]:
        sim.add_wall(Plane(point=p, normal=n), material=mat)
    sim.run(0.2, record_interval=0.05)
    return sim


def _added_mid_run():
    from runout.dem import LinearSpringDashpot, Plane, Simulation, random_packing

    mat = LinearSpringDashpot(normal_stiffness=5e4, damping_ratio=0.3, friction=0.5)
    sim = Simulation(dim=3, parallel=False, spatial_sort=True)
    pos, rad = random_packing((0, 0, 0.0), (0.3, 0.3, 0.3), solid_fraction=0.2, radius=0.015)
    sim.add_particles(pos, rad, density=2500.0, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.run(0.1, record_interval=0.05)
    sim.add_particles([[0.15, 0.15, 0.6], [0.1, 0.2, 0.7]], 0.02, density=2500.0, material=mat)
    sim.run(0.2, record_interval=0.05)
    return sim


def _removed_mid_run():
    """Particles removed and added while running, with external forces (only in trees
    that have Simulation.remove_particles and Simulation.external_forces)."""
    import warnings

    from runout.dem import LinearSpringDashpot, Plane, Simulation, random_packing

    mat = LinearSpringDashpot(normal_stiffness=5e4, damping_ratio=0.3, friction=0.5)
    sim = Simulation(dim=3, parallel=False, spatial_sort=True)
    pos, rad = random_packing((0, 0, 0.0), (0.3, 0.3, 0.3), solid_fraction=0.2, radius=0.015)
    sim.add_particles(pos, rad, density=2500.0, material=mat)
    sim.add_wall(Plane(point=(0, 0, 0), normal=(0, 0, 1)), material=mat)
    sim.run(0.1, record_interval=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        sim.remove_particles(sim.particle_ids[::5])
    sim.add_particles([[0.15, 0.15, 0.6]], 0.02, density=2500.0, material=mat)
    f = np.zeros((sim.n_particles, 3))
    f[:, 0] = 0.01
    sim.external_forces = f
    sim.run(0.2, record_interval=0.05)
    return sim


SCENES = {
    "bounce": _bounce,
    "sheared_bed": _sheared_bed,
    "barrier_2d": _barrier_2d,
    "heightfield": _heightfield,
    "fluid": _fluid,
    "added_mid_run": _added_mid_run,
    "removed_mid_run": _removed_mid_run,
}
STATE = ("positions", "velocities", "spins")


def snapshot(sim) -> dict[str, np.ndarray]:
    """Final state, energy parts and the numeric variables of the results Dataset."""
    out = {k: np.asarray(getattr(sim, k)) for k in STATE}
    for key, val in sim.energy().items():
        out[f"energy.{key}"] = np.array(val)
    ds = sim.results()
    for name in sorted(ds.data_vars):
        vals = ds[name].values
        if np.issubdtype(vals.dtype, np.number):
            out[f"results.{name}"] = vals
    return out


def save(path: str) -> None:
    arrays = {}
    from runout.dem import Simulation

    for name, build in SCENES.items():
        if name == "removed_mid_run" and not (
            hasattr(Simulation, "remove_particles") and hasattr(Simulation, "external_forces")
        ):
            continue
        sim = build()
        for key, val in snapshot(sim).items():
            arrays[f"{name}/{key}"] = val
        print(f"{name}: {sim.n_particles} particles, {sim.n_steps} steps")
    np.savez(path, **arrays)


def compare(a_path: str, b_path: str, only: str | None) -> int:
    a = np.load(a_path)
    b = np.load(b_path)
    bad = 0
    for key in sorted(set(a.files) | set(b.files)):
        kind = key.split("/", 1)[1]
        if only == "state" and kind not in STATE:
            continue
        if key not in a.files or key not in b.files:
            # a new output (or one dropped): reported, not counted as a difference
            print(f"{key}: only in {'the first' if key in a.files else 'the second'}")
            continue
        x, y = a[key], b[key]
        if x.shape == y.shape and np.array_equal(x, y, equal_nan=True):
            print(f"{key}: identical")
            continue
        bad += 1
        if x.shape != y.shape:
            print(f"{key}: shapes differ {x.shape} vs {y.shape}")
        else:
            d = np.nanmax(np.abs(x - y)) if x.size else 0.0
            print(f"{key}: DIFFERENT, max |difference| {d:.3e}")
    print("all identical" if bad == 0 else f"{bad} arrays differ")
    return 1 if bad else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("save")
    s.add_argument("path")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--only", choices=["state"], default=None)
    args = parser.parse_args(argv)
    if args.cmd == "save":
        save(args.path)
        return 0
    return compare(args.a, args.b, args.only)


if __name__ == "__main__":
    sys.exit(main())
