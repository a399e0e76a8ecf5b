"""Real terrain at coarser grids: how much of the change is the terrain, how much the solver.

``--set terrain.coarsen=n`` block-averages the DEM over n × n cells, so a coarse run
differs from the 5 m run in two ways at once: the solver's cells are n times larger, and
the terrain has lost its relief shorter than about n cells (ridges, gullies, steps). This
benchmark separates the two. For each site, model and factor n it runs

* ``c1``: the 5 m grid on the 5 m DEM (the reference);
* ``cn``: ``coarsen = n`` (both effects);
* ``rn``: the 5 m grid on the *relief of* ``cn`` — the block means of ``cn`` interpolated
  bilinearly back to the 5 m nodes (:func:`relief_raster`), which is the surface the
  coarse grid's faces see, sampled finely; nodes without data stay without data.

``cn`` against ``rn`` is the solver's own grid dependence (same relief, n times the cell
size); ``rn`` against ``c1`` is what the relief lost by coarsening does. With
``--avaframe-python``, AvaFrame com1DFA runs on the 5 m DEM and on each ``rn`` DEM (at the
DEM's cell size, its defaults otherwise: see ``avaframe_peer.py``), and with
``meshCellSize`` n times the DEM's (AvaFrame resamples the DEM onto its coarser mesh:
its own ``cn``), so the peer's sensitivity to the grid and to the same loss of relief is
measured in the same sitting.

Metrics are those of ``real_terrain.py``. Run::

    python benchmarks/real_terrain_relief.py --data ../shared/data/real-terrain \\
        --avaframe-python /work/ava/bin/python --out benchmarks/results/real_terrain_relief.json
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.interpolate import RegularGridInterpolator

sys.path.insert(0, str(Path(__file__).resolve().parent))

import real_terrain as rt

import runout
from runout.scene.raster import Raster, read_raster, write_esri_ascii
from runout.scene.terrain import coarsen


def relief_raster(raster: Raster, factor: int) -> Raster:
    """The relief of ``coarsen = factor`` on the raster's own nodes.

    Block means over ``factor × factor`` cells (:func:`runout.scene.terrain.coarsen`, so
    exactly the coarse grid's node elevations), placed at the blocks' centres and
    interpolated bilinearly (linearly extrapolated past the outermost centres) back to
    every node. Nodes without data in the source, or whose nearest block has none, have
    none.
    """
    coarse = coarsen(raster.values, factor)
    n = factor
    rows = (n - 1) / 2 + n * np.arange(coarse.shape[0])
    cols = (n - 1) / 2 + n * np.arange(coarse.shape[1])
    missing = ~np.isfinite(coarse)
    if missing.all():
        raise ValueError("the coarsened raster has no data")
    nearest = ndimage.distance_transform_edt(missing, return_distances=False, return_indices=True)
    filled = coarse[tuple(nearest)]
    rows_at, cols_at = np.meshgrid(
        np.arange(raster.shape[0]), np.arange(raster.shape[1]), indexing="ij"
    )
    points = np.stack([rows_at.ravel(), cols_at.ravel()], axis=-1).astype(float)
    values = RegularGridInterpolator((rows, cols), filled, bounds_error=False, fill_value=None)(
        points
    ).reshape(raster.shape)
    block_j = np.minimum(rows_at // n, coarse.shape[0] - 1)
    block_i = np.minimum(cols_at // n, coarse.shape[1] - 1)
    values[~np.isfinite(raster.values) | missing[block_j, block_i]] = np.nan
    return Raster(values, raster.spacing, raster.xy_of_lower_left, raster.crs_wkt)


def write_relief_site(data: Path, site: str, factor: int, root: Path) -> Path:
    """``root/relief<factor>/<site>/`` with the relief DEM and the site's release; the
    data directory (``root/relief<factor>``) is returned."""
    out = root / f"relief{factor}"
    (out / site).mkdir(parents=True, exist_ok=True)
    raster = read_raster(data / site / "dem.asc")
    write_esri_ascii(out / site / "dem.asc", relief_raster(raster, factor))
    shutil.copy(data / site / "release.json", out / site / "release.json")
    return out


def table(rows: list[dict]) -> str:
    """Markdown: per site and model, each variant's runout, peak speed and area against
    the reference ``c1`` (ours) or AvaFrame's own 5 m run."""
    out = [
        "| site | model | code | run | L 0.1 m | Δ | peak speed | Δ | area 0.1 m (ha) | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ref = next(
            q for q in rows
            if q["site"] == r["site"] and q["model"] == r["model"] and q["code"] == r["code"]
            and q["run"] == "c1"
        )  # fmt: skip

        def rel(key, r=r, ref=ref):
            return f"{100.0 * (r[key] / ref[key] - 1.0):+.1f} %"

        out.append(
            f"| {r['site']} | {r['model']} | {r['code']} | {r['run']} | "
            f"{r['runout_0.1']:.0f} m | {rel('runout_0.1')} | {r['peak_speed']:.1f} m/s | "
            f"{rel('peak_speed')} | {r['area_0.1'] / 1e4:.1f} | "
            f"{r['area_0.1'] / ref['area_0.1']:.2f} |"
        )
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data/real-terrain"))
    parser.add_argument("--sites", default="avaKot,avaWog,avaHit,avaGar")
    parser.add_argument("--models", default="coulomb,voellmy")
    parser.add_argument("--criterion", default="energy", choices=sorted(rt.CRITERIA))
    parser.add_argument("--factors", default="2,4", help="comma-separated, e.g. 2,4")
    parser.add_argument("--avaframe-python", help="python of an environment with avaframe")
    parser.add_argument("--work", type=Path, help="directory for the DEMs and result files")
    parser.add_argument("--out", type=Path, default=Path("real_terrain_relief.json"))
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        print(f"no real-terrain data at {args.data}", file=sys.stderr)
        return 2
    sites, models = args.sites.split(","), args.models.split(",")
    factors = [int(f) for f in args.factors.split(",")]
    work = args.work or Path(tempfile.mkdtemp(prefix="runout-relief-"))
    work.mkdir(parents=True, exist_ok=True)
    relief_dirs = {}
    for n in factors:
        for site in sites:
            relief_dirs[n] = write_relief_site(args.data, site, n, work)
    rows = []

    def keep(code, run, site, model, rec):
        row = {"code": code, "run": run, "site": site, "model": model}
        row.update({k: rec[k] for k in ("runout_0.1", "peak_speed", "area_0.1")})
        row.update({k: rec.get(k) for k in ("travel_angle_0.1", "wall_time", "spike")})
        rows.append(row)
        print(json.dumps(row), flush=True)

    for site in sites:
        for model in models:
            keep("runout", "c1", site, model,
                 rt.run_ours(args.data, site, model, args.criterion, 1, work))  # fmt: skip
            for n in factors:
                keep("runout", f"c{n}", site, model,
                     rt.run_ours(args.data, site, model, args.criterion, n, work))  # fmt: skip
                (work / f"r{n}").mkdir(exist_ok=True)
                rec = rt.run_ours(relief_dirs[n], site, model, args.criterion, 1, work / f"r{n}")
                keep("runout", f"r{n}", site, model, rec)
    if args.avaframe_python:
        started = time.perf_counter()
        # one mesh size per AvaFrame call: the four DEMs' cells agree to 2e-6 (4.99768 m)
        spacing = read_raster(args.data / sites[0] / "dem.asc").spacing
        runs = [("c1", args.data, None)]
        for n in factors:
            runs += [(f"c{n}", args.data, n * spacing), (f"r{n}", relief_dirs[n], None)]
        for run, data, mesh in runs:
            sub = work / f"avaframe_{run}"
            sub.mkdir(exist_ok=True)
            records = rt.run_avaframe(args.avaframe_python, data, sites, models, sub, mesh)
            for rec in records:
                keep("AvaFrame", run, rec["site"], rec["model"], rt.peer_numbers(rec))
        print(f"AvaFrame: {time.perf_counter() - started:.0f} s", flush=True)
    rows.sort(key=lambda r: (r["site"], r["model"], r["code"] != "runout", r["run"]))
    text = table(rows)
    print(text)
    args.out.write_text(
        json.dumps(
            {
                "runout_version": runout.__version__,
                "criterion": args.criterion,
                "factors": factors,
                "rows": rows,
                "table": text,
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
