"""Small scenes for the coupling tests: a channel on a slope, a bowl, an open slope."""

from __future__ import annotations

import math
import time

import numpy as np
from landlab import RasterModelGrid

from runout.depthavg import DepthAveragedFlow
from runout.rheology import Coulomb

DRY_BULK = 0.6 * 2650.0
"""The bulk density of dry grains at the zones' default solid fraction (kg/m³)."""


def channel(nx: int = 60, slope: float = 25.0, release=(10.0, 30.0), open_end: bool = True):
    """A 2 m grid sloping towards +x with side walls; 1 m released between x0 and x1."""
    grid = RasterModelGrid((12, nx), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = (2.0 * nx - x) * math.tan(math.radians(slope))
    z = z + np.where(np.abs(y - 11.0) > 8.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > release[0]) & (x < release[1]) & (np.abs(y - 11.0) < 6.0)] = 1.0
    grid.set_closed_boundaries_at_grid_edges(not open_end, True, True, True)
    return grid


def bowl(nx: int = 50):
    """A parabolic valley along x (closed edges); 1 m released on its west flank."""
    grid = RasterModelGrid((8, nx), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    xc = x.max() / 2.0
    z = 0.012 * (x - xc) ** 2 + np.where(np.abs(y - 7.0) > 5.0, 5.0, 0.0)
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > 6.0) & (x < 16.0) & (np.abs(y - 7.0) < 4.0)] = 0.6
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def box(x0: float, x1: float, y0: float = -1.0, y1: float = 100.0):
    """A rectangle as a polygon."""
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def coulomb_flow(grid, friction_angle: float = 20.0, **kwargs) -> DepthAveragedFlow:
    """The continuum with the dry grains' bulk density."""
    return DepthAveragedFlow(
        grid, Coulomb(friction_angle=friction_angle, density=DRY_BULK), **kwargs
    )


def open_slope(
    nx: int = 111,
    ny: int = 32,
    slope: float = 30.0,
    toe: float = 100.0,
    release=(10.0, 30.0),
    depth: float = 2.0,
):
    """A 2 m grid: a plane at ``slope`` down to x = ``toe``, then flat, wide enough that
    the flow reaches no edge (all closed); ``depth`` released 12 m wide in the middle."""
    grid = RasterModelGrid((ny, nx), xy_spacing=2.0)
    x, y = grid.x_of_node, grid.y_of_node
    z = np.maximum(toe - x, 0.0) * math.tan(math.radians(slope))
    grid.add_field("topographic__elevation", z, at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    h[(x > release[0]) & (x < release[1]) & (np.abs(y - (ny - 1.0)) < 6.0)] = depth
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def inflow_channel(
    inflow: float, drop: float, friction_angle: float, nx: int = 45, ramp: float = 16.0,
    closed_from: float | None = None,
) -> DepthAveragedFlow:  # fmt: skip
    """The continuum of :func:`wall_channel`: a 2 m wide channel (one row of 2 m cells
    between closed edges) whose first ``ramp`` m fall by ``drop`` m onto a level bed, a
    constant ``inflow`` (m³/s) entering at rest at x = 2 m, Coulomb ``friction_angle``;
    the nodes from x = ``closed_from`` on closed (a wall across the channel; none by
    default)."""
    grid = RasterModelGrid((3, nx), xy_spacing=2.0)
    x = grid.x_of_node
    grid.add_field("topographic__elevation", np.where(x < ramp, drop * (ramp - x) / ramp, 0.0),
                   at="node")  # fmt: skip
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    if closed_from is not None:
        grid.status_at_node[x >= closed_from] = grid.BC_NODE_IS_CLOSED
    flow = coulomb_flow(grid, friction_angle=friction_angle)
    core = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE
    flow.add_inflow(np.flatnonzero((x == 2.0) & core), [0.0, 1e3], [inflow, inflow])
    return flow


def wall_channel(
    inflow: float, drop: float, wall_x: float = 46.0, grain_diameter: float = 0.3,
    friction_angle: float = 0.25, nx: int = 45, ramp: float = 16.0,
    impact_speed: float | None = None,
):  # fmt: skip
    """A stream against a wall: a 2 m wide channel (one row of 2 m cells between closed
    edges) whose first ``ramp`` m fall by ``drop`` m onto a level bed, a constant
    ``inflow`` (m³/s) entering at rest at x = 2 m, and a zone from x = 29 m to
    ``wall_x + 5`` holding a wall across the channel at ``wall_x`` (its upstream face)
    and the channel's sides (planes at y = 1 and 3 m).

    The grains' contact law is the zone's default (:func:`default_grain_material` as the
    zone picks it when it wakes: contact and rolling friction ``tan φ``, the normal
    stiffness made for the static load and for an impact at the fastest continuum speed
    when it wakes, at least 5 m/s; about 6 m/s here, while the stream arrives at the wall
    at up to 8 m/s), or, given ``impact_speed`` (m/s), the same law made for an impact at
    that speed.

    Returns the :class:`~runout.coupling.CoupledFlow` and the channel's width (m).
    """
    from runout.coupling import CoupledFlow, Zone, default_grain_material
    from runout.dem import Box, Plane

    flow = inflow_channel(inflow, drop, friction_angle, nx=nx, ramp=ramp)
    wall = Box(center=(wall_x + 0.5, 2.0, 3.0), half_extents=(0.5, 1.0, 3.0))
    sides = [
        Plane(point=(wall_x - 10.0, 1.0, 0.0), normal=(0.0, 1.0, 0.0)),
        Plane(point=(wall_x - 10.0, 3.0, 0.0), normal=(0.0, -1.0, 0.0)),
    ]
    material = None
    if impact_speed is not None:
        mu = math.tan(math.radians(friction_angle))
        material = default_grain_material(
            grain_diameter, DRY_BULK, mu, impact_speed=impact_speed, grain_density=2650.0
        )
    zone = Zone(polygon=box(29.0, wall_x + 5.0, -1.0, 5.0), grain_diameter=grain_diameter,
                structures=[wall, *sides], material=material, name="wall")  # fmt: skip
    return CoupledFlow(flow, [zone]), 2.0


def measure_impact(
    coupled, t_end: float, width: float, interval: float = 0.25, ramp: float = 16.0
) -> dict:
    """Run a :func:`wall_channel` scene to ``t_end`` and measure the impact on its wall.

    Every ``interval`` s: the wall's mean force along x over the interval (from the
    impulse) and the profile along the channel of the thickness and the speed along x
    (the continuum's outside the zone, the zone's coarse-grained fields inside it). See
    :func:`analyse_impact` for the window and the measures; ``ramp`` is the length of
    the scene's ramp (the level bed starts there).
    """
    grid = coupled.grid
    status = np.asarray(grid.status_at_node)
    row = np.flatnonzero((status == grid.BC_NODE_IS_CORE) & (grid.y_of_node == 2.0))
    zone = coupled.zones[0]
    wall_x = float(zone.zone.structures[0].center[0]) - 0.5
    x = grid.x_of_node[row]
    keep = x < wall_x - 1.0  # the columns upstream of the wall's cell
    row, x = row[keep], x[keep]
    zone_x0 = float(grid.x_of_node[zone.cells.nodes].min())
    rec: list[tuple] = []

    def sample(model):
        force, _ = model.structure_forces()
        at = model.grid.at_node
        rec.append((model.time, float(force[0, 0]), at["flow__thickness"][row].tolist(),
                    at["flow__velocity_x"][row].tolist()))  # fmt: skip

    clock = time.process_time()
    coupled.run_until(t_end, output_interval=interval, callback=sample, stop_at_rest=False)
    cpu = time.process_time() - clock
    series = {"t": [r[0] for r in rec], "force": [r[1] for r in rec], "x": x.tolist(),
              "thickness": [r[2] for r in rec], "speed": [r[3] for r in rec]}  # fmt: skip
    try:
        out = analyse_impact(series, wall_x, zone_x0, ramp, width)
    except RuntimeError as err:
        err.series = series
        raise
    out.update(cpu_s=cpu, grains=int(zone.ledger.born),
               imbalance=float(coupled.mass_balance()["imbalance"]))  # fmt: skip
    return out


def analyse_impact(series: dict, wall_x: float, zone_x0: float, ramp: float, width: float) -> dict:
    """The steady window and its measures from the records of :func:`measure_impact`.

    At each record after the first contact with the wall:

    - the *disturbance* is the first column on the level bed, going downstream from its
      second column (``ramp + 2``), whose speed is more than 5 % below that column's: the
      reflected bore, or the zone's inlet, where the continuum climbs onto the grains'
      raised bed;
    - the *incoming stream* is the column just upstream of it (and outside the zone, whose
      first column holds the grains just born), at the same time: h and u there are
      those of the stream the bore meets (the stream on the level bed is steady over the
      window);
    - the *bore* is the upstream end of the deposit against the wall: the columns from
      the wall up slower than a third of the incoming u (continuum columns included).

    The *steady window* is the later half of the time from the first contact to the
    bore's reaching the zone's second column (beyond it the continuum's deposit stands
    against the grains' pile, and its thrust on the pile is not passed to the grains:
    the coupling raises the continuum's bed there instead) or to the disturbance's
    reaching the level bed's second column, whichever comes first. Over it: the mean
    force, the mean incoming h and u, the deposit's h₂ (mean over the columns between the
    bore and the wall) and the bore's speed c (least squares on its position).
    """
    x = np.asarray(series["x"])
    t = np.asarray(series["t"])
    fx = np.asarray(series["force"])
    hp = np.asarray(series["thickness"])
    up = np.asarray(series["speed"])
    hit = int(np.argmax(fx > 0.0))
    if fx[hit] <= 0.0:
        raise RuntimeError("the stream did not reach the wall")
    ref = int(np.argmin(np.abs(x - (ramp + 2.0))))
    last = int(np.flatnonzero(x < zone_x0)[-1])  # the last continuum column
    n = t.size
    probe = np.full(n, -1)
    bore = np.full(n, np.nan)
    for k in range(hit, n):
        slow = np.flatnonzero(up[k, ref:] < 0.95 * up[k, ref])
        probe[k] = min(ref + (slow[0] if slow.size else x.size - ref) - 1, last)
        if probe[k] < ref:
            continue
        rest = up[k] < up[k, probe[k]] / 3.0
        j = x.size
        while j > 0 and rest[j - 1]:
            j -= 1
        if j < x.size:
            bore[k] = x[j] - 0.5 * (x[1] - x[0])
    end = n
    for k in range(hit + 1, n):
        if probe[k] < ref or (not np.isnan(bore[k]) and bore[k] <= zone_x0 + 3.0):
            end = k
            break
    start = hit + (end - hit) // 2
    if end - start < 4:
        raise RuntimeError(f"the steady window is too short: {t[start]:g} … {t[end - 1]:g} s")
    win = np.arange(start, end)
    # interval k's force is the mean over (t[k-1], t[k]]: the window's impulse / duration
    f_mean = float(fx[start + 1 : end].mean())
    h = float(np.mean(hp[win, probe[win]]))
    u = float(np.mean(up[win, probe[win]]))
    ok = ~np.isnan(bore[win])
    dep = [hp[k, x >= bore[k]] for k in win if not np.isnan(bore[k])]
    c = -float(np.polyfit(t[win][ok], bore[win][ok], 1)[0]) if ok.sum() >= 3 else float("nan")
    return {
        "t_contact": float(t[hit]), "window": [float(t[start]), float(t[end - 1])],
        "probe_x": [float(x[probe[win].min()]), float(x[probe[win].max()])],
        "h": h, "u": u, "froude": u / math.sqrt(9.81 * h), "force": f_mean,
        "alpha": f_mean / (DRY_BULK * u**2 * h * width),
        "h2": float(np.mean(np.concatenate(dep))) if dep else float("nan"), "c": c,
        "series": {**series, "bore": [None if np.isnan(b) else float(b) for b in bore]},
    }  # fmt: skip
