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


def wall_channel(
    inflow: float, drop: float, wall_x: float = 46.0, grain_diameter: float = 0.3,
    friction_angle: float = 0.25, nx: int = 45, ramp: float = 16.0, stiffness: float = 1.0,
):  # fmt: skip
    """A stream against a wall: a 2 m wide channel (one row of 2 m cells between closed
    edges) whose first ``ramp`` m fall by ``drop`` m onto a level bed, a constant
    ``inflow`` (m³/s) entering at rest at x = 2 m, and a zone from x = 29 m to
    ``wall_x + 5`` holding a wall across the channel at ``wall_x`` (its upstream face)
    and the channel's sides (planes at y = 1 and 3 m).

    The grains' contact law is the zone's default (contact friction ``tan φ``) with its
    normal stiffness times ``stiffness``: the default is set by a static load, and a
    stream arriving faster than about 7 m/s presses the first grains into the wall by
    more than the DEM's overlap limit (a quarter of the radius).

    Returns the :class:`~runout.coupling.CoupledFlow` and the channel's width (m).
    """
    from runout.coupling import CoupledFlow, Zone, default_grain_material
    from runout.dem import Box, LinearSpringDashpot, Plane

    grid = RasterModelGrid((3, nx), xy_spacing=2.0)
    x = grid.x_of_node
    grid.add_field("topographic__elevation", np.where(x < ramp, drop * (ramp - x) / ramp, 0.0),
                   at="node")  # fmt: skip
    grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    flow = coulomb_flow(grid, friction_angle=friction_angle)
    core = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE
    flow.add_inflow(np.flatnonzero((x == 2.0) & core), [0.0, 1e3], [inflow, inflow])
    wall = Box(center=(wall_x + 0.5, 2.0, 3.0), half_extents=(0.5, 1.0, 3.0))
    sides = [
        Plane(point=(wall_x - 10.0, 1.0, 0.0), normal=(0.0, 1.0, 0.0)),
        Plane(point=(wall_x - 10.0, 3.0, 0.0), normal=(0.0, -1.0, 0.0)),
    ]
    mu = math.tan(math.radians(friction_angle))
    base = default_grain_material(grain_diameter, DRY_BULK, mu)
    material = LinearSpringDashpot.from_restitution(
        stiffness * base.normal_stiffness, 0.3, friction=mu, tangential_damping_ratio=0.3
    )
    zone = Zone(polygon=box(29.0, wall_x + 5.0, -1.0, 5.0), grain_diameter=grain_diameter,
                structures=[wall, *sides], material=material, name="wall")  # fmt: skip
    return CoupledFlow(flow, [zone]), 2.0


def measure_impact(coupled, t_end: float, width: float, interval: float = 0.25) -> dict:
    """Run a :func:`wall_channel` scene to ``t_end`` and measure the impact on its wall.

    Every ``interval`` s: the wall's mean force along x over the interval (from the
    impulse), the continuum's thickness and speed at x = 28 m (the cell just upstream of
    the zone) and the zone's coarse-grained thickness and speed along the channel.

    The bore is the upstream end of the deposit against the wall: the columns from the
    wall up slower than a third of the incoming u and thicker than 1.5 h. The *steady
    window* is the later half of the time from the first contact with the
    wall to the bore's reaching x = 33 m (two cells into the zone) or the incoming
    speed's changing by more than 4 % within 0.5 s (material pushed back into the
    continuum), whichever comes first. Over it: the mean force, the incoming h and u
    taken a travel time ``(x_bore − 28) / u`` earlier (the stream grows slowly while the
    inflow settles), the deposit's thickness h₂ (mean over the columns between the bore
    and the wall) and the bore's speed c (least squares on its position).
    """
    grid = coupled.grid
    x = grid.x_of_node
    core = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE
    upstream = np.flatnonzero((x == 28.0) & core)
    zone = coupled.zones[0]
    xz = x[zone.cells.nodes]
    wall_x = float(zone.zone.structures[0].center[0]) - 0.5
    cols = np.unique(xz[xz < wall_x - 1.0])
    rec: list[tuple] = []

    def sample(model):
        force, _ = model.structure_forces()
        at = model.grid.at_node
        h = float(at["flow__thickness"][upstream].mean())
        u = float(at["flow__velocity_x"][upstream].mean())
        hz = np.array([zone.thickness[xz == c].mean() for c in cols])
        uz = np.array([zone.velocity[xz == c, 0].mean() for c in cols])
        rec.append((model.time, float(force[0, 0]), h, u, hz, uz))

    clock = time.process_time()
    coupled.run_until(t_end, output_interval=interval, callback=sample, stop_at_rest=False)
    cpu = time.process_time() - clock
    series = {
        "t": [r[0] for r in rec], "force": [r[1] for r in rec], "h": [r[2] for r in rec],
        "u": [r[3] for r in rec], "columns": cols.tolist(),
        "thickness": [r[4].tolist() for r in rec], "speed": [r[5].tolist() for r in rec],
    }  # fmt: skip
    try:
        out = analyse_impact(series, wall_x, width, interval)
    except RuntimeError as err:
        err.series = series
        raise
    out.update(cpu_s=cpu, grains=int(zone.ledger.born),
               imbalance=float(coupled.mass_balance()["imbalance"]))  # fmt: skip
    return out


def analyse_impact(series: dict, wall_x: float, width: float, interval: float) -> dict:
    """The steady window and its measures from the records of :func:`measure_impact`."""
    cols = np.asarray(series["columns"])
    rec = list(zip(series["t"], series["force"], series["h"], series["u"],
                   map(np.asarray, series["thickness"]), map(np.asarray, series["speed"]),
                   strict=True))  # fmt: skip
    t = np.array([r[0] for r in rec])
    fx = np.array([r[1] for r in rec])
    h_in = np.array([r[2] for r in rec])
    u_in = np.array([r[3] for r in rec])
    hit = int(np.argmax(fx > 0.0))
    if fx[hit] <= 0.0:
        raise RuntimeError("the stream did not reach the wall")
    bore = np.full(t.size, np.nan)
    for k in range(hit, t.size):
        rest = (rec[k][5] < u_in[k] / 3.0) & (rec[k][4] > 1.5 * h_in[k])
        j = cols.size
        while j > 0 and rest[j - 1]:
            j -= 1
        if j < cols.size:
            bore[k] = cols[j] - 0.5 * (cols[1] - cols[0])
    end = t.size
    lag = round(0.5 / interval)
    for k in range(hit + 1, t.size):
        spill = k >= lag and abs(u_in[k] / u_in[k - lag] - 1.0) > 0.04
        if spill or (not np.isnan(bore[k]) and bore[k] <= 33.0):
            end = k
            break
    start = hit + (end - hit) // 2
    if end - start < 4:
        raise RuntimeError(f"the steady window is too short: {t[start]:g} … {t[end - 1]:g} s")
    win = slice(start, end)
    # interval k's force is the mean over (t[k-1], t[k]]: the window's impulse / duration
    f_mean = float(fx[start + 1 : end].mean())
    ok = ~np.isnan(bore[win])
    u0 = float(u_in[win].mean())
    front = float(np.mean(bore[win][ok])) if ok.any() else wall_x
    delay = (front - 28.0) / u0
    h = float(np.interp(t[win] - delay, t, h_in).mean())
    u = float(np.interp(t[win] - delay, t, u_in).mean())
    dep = []
    for k in range(start, end):
        if not np.isnan(bore[k]):
            dep.extend(rec[k][4][cols >= bore[k]].tolist())
    c = -float(np.polyfit(t[win][ok], bore[win][ok], 1)[0]) if ok.sum() >= 3 else float("nan")
    return {
        "t_contact": float(t[hit]), "window": [float(t[start]), float(t[end - 1])],
        "delay": delay, "h": h, "u": u, "froude": u / math.sqrt(9.81 * h), "force": f_mean,
        "alpha": f_mean / (DRY_BULK * u**2 * h * width),
        "h2": float(np.mean(dep)) if dep else float("nan"), "c": c,
        "series": {**series, "bore": [None if np.isnan(b) else float(b) for b in bore]},
    }  # fmt: skip
