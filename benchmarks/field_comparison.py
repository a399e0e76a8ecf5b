"""Final fields of a set of scenes, saved or compared bit for bit (refactor guard).

Runs each scene below at orders 1 and 2 on 1 and 2 Numba threads, and either saves the
final fields (thickness, velocities, peaks, arrival, deposit, mass balance) to an
``.npz`` file or compares them with one saved before, with ``np.array_equal``
(NaN equal to NaN). A refactor must leave every array identical; a fix that changes
results says which scenes move and by how much (the comparison prints the largest
difference of each field that changed).

Usage::

    python benchmarks/field_comparison.py save before.npz
    python benchmarks/field_comparison.py compare before.npz

To compare against an older commit, run ``save`` with that commit's package first on
``PYTHONPATH`` (e.g. a ``git worktree``), then ``compare`` with this one.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from landlab import RasterModelGrid

FIELDS = (
    "flow__thickness",
    "flow__velocity_x",
    "flow__velocity_y",
    "flow__thickness_max",
    "flow__speed_max",
    "flow__pressure_max",
    "flow__arrival_time",
    "deposit__thickness",
)


def _slope_grid(shape, spacing, slope_x, boundaries):
    grid = RasterModelGrid(shape, xy_spacing=spacing)
    grid.add_field(
        "topographic__elevation", -math.tan(math.radians(slope_x)) * grid.x_of_node, at="node"
    )
    grid.add_zeros("flow__thickness", at="node")
    if boundaries == "closed":
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    elif boundaries == "open_x":
        grid.set_closed_boundaries_at_grid_edges(False, True, False, True)
    elif boundaries == "looped_y":
        grid.set_looped_boundaries(True, False)
        status = np.array(grid.status_at_node).reshape(grid.shape)
        for col in (0, -1):
            status[:, col][status[:, col] == grid.BC_NODE_IS_FIXED_VALUE] = grid.BC_NODE_IS_CLOSED
        grid.status_at_node = status.ravel()
    return grid


def _bumpy(grid, seed=3):
    rng = np.random.default_rng(seed)
    z = grid.at_node["topographic__elevation"]
    for _ in range(8):
        cx, cy = rng.uniform(0, grid.x_of_node.max()), rng.uniform(0, grid.y_of_node.max())
        z += rng.uniform(-0.6, 0.6) * np.exp(
            -((grid.x_of_node - cx) ** 2 + (grid.y_of_node - cy) ** 2) / 9.0
        )


def scenes():
    """(name, grid builder, rheology, component keywords, run time) of each scene."""
    from runout.rheology import Bingham, Coulomb, Frictionless, Voellmy

    def slide(boundaries, erodible=False):
        def build():
            grid = _slope_grid((24, 60), 1.0, 20.0, boundaries)
            _bumpy(grid)
            core = grid.status_at_node == grid.BC_NODE_IS_CORE
            box = (grid.x_of_node > 5) & (grid.x_of_node < 15)
            box &= (grid.y_of_node > 6) & (grid.y_of_node < 17)
            grid.at_node["flow__thickness"][core & box] = 1.0
            if erodible:
                grid.add_ones("erodible__thickness", at="node")
            return grid

        return build

    def dam_break():
        grid = _slope_grid((5, 200), 0.5, 0.0, "closed")
        core = grid.status_at_node == grid.BC_NODE_IS_CORE
        grid.at_node["flow__thickness"][core & (grid.x_of_node < 40)] = 1.0
        return grid

    def looped_channel():
        # looped in y, walls at the x ends: the looped edges meet the walls
        grid = _slope_grid((12, 20), 1.0, 10.0, "looped_y")
        core = grid.status_at_node == grid.BC_NODE_IS_CORE
        grid.at_node["flow__thickness"][core & (grid.x_of_node < 15)] = 0.5
        return grid

    def pond_and_slide():
        # a 20 m pond at rest in a pit beside a slide that stops on a flat bed: the
        # tail's steps are set by what still moves (deposits sealed at rest)
        from runout.depthavg import bed_surface_area

        grid = RasterModelGrid((24, 100), xy_spacing=1.0)
        x, y = grid.x_of_node, grid.y_of_node
        z = -math.tan(math.radians(35.0)) * np.clip(x - 40.0, 0.0, 30.0)
        pit = (x > 4) & (x < 32) & (y > 4) & (y < 20)
        z[pit] = -20.0
        grid.add_field("topographic__elevation", z, at="node")
        h = grid.add_zeros("flow__thickness", at="node")
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
        h[pit] = 20.0 * bed_surface_area(grid)[pit] / (grid.dx * grid.dy)
        h[(x > 42) & (x < 50) & (y > 6) & (y < 18)] = 0.5
        return grid

    return [
        ("sealed_pond", pond_and_slide, Coulomb(friction_angle=25.0), {}, 20.0),
        ("uniform_looped_y", looped_channel, Voellmy(friction_coefficient=0.05,
                                                     turbulence_coefficient=500), {}, 3.0),
        ("voellmy_closed", slide("closed"), Voellmy(friction_coefficient=0.2,
                                                    turbulence_coefficient=500), {}, 6.0),
        ("coulomb_open_x", slide("open_x"), Coulomb(friction_angle=22.0), {}, 6.0),
        ("bingham_closed", slide("closed"), Bingham(yield_stress=400.0, viscosity=300.0), {},
         6.0),
        ("voellmy_looped_y", slide("looped_y"), Voellmy(friction_coefficient=0.2,
                                                        turbulence_coefficient=500), {}, 6.0),
        ("entrainment_open_x", slide("open_x", erodible=True),
         Voellmy(friction_coefficient=0.2, turbulence_coefficient=500),
         {"entrainment_coefficient": 0.01}, 6.0),
        ("ritter_frictionless", dam_break, Frictionless(), {}, 4.0),
    ]  # fmt: skip


def run_all() -> dict[str, np.ndarray]:
    from runout.depthavg import DepthAveragedFlow

    out: dict[str, np.ndarray] = {}
    for name, build, rheology, keywords, t_end in scenes():
        for order in (1, 2):
            for threads in (1, 2):
                grid = build()
                flow = DepthAveragedFlow(grid, rheology, order=order, threads=threads, **keywords)
                flow.run_until(t_end)
                key = f"{name}/order{order}/threads{threads}"
                for field in FIELDS:
                    out[f"{key}/{field}"] = np.array(grid.at_node[field])
                for entry, value in flow.mass_balance().items():
                    out[f"{key}/mass_balance/{entry}"] = np.array(value)
                out[f"{key}/time_steps"] = np.array([flow.time, flow.steps])
    return out


def compare(saved: dict[str, np.ndarray], now: dict[str, np.ndarray]) -> int:
    changed = 0
    for key in sorted(set(saved) | set(now)):
        if key not in saved or key not in now:
            print(f"only in {'the saved' if key in saved else 'this'} run: {key}")
            # a new entry of the mass balance is not a changed result
            changed += 0 if (key in now and "/mass_balance/" in key) else 1
            continue
        a, b = saved[key], now[key]
        if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
            diff = np.nanmax(np.abs(a - b)) if a.shape == b.shape else math.nan
            print(f"changed: {key}  (largest difference {diff:.3g})")
            changed += 1
    print(f"{len(now)} arrays, {changed} changed")
    return changed


def main(argv: list[str], run=None, usage: str | None = None) -> int:
    """``save FILE`` or ``compare FILE`` with the arrays of ``run()`` (default
    :func:`run_all`; the other comparison scripts pass theirs)."""
    if len(argv) != 2 or argv[0] not in ("save", "compare"):
        print(usage or __doc__)
        return 2
    fields = (run or run_all)()
    if argv[0] == "save":
        np.savez_compressed(argv[1], **fields)
        print(f"saved {len(fields)} arrays to {argv[1]}")
        return 0
    with np.load(argv[1]) as saved:
        return 1 if compare(dict(saved), fields) else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
