"""Check dam in a DEM zone: retention against the geometric storage, overflow against the
ledger, the cost of each component, and the cost of a zone that never wakes.

The scene is ``runout/scene/scenes/check_dam_coupled.toml`` (600 m³ through a 15°
channel against a 4 m dam held in a DEM zone), run twice from the scene runner: coupled
(the dam a DEM wall, the zone's terrain carved) and continuum only
(``dem.enabled=false``: the dam part of the terrain). Measured at the end of the coupled
run:

* *retained*: the bulk volume upstream of the dam's upstream face (grains by centre, the
  pending material and the continuum by node);
* the deposit's surface angle, from the grains: the top of the grains in 1 m bins along
  the channel, fitted by a line where the deposit is at least two grains deep, from 2 m
  past the zone's upstream edge (the pile where the grains are born) to a metre before
  the dam's face (also given: the fit with the inlet); for the continuum alone, from its
  surface along the centreline;
* the *geometric storage* behind the dam at that angle: the volume between the DEM's bed
  (the terrain with the dam carved out, triangulated as the DEM sees it), the dam's
  upstream face and a plane through the crest's upstream edge rising upstream at the
  angle, integrated on a 5 cm lattice over the whole width of the terrain;
* the *overflow*: everything downstream of the dam's downstream face, plus what left the
  domain, against ``inflow − retained − on the crest`` from the coupled ledger
  (:meth:`runout.coupling.CoupledFlow.mass_balance`).

Costs: :attr:`CoupledFlow.timings` (continuum, DEM, exchange), compilation excluded (a
small coupled scene runs first in the same process), with the grains over time; the
exchange's overhead as a percentage of the DEM's time (target ≤ 5 %).

Dormant zone: the same scene with its zone moved where the flow never goes (beside the
channel, and past the runout) against ``dem.enabled=false``, one Numba thread,
interleaved, best of ``--repeats``, wall and CPU time, with the continuum stepped as
:meth:`CoupledFlow._dormant_steps` allows and one step per call; target ≤ 1 %.

Run from the repository root::

    python benchmarks/coupling_check_dam.py                 # about 15 min
    python benchmarks/coupling_check_dam.py --end-time 60   # a shorter look
    python benchmarks/coupling_check_dam.py --work DIR --reanalyse  # measure again
    python benchmarks/coupling_check_dam.py --dormant-only  # only the dormant zones

Results: ``benchmarks/results/coupling_check_dam.json`` and ``.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import runout  # noqa: E402
from runout.coupling._insertion import bed_height  # noqa: E402
from runout.coupling.zone import carved_elevation  # noqa: E402
from runout.scene.runner import prepare, run_prepared  # noqa: E402

SCENE = ROOT / "runout" / "scene" / "scenes" / "check_dam_coupled.toml"
WARMUP = ROOT / "tests" / "coupling" / "check_dam_small.toml"
RESULTS = Path(__file__).parent / "results"
LATTICE = 0.05
"""Spacing (m) of the lattice on which the geometric storage is integrated."""


# -- running ------------------------------------------------------------------------------
def run_scene(scene: Path, output: Path, overrides: list[str]) -> dict:
    """Run a scene from the scene runner; the model, its history and the result.

    Returns a dict with ``model`` (the :class:`CoupledFlow` or the continuum), ``history``
    (per snapshot: time, wall, grains, timings), ``wall`` (s) and ``result`` (the
    xarray dataset).
    """
    state: dict = {"history": []}
    start = time.perf_counter()

    def record(model) -> None:
        row = {"time": float(model.time), "wall": time.perf_counter() - start}
        zones = getattr(model, "zones", None)
        if zones:
            sim = zones[0].sim
            row["particles"] = 0 if sim is None else int(sim.positions.shape[0])
            row["pending"] = zones[0].pending_volume()
            row["timings"] = dict(model.timings)
        state["history"].append(row)
        state["model"] = model

    result = runout.run(scene, output, overrides=overrides, callback=record)
    state["wall"] = time.perf_counter() - start
    state["result"] = result
    return state


def node_volumes(flow) -> np.ndarray:
    """The continuum's volume (m³) at each node (zero off the core)."""
    from runout.depthavg._layout import PAD

    nr, nc = flow.grid.shape
    V = flow._state[0][PAD : PAD + nr, PAD : PAD + nc]
    core = np.asarray(flow.grid.status_at_node).reshape(nr, nc) == flow.grid.BC_NODE_IS_CORE
    return (np.where(core, V, 0.0) * flow.grid.dx * flow.grid.dy).ravel()


# -- measures -----------------------------------------------------------------------------
def dam_geometry(scene: Path) -> dict:
    """The dam's faces and crest, the DEM's bed (the terrain with the dam carved), the
    terrain with the dam, and the zone's upstream edge, from the scene."""
    from runout.coupling.scene import zones_from_config

    prepared = prepare(scene, output=Path(tempfile.mkdtemp()) / "x.nc")
    grid = prepared.terrain.grid
    zone = zones_from_config(prepared.scene.dem, grid)[0]
    dam = zone.structures[0]
    c, he = np.asarray(dam.center, float), np.asarray(dam.half_extents, float)
    bed = carved_elevation(grid, zone.structures, zone.carve_margin).reshape(grid.shape)
    x0, y0 = float(grid.x_of_node[0]), float(grid.y_of_node[0])
    spacing = (float(grid.dx), float(grid.dy))
    terrain = np.asarray(grid.at_node["topographic__elevation"], float).reshape(grid.shape)
    cells = zone.place(grid)
    params = prepared.scene.terrain.parameters
    on_dam = (np.abs(grid.y_of_node) < 0.5) & (np.abs(grid.x_of_node - c[0]) <= he[0])
    terrain_crest = float(np.asarray(grid.at_node["topographic__elevation"])[on_dam].max())
    return {
        "face": float(c[0] - he[0]),
        "back": float(c[0] + he[0]),
        "crest": float(c[2] + he[2]),
        "terrain_crest": terrain_crest,
        "bed": (bed, x0, y0, *spacing),
        "terrain": (terrain, x0, y0, *spacing),
        "y_range": (float(grid.y_of_node.min()), float(grid.y_of_node.max())),
        "x_min": float(grid.x_of_node.min()),
        "zone_start": float(grid.x_of_node[cells.nodes].min()),
        "half_width": 0.5 * float(params.get("channel_width", 10.0)),
        "dam_height": float(2.0 * he[2]),
    }


def surface_angle(x, top, geo: dict, min_depth: float, skip_inlet: float) -> dict:
    """The deposit's surface angle (degrees): a line fitted to the surface's top in 1 m
    bins along the channel (``x``, ``top`` of the grains or of the continuum) where the
    deposit is at least ``min_depth`` deep, upstream of the dam's face less a metre and
    ``skip_inlet`` metres downstream of the zone's upstream edge (the births' pile)."""
    bins = np.arange(math.floor(x.min()), geo["face"], 1.0)
    xs, zs, depth = [], [], []
    for b in bins:
        m = (x >= b) & (x < b + 1.0)
        if not m.any():
            continue
        zt = float(top[m].max())
        xs.append(b + 0.5)
        zs.append(zt)
        depth.append(zt - float(bed_height(*geo["bed"], b + 0.5, 0.0)))
    xs, zs, depth = np.array(xs), np.array(zs), np.array(depth)
    fit = (depth >= min_depth) & (xs < geo["face"] - 1.0) & (xs > geo["zone_start"] + skip_inlet)
    slope, icpt = np.polyfit(xs[fit], zs[fit], 1)
    resid = zs[fit] - (slope * xs[fit] + icpt)
    return {
        "angle_deg": float(math.degrees(math.atan(-slope))),
        "fit_x": [float(xs[fit].min()), float(xs[fit].max())],
        "fit_rms_m": float(np.sqrt(np.mean(resid**2))),
        "profile_x": xs.tolist(),
        "profile_top": zs.tolist(),
        "profile_depth": depth.tolist(),
        "crest_height_above_bed_at_face": float(
            geo["crest"] - bed_height(*geo["bed"], geo["face"], 0.0)
        ),
    }


def grain_tops(positions, radii, geo: dict):
    """``x`` and top of the grains in the channel upstream of the dam's face."""
    m = (np.abs(positions[:, 1]) < geo["half_width"]) & (positions[:, 0] < geo["face"])
    return positions[m, 0], positions[m, 2] + radii[m]


def continuum_tops(result, geo: dict):
    """``x`` and surface (terrain + deposit) of the continuum-only run's centreline."""
    d = result["deposit__thickness"].fillna(0.0).sel(y=0.0)
    z = result["topographic__elevation"].sel(y=0.0)
    x = d["x"].values
    wet = (d.values > 0.0) & (x < geo["face"])
    return x[wet], (z.values + d.values)[wet]


def geometric_storage(geo: dict, angle_deg: float, bed: str = "bed") -> dict:
    """Volume (m³) between the DEM's bed (or ``bed="terrain"``: the terrain with the dam),
    the dam's upstream face and a plane through the crest's upstream edge rising upstream
    at ``angle_deg`` (through the DEM wall's top, or the terrain's crest), integrated on a
    lattice. Infinite at or above the bed's angle when
    the plane never meets the bed within the terrain."""
    h = LATTICE
    y0, y1 = geo["y_range"]
    xs = np.arange(geo["x_min"] + 0.5 * h, geo["face"], h)
    ys = np.arange(y0 + 0.5 * h, y1, h)
    X, Y = np.meshgrid(xs, ys)
    crest = geo["crest"] if bed == "bed" else geo["terrain_crest"]
    surface = crest + (geo["face"] - X) * math.tan(math.radians(angle_deg))
    depth = np.clip(surface - bed_height(*geo[bed], X, Y), 0.0, None)
    wet = depth > 0.0
    return {
        "volume_m3": float(depth.sum() * h * h),
        "upstream_end_x": float(X[wet].min()) if wet.any() else float("nan"),
    }


def end_state(model) -> dict:
    """The arrays of a run's end the measures need: each store's positions (x) and bulk
    volumes, the grains, the balance."""
    flow = getattr(model, "flow", model)
    x = np.asarray(flow.grid.x_of_node)
    state = {"continuum_x": x, "continuum_volume": node_volumes(flow)}
    zones = getattr(model, "zones", [])
    if zones and zones[0].sim is not None:
        zr = zones[0]
        sim = zr.sim
        state.update(
            pending_x=x[zr.cells.nodes],
            pending_volume=zr.pend_v.copy(),
            positions=sim.positions,
            velocities=sim.velocities,
            radii=sim.radii,
            grain_volume=sim.masses / zr.bulk_density,
        )
    balance = {k: float(v) for k, v in model.mass_balance().items()}
    return {"arrays": state, "balance": balance}


def volumes_by_reach(state: dict, geo: dict) -> dict:
    """Bulk volume (m³) upstream of the dam's face, on the crest and downstream of it,
    of the grains (by centre), the pending material and the continuum (by node); with
    what left the domain."""
    arr = state["arrays"]
    stores = {"continuum": (arr["continuum_x"], arr["continuum_volume"])}
    if "positions" in arr:
        stores["pending"] = (arr["pending_x"], arr["pending_volume"])
        stores["grains"] = (arr["positions"][:, 0], arr["grain_volume"])
    out: dict = {}
    for name, (px, vol) in stores.items():
        out[name] = {
            "upstream": float(vol[px < geo["face"]].sum()),
            "crest": float(vol[(px >= geo["face"]) & (px < geo["back"])].sum()),
            "downstream": float(vol[px >= geo["back"]].sum()),
        }
    balance = state["balance"]
    out["outflow"] = float(balance["outflow"] + balance.get("zone_outflow", 0.0))
    out["retained"] = sum(v["upstream"] for k, v in out.items() if k in stores)
    out["crest"] = sum(v["crest"] for k, v in out.items() if k in stores)
    out["overflow"] = sum(v["downstream"] for k, v in out.items() if k in stores) + out["outflow"]
    return out


# -- the dormant zone ------------------------------------------------------------------------
DORMANT_ZONES = {
    "on the bank": [[100.0, 14.0], [150.0, 14.0], [150.0, 19.0], [100.0, 19.0]],
    "past the runout": [[260.0, -20.0], [290.0, -20.0], [290.0, 20.0], [260.0, 20.0]],
}
"""Zones the flow of the check-dam scene never reaches: beside the channel (its margin
five cells from the flow) and downstream of the farthest deposit (x = 227 m)."""


def dormant_ratio(repeats: int, end_time: float) -> dict:
    """Wall and CPU time of the scene with a never-reached zone over the continuum alone
    (one Numba thread, interleaved, best of ``repeats``).

    Also timed: the zone with the continuum stepped one step per call while it sleeps
    (as before :meth:`CoupledFlow._dormant_steps`), the same run otherwise.
    """
    from runout.coupling import CoupledFlow

    text = SCENE.read_text()
    head = text.partition("[[dem.zones.structures]]")[0]
    head = head.replace("end_time = 120.0", f"end_time = {end_time}")
    tmp = Path(tempfile.mkdtemp())
    scenes = {}
    for name, poly in DORMANT_ZONES.items():
        scenes[name] = tmp / f"dormant_{len(scenes)}.toml"
        scenes[name].write_text(re.sub(r"(?m)^polygon = .*$", f"polygon = {poly}", head))
    batched = CoupledFlow._dormant_steps
    calls = [0]

    def counted(self) -> int:
        calls[0] += 1
        return batched(self)

    def single(self) -> int:
        calls[0] += 1
        return 1

    def once(scene: Path, overrides: list[str], one_step: bool) -> tuple[float, float, int, int]:
        prepared = prepare(scene, output=tmp / "dormant.nc", overrides=overrides)
        CoupledFlow._dormant_steps = single if one_step else counted
        calls[0] = 0
        try:
            t, c = time.perf_counter(), time.process_time()
            summary = run_prepared(prepared, progress=False)
            wall, cpu = time.perf_counter() - t, time.process_time() - c
            return wall, cpu, int(summary.steps), calls[0]
        finally:
            CoupledFlow._dormant_steps = batched

    first = next(iter(scenes.values()))
    one = ["run.threads=1"]  # one thread: the CPU time is the work done
    cases = {"continuum": (first, [*one, "dem.enabled=false"], False)}
    for name, path in scenes.items():
        cases[f"zone {name}"] = (path, one, False)
        cases[f"zone {name}, one step per call"] = (path, one, True)
    for case in cases.values():
        once(*case)  # compile, open the caches
    best = {k: math.inf for k in cases}
    best_cpu = {k: math.inf for k in cases}
    steps, n_calls = {}, {}
    for _ in range(repeats):
        for name, case in cases.items():
            wall, cpu, steps[name], n_calls[name] = once(*case)
            best[name] = min(best[name], wall)
            best_cpu[name] = min(best_cpu[name], cpu)
    overhead = {
        name: {
            "wall_percent": 100.0 * (best[name] / best["continuum"] - 1.0),
            "cpu_percent": 100.0 * (best_cpu[name] / best_cpu["continuum"] - 1.0),
        }
        for name in cases
        if name != "continuum"
    }
    return {
        "end_time_s": end_time,
        "repeats": repeats,
        "zones": DORMANT_ZONES,
        "best_wall_s": best,
        "best_cpu_s": best_cpu,
        "steps": steps,
        "continuum_calls_while_dormant": n_calls,
        "overhead": overhead,
        "target_percent": 1.0,
    }


# -- figure --------------------------------------------------------------------------------
def figure(path: Path, rc, ra, positions, geo: dict, angle: dict) -> None:
    """Deposits along the channel and in plan, the force on the dam, the grains; ``rc``
    and ``ra`` the coupled and the continuum-only results."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    half = geo["half_width"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    ax = axes[0, 0]
    x = ra["x"].values
    zt = ra["topographic__elevation"].sel(y=0.0).values
    zc = rc["topographic__elevation"].sel(y=0.0).values
    bed = geo["bed"]
    zdem = bed_height(*bed, x, np.zeros_like(x))
    lo, hi = geo["face"] - 50.0, geo["back"] + 40.0
    sel = (x > lo) & (x < hi)
    ax.plot(x[sel], zt[sel], "k-", lw=1, label="terrain (dam in it: continuum only)")
    ax.plot(x[sel], zdem[sel], "k:", lw=1, label="DEM bed (dam carved)")
    da = ra["deposit__thickness"].fillna(0.0).sel(y=0.0).values
    dc = rc["deposit__thickness"].fillna(0.0).sel(y=0.0).values
    ax.plot(x[sel], (zt + da)[sel], "C0-", label="deposit, continuum only")
    ax.plot(x[sel], (zc + dc)[sel], "C1-", label="deposit, coupled (coarse-grained)")
    p = positions
    m = np.abs(p[:, 1]) < half
    ax.plot(p[m, 0], p[m, 2], ",", color="0.35", label="grain centres (channel)")
    xf = np.linspace(angle["fit_x"][0], geo["face"], 20)
    ax.plot(
        xf,
        geo["crest"] + (geo["face"] - xf) * math.tan(math.radians(angle["angle_deg"])),
        "C3--",
        label=f"plane at {angle['angle_deg']:.1f}° through the crest",
    )
    ax.add_patch(
        plt.Rectangle(
            (geo["face"], geo["crest"] - geo["dam_height"]),
            geo["back"] - geo["face"],
            geo["dam_height"],
            color="0.6",
        )
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("elevation (m)")
    ax.set_title("along the channel (y = 0)")
    ax.legend(fontsize=7)
    for ax, res, title in (
        (axes[0, 1], ra, "deposit, continuum only"),
        (axes[1, 0], rc, "deposit, coupled"),
    ):
        d = res["deposit__thickness"].fillna(0.0).sel(x=slice(lo, hi))
        im = ax.pcolormesh(d["x"], d["y"], d.values, vmin=0.0, vmax=4.0, cmap="viridis")
        ax.axvline(geo["face"], color="w", lw=0.8)
        ax.axvline(geo["back"], color="w", lw=0.8)
        ax.set_title(title)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.colorbar(im, ax=ax, label="deposit thickness (m)", shrink=0.8)
    ax = axes[1, 1]
    t = rc["time"].values
    f = rc["structure__force"].isel(structure=0).values / 1e3
    peak = rc["structure__force_peak"].isel(structure=0).values / 1e3
    ax.plot(t, f[:, 0], "C0-", label="mean force along x (kN)")
    ax.plot(t, peak, "C3:", label="peak |force| in the interval (kN)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force on the dam (kN)")
    ax.legend(loc="upper left", fontsize=7)
    tw = ax.twinx()
    tw.plot(t, rc["zone__particles"].isel(zone=0).values, "k--", lw=0.8)
    tw.set_ylabel("grains in the zone (dashed)")
    ax.set_title("force on the dam, grains")
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- main ----------------------------------------------------------------------------------
def run_all(scene: Path, work: Path, end_time: float | None) -> None:
    """The warm-up, the coupled and the continuum-only runs into ``work``: their result
    files, ``state.npz`` (the end states' arrays) and ``state.json`` (timings, grains
    over time, ledger, balances)."""
    over = [] if end_time is None else [f"run.end_time={end_time}"]
    t = time.perf_counter()
    run_scene(WARMUP, work / "warmup.nc", ["run.end_time=6"])  # compile outside the timings
    warmup = time.perf_counter() - t
    coupled = run_scene(scene, work / "coupled.nc", over)
    alone = run_scene(scene, work / "continuum.nc", [*over, "dem.enabled=false"])
    model = coupled["model"]
    zr = model.zones[0]
    sc, sa = end_state(model), end_state(alone["model"])
    arrays = dict(sc["arrays"])
    arrays.update({f"alone_{k}": v for k, v in sa["arrays"].items()})
    np.savez(work / "state.npz", **arrays)
    info = {
        "balance": sc["balance"],
        "alone_balance": sa["balance"],
        "ledger": {
            k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in vars(zr.ledger).items()
        },
        "timings": dict(model.timings),
        "coupled_wall_s": coupled["wall"],
        "continuum_only_wall_s": alone["wall"],
        "history": [
            {k: r[k] for k in ("time", "wall", "particles", "pending", "timings") if k in r}
            for r in coupled["history"]
        ],
        "warmup_s": warmup,
        "dem_dt_s": float(zr.sim.dt) if zr.sim is not None else None,
        "continuum_steps": int(model.steps),
        "continuum_only_steps": int(alone["model"].steps),
        "diameter": float(np.max(zr.sizes)),
        "end_time_s": float(model.time),
    }
    (work / "state.json").write_text(json.dumps(info, indent=1, default=float))


def bed_angle(xs, geo: dict) -> float:
    """The DEM bed's angle (degrees) along the channel's centreline over ``xs``."""
    zs = [float(bed_height(*geo["bed"], x, 0.0)) for x in xs]
    return float(math.degrees(math.atan(-np.polyfit(xs, zs, 1)[0])))


def analyse(scene: Path, work: Path) -> dict:
    """The measures of the runs in ``work`` (see the module's docstring)."""
    info = json.loads((work / "state.json").read_text())
    npz = np.load(work / "state.npz")
    arrays = {k: npz[k] for k in npz.files}
    sc = {"arrays": {k: v for k, v in arrays.items() if not k.startswith("alone_")},
          "balance": info["balance"]}  # fmt: skip
    sa = {"arrays": {k[6:]: v for k, v in arrays.items() if k.startswith("alone_")},
          "balance": info["alone_balance"]}  # fmt: skip
    geo = dam_geometry(scene)
    d = info["diameter"]
    gx, gtop = grain_tops(sc["arrays"]["positions"], sc["arrays"]["radii"], geo)
    angle = surface_angle(gx, gtop, geo, 2.0 * d, 2.0)
    angle_all = surface_angle(gx, gtop, geo, 2.0 * d, -1.0)
    storage = geometric_storage(geo, angle["angle_deg"])
    reach_c, reach_a = volumes_by_reach(sc, geo), volumes_by_reach(sa, geo)
    inflow = info["balance"]["inflow"]
    rc, ra = runout.open_result(work / "coupled.nc"), runout.open_result(work / "continuum.nc")
    cx, ctop = continuum_tops(ra, geo)
    angle_a = surface_angle(cx, ctop, geo, 0.5, -1e9)
    storage_a = geometric_storage(geo, angle_a["angle_deg"], bed="terrain")
    retention = {
        "retained_m3": reach_c["retained"],
        "geometric_storage_m3": storage["volume_m3"],
        "storage_upstream_end_x": storage["upstream_end_x"],
        "relative_difference": reach_c["retained"] / storage["volume_m3"] - 1.0,
        "target": 0.15,
        "angle": angle,
        "angle_with_the_inlet": {k: v for k, v in angle_all.items() if not k.startswith("prof")},
        "bed_angle_deg": bed_angle(angle["profile_x"], geo),
        "on_crest_m3": reach_c["crest"],
        "overflow_m3": reach_c["overflow"],
        "inflow_m3": inflow,
        "inflow_minus_retained_minus_crest_m3": inflow - reach_c["retained"] - reach_c["crest"],
        "imbalance_m3": info["balance"]["imbalance"],
        "by_store": {k: reach_c[k] for k in ("grains", "pending", "continuum")},
        "outflow_m3": reach_c["outflow"],
        "ledger": info["ledger"],
        "continuum_only": {
            "retained_m3": reach_a["retained"],
            "crest_m3": reach_a["crest"],
            "overflow_m3": reach_a["overflow"],
            "angle": {k: v for k, v in angle_a.items() if not k.startswith("prof")},
            "geometric_storage_m3": storage_a["volume_m3"],
            "storage_upstream_end_x": storage_a["upstream_end_x"],
            "retained_in_the_storage_reach_m3": float(
                sa["arrays"]["continuum_volume"][
                    (sa["arrays"]["continuum_x"] < geo["face"])
                    & (sa["arrays"]["continuum_x"] >= storage_a["upstream_end_x"])
                ].sum()
            ),
        },
    }
    tim = info["timings"]
    hist = info["history"]
    cost = {
        "seconds": tim,
        "coupled_wall_s": info["coupled_wall_s"],
        "continuum_only_wall_s": info["continuum_only_wall_s"],
        "exchange_percent_of_dem": 100.0 * tim["exchange"] / tim["dem"] if tim["dem"] else None,
        "target_percent": 5.0,
        "peak_particles": max(r.get("particles", 0) for r in hist),
        "final_particles": int(sc["arrays"]["positions"].shape[0]),
        "history": hist,
        "warmup_s": info["warmup_s"],
        "dem_dt_s": info["dem_dt_s"],
        "continuum_steps": info["continuum_steps"],
        "continuum_only_steps": info["continuum_only_steps"],
        "structure_force_peak_N": float(rc["structure__force_peak"].max()),
    }
    out = {
        "meta": {
            "scene": str(scene.relative_to(ROOT)) if scene.is_relative_to(ROOT) else str(scene),
            "end_time_s": info["end_time_s"],
            "python": platform.python_version(),
            "machine": platform.machine(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        },
        "retention": retention,
        "cost": cost,
    }
    figure(RESULTS / "coupling_check_dam.png", rc, ra, sc["arrays"]["positions"], geo, angle)
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--end-time", type=float, default=None, help="shorten the run (s)")
    ap.add_argument("--repeats", type=int, default=3, help="dormant-zone timing repeats")
    ap.add_argument("--skip-dormant", action="store_true")
    ap.add_argument("--scene", type=Path, default=SCENE, help="another check-dam scene")
    ap.add_argument("--work", type=Path, default=None, help="folder for the runs' files")
    ap.add_argument("--reanalyse", action="store_true", help="measure the runs already in --work")
    ap.add_argument(
        "--dormant-only", action="store_true", help="time the dormant zone into the JSON"
    )
    args = ap.parse_args(argv)
    path = RESULTS / "coupling_check_dam.json"
    RESULTS.mkdir(exist_ok=True)
    old = json.loads(path.read_text()) if path.exists() else {}
    if args.dormant_only:
        old["dormant"] = dormant_ratio(args.repeats, 120.0)
        path.write_text(json.dumps(old, indent=1, default=float))
        print_table(old)
        return old
    scene = args.scene.resolve()
    work = args.work or Path(tempfile.mkdtemp())
    work.mkdir(parents=True, exist_ok=True)
    if not args.reanalyse:
        run_all(scene, work, args.end_time)
    out = analyse(scene, work)
    if not args.skip_dormant and not args.reanalyse:
        out["dormant"] = dormant_ratio(args.repeats, 120.0)
    elif "dormant" in old:
        out["dormant"] = old["dormant"]
    path.write_text(json.dumps(out, indent=1, default=float))
    print_table(out)
    return out


def print_table(out: dict) -> None:
    """The retention and the costs, as text."""
    d = out.get("dormant")
    if d:
        base = d["best_wall_s"]["continuum"]
        print(f"dormant zones against the continuum alone ({base:.3f} s, best of {d['repeats']}):")
        for name, o in d["overhead"].items():
            print(
                f"  {name:<40s} {o['wall_percent']:+6.2f} % wall {o['cpu_percent']:+6.2f} % CPU, "
                f"{d['continuum_calls_while_dormant'][name]} continuum calls"
            )
    if "retention" not in out:
        return
    r, c = out["retention"], out["cost"]
    print(
        f"deposit angle {r['angle']['angle_deg']:.2f}° (fit over x {r['angle']['fit_x']}, rms "
        f"{r['angle']['fit_rms_m']:.2f} m); retained {r['retained_m3']:.1f} m³, geometric "
        f"storage {r['geometric_storage_m3']:.1f} m³ ({100 * r['relative_difference']:+.1f} %)"
    )
    print(
        f"inflow {r['inflow_m3']:.1f} m³: overflow {r['overflow_m3']:.2f} m³ against inflow − "
        f"retained − on the crest {r['inflow_minus_retained_minus_crest_m3']:.2f} m³ "
        f"(imbalance {r['imbalance_m3']:.2e} m³)"
    )
    print(f"{'component':<12}{'wall (s)':>10}")
    for k, v in c["seconds"].items():
        print(f"{k:<12}{v:>10.1f}")
    print(
        f"exchange / DEM {c['exchange_percent_of_dem']:.1f} % (target ≤ 5 %); peak grains "
        f"{c['peak_particles']}; coupled {c['coupled_wall_s']:.0f} s, continuum only "
        f"{c['continuum_only_wall_s']:.1f} s"
    )


if __name__ == "__main__":
    main()
