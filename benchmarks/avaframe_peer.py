"""Peer benchmark: AvaFrame com1DFA on the four real-terrain scenes (Kot, Wog, Hit, Gar).

This script does NOT import runout: it runs in AvaFrame's own virtual environment
(AvaFrame 2.1, which brings numpy, shapely, rasterio and pyshp), e.g.::

    /work/ava/bin/python benchmarks/avaframe_peer.py \
        --data /work/shared/data/real-terrain \
        --sites avaKot,avaWog,avaHit,avaGar --models coulomb,voellmy \
        --work /work/trials/ava --out /work/trials/ava/avaframe_results.json

For every site x friction model it

1. builds a fresh AvaFrame avalanche directory ``<work>/<site>/<model>/``::

       Inputs/<site>.asc        copy of <data>/<site>/dem.asc (+ .prj, EPSG:31287)
       Inputs/REL/rel<Xyz>.shp  release polygon(s) from release.json
                                (attributes name, thickness = 1.0 m)

   (AvaFrame reads the DEM through rasterio/GDAL, which understands both the
   ``xllcorner`` and the ``xllcenter`` ESRI-ASCII headers, so the DEM is copied as is;
   NODATA cells become NaN in AvaFrame and particles that enter them are removed.)
2. runs com1DFA through its Python API (``com1DFA.com1DFAMain``) with AvaFrame's default
   com1DFA configuration, changed only in: friction model and its parameters, density,
   ``simTypeList = null`` (no entrainment, no resistance), ``secRelArea = False`` and,
   unless ``--mesh-cell-size default``, ``meshCellSize`` = the DEM cell size (4.9977 m;
   AvaFrame's default of 5 m would make it resample the DEM to a new 5 m grid);
   release thickness 1.0 m (slope-normal, AvaFrame's convention) from the shapefile
   attribute; default stop criterion (kinetic energy < 1 % of its peak, tEnd = 400 s),
   default particle and SPH settings.
3. reads the peak rasters com1DFA writes to
   ``Outputs/com1DFA/peakFiles/<simName>_{pft,pfv,ppr}.asc``
   (ppr in kPa) and computes the runout metrics (see ``runout_metrics``).

Results go to ``--out`` (JSON, one record per site x model, with the AvaFrame version and
the settings), and a table is printed.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import platform
import shutil
import sys
import time
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np

SITES = ("avaKot", "avaWog", "avaHit", "avaGar")
MODELS = {
    # model key: (AvaFrame frictModel, {parameter: value})
    "coulomb": ("Coulomb", {"mucoulomb": 0.45}),
    "voellmy": ("Voellmy", {"muvoellmy": 0.155, "xsivoellmy": 4000.0}),
}
RELEASE_THICKNESS = 1.0  # m, slope-normal
DENSITY = 2000.0  # kg/m3
THRESHOLDS = (0.1, 0.01)  # m, peak flow thickness thresholds for runout / area

# ESRI WKT of EPSG:31287 (MGI / Austria Lambert), written as .prj next to the inputs
PRJ_31287 = (
    'PROJCS["MGI_Austria_Lambert",GEOGCS["GCS_MGI",DATUM["D_MGI",SPHEROID["Bessel_1841",'
    '6377397.155,299.1528128]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],'
    'PROJECTION["Lambert_Conformal_Conic"],PARAMETER["False_Easting",400000.0],'
    'PARAMETER["False_Northing",400000.0],PARAMETER["Central_Meridian",13.3333333333333],'
    'PARAMETER["Standard_Parallel_1",49.0],PARAMETER["Standard_Parallel_2",46.0],'
    'PARAMETER["Latitude_Of_Origin",47.5],UNIT["Meter",1.0]]'
)


# --------------------------------------------------------------------------------------
# ESRI ASCII grids
# --------------------------------------------------------------------------------------
def read_asc(path):
    """Read an ESRI ASCII grid. Returns (data[nrows, ncols] with row 0 = north, NaN for
    NODATA, header dict with x0/y0 = lower-left *corner*, cellsize, ncols, nrows)."""
    header = {}
    nhead = 0
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                nhead += 1
                continue
            try:
                float(parts[0])
                break
            except ValueError:
                header[parts[0].lower()] = parts[1]
                nhead += 1
    ncols, nrows = int(header["ncols"]), int(header["nrows"])
    if "cellsize" in header:
        csz = float(header["cellsize"])
    else:  # GDAL writes dx/dy for non-square cells
        csz = float(header["dx"])
        if abs(float(header["dy"]) - csz) > 1e-9 * csz:
            raise ValueError(f"{path}: non-square cells are not supported")
    if "xllcorner" in header:
        x0, y0 = float(header["xllcorner"]), float(header["yllcorner"])
    else:
        x0 = float(header["xllcenter"]) - 0.5 * csz
        y0 = float(header["yllcenter"]) - 0.5 * csz
    data = np.loadtxt(path, skiprows=nhead, dtype=np.float64).reshape(nrows, ncols)
    nodata = header.get("nodata_value")
    if nodata is not None and nodata.lower() != "nan":
        data[data == float(nodata)] = np.nan
    return data, {"ncols": ncols, "nrows": nrows, "x0": x0, "y0": y0, "cellsize": csz}


def cell_centres(h):
    """x[ncols], y[nrows] of the cell centres (row 0 = north)."""
    x = h["x0"] + (np.arange(h["ncols"]) + 0.5) * h["cellsize"]
    y = h["y0"] + (h["nrows"] - 0.5 - np.arange(h["nrows"])) * h["cellsize"]
    return x, y


def same_grid(a, b, tol=1e-3):
    return (
        a["ncols"] == b["ncols"]
        and a["nrows"] == b["nrows"]
        and abs(a["cellsize"] - b["cellsize"]) < 1e-6
        and abs(a["x0"] - b["x0"]) < tol
        and abs(a["y0"] - b["y0"]) < tol
    )


# --------------------------------------------------------------------------------------
# avalanche directory
# --------------------------------------------------------------------------------------
def load_release(site_dir):
    with open(site_dir / "release.json") as f:
        rel = json.load(f)
    polys = [np.asarray(p, dtype=float) for p in rel["polygons"]]
    return polys, rel


def write_release_shapefile(path_stem, polygons, name, thickness):
    import shapefile  # pyshp

    with shapefile.Writer(str(path_stem), shapeType=shapefile.POLYGON) as w:
        w.field("name", "C", size=50)
        w.field("thickness", "N", size=12, decimal=4)
        for k, poly in enumerate(polygons):
            ring = [list(map(float, p)) for p in poly]
            if ring[0] != ring[-1]:
                ring.append(ring[0])
            # shapefile exterior rings are clockwise
            xy = np.asarray(ring)
            signed = 0.5 * np.sum(xy[:-1, 0] * xy[1:, 1] - xy[1:, 0] * xy[:-1, 1])
            if signed > 0:
                ring = ring[::-1]
            w.poly([ring])
            w.record(name if len(polygons) == 1 else f"{name}{k + 1}", thickness)
    Path(str(path_stem) + ".prj").write_text(PRJ_31287)


def setup_avalanche_dir(ava_dir, site, site_dir, polygons):
    if ava_dir.exists():
        shutil.rmtree(ava_dir)
    inputs = ava_dir / "Inputs"
    (inputs / "REL").mkdir(parents=True)
    dem_copy = inputs / (f"{site}.asc")
    shutil.copyfile(site_dir / "dem.asc", dem_copy)
    (inputs / (f"{site}.prj")).write_text(PRJ_31287)
    rel_name = "rel" + site[3:] if site.startswith("ava") else "rel" + site  # no "_" in the name
    write_release_shapefile(inputs / "REL" / rel_name, polygons, rel_name, RELEASE_THICKNESS)
    return dem_copy, rel_name


# --------------------------------------------------------------------------------------
# AvaFrame configuration
# --------------------------------------------------------------------------------------
def build_configs(ava_dir, model, dem_cellsize, mesh_cell_size, ncpu):
    from avaframe.com1DFA import com1DFA
    from avaframe.in3Utils import cfgUtils

    cfg_main = cfgUtils.getGeneralConfig()
    cfg_main["MAIN"]["avalancheDir"] = str(ava_dir)
    cfg_main["MAIN"]["nCPU"] = str(ncpu)

    cfg = cfgUtils.getModuleConfig(com1DFA, str(ava_dir), toPrint=False, onlyDefault=True)
    default = cfgUtils.getModuleConfig(com1DFA, str(ava_dir), toPrint=False, onlyDefault=True)

    frict_model, params = MODELS[model]
    g = cfg["GENERAL"]
    g["frictModel"] = frict_model
    for k, v in params.items():
        g[k] = repr(float(v))
    g["rho"] = repr(DENSITY)
    g["simTypeList"] = "null"  # no entrainment, no resistance
    g["secRelArea"] = "False"  # no secondary release
    g["relThFromFile"] = "True"  # thickness attribute of the release shapefile (= default)
    if mesh_cell_size == "dem":
        g["meshCellSize"] = repr(float(dem_cellsize))
    elif mesh_cell_size != "default":
        g["meshCellSize"] = repr(float(mesh_cell_size))

    changed = {}
    for sec in cfg.sections():
        for key, val in cfg[sec].items():
            dval = default[sec].get(key) if default.has_section(sec) else None
            if dval != val and key not in ("avalanchedir",):
                changed[f"{sec}.{key}"] = {"value": val, "default": dval}
    return cfg_main, cfg, changed


def reset_logging():
    """AvaFrame's initiateLogger adds handlers on every call; drop the old ones."""
    for name in ("", "avaframe"):
        lg = logging.getLogger(name)
        for h in list(lg.handlers):
            lg.removeHandler(h)
            try:
                h.close()
            except Exception:
                pass


# --------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------
def points_in_polygons(x, y, polygons):
    import shapely

    geoms = shapely.union_all([shapely.Polygon(p) for p in polygons])
    return shapely.contains_xy(geoms, x, y)


def runout_metrics(dem, hdr, pft, pfv, ppr, polygons):
    """Metrics on the result grid (dem, pft, pfv, ppr share the grid hdr; row 0 = north).

    top of release: the cell, with centre inside the release polygon(s), of highest DEM
    elevation. runout length L (threshold th): largest horizontal distance from that
    cell centre to the centre of a cell with pft > th; H = z_top - z(that cell);
    travel angle = atan(H / L). Areas: number of cells with pft > th x cell area (planar)."""
    x, y = cell_centres(hdr)
    X, Y = np.meshgrid(x, y)
    inside = points_in_polygons(X, Y, polygons) & np.isfinite(dem)
    if not inside.any():
        raise RuntimeError("no DEM cell centre inside the release polygon")
    zrel = np.where(inside, dem, -np.inf)
    itop = np.unravel_index(np.argmax(zrel), dem.shape)
    xt, yt, zt = float(X[itop]), float(Y[itop]), float(dem[itop])
    dist = np.hypot(X - xt, Y - yt)
    cell_area = hdr["cellsize"] ** 2
    pft0 = np.nan_to_num(pft, nan=0.0)
    out = {
        "release_top": {"x": xt, "y": yt, "z": zt},
        "release_cells": int(inside.sum()),
        "max_pft_m": float(np.nanmax(pft)),
        "max_pfv_ms": float(np.nanmax(pfv)),
        "max_ppr_kPa": float(np.nanmax(ppr)),
    }
    for th in THRESHOLDS:
        key = f"{th:g}"
        mask = (pft0 > th) & np.isfinite(dem)
        rec = {
            "threshold_m": th,
            "n_cells": int(mask.sum()),
            "area_m2": float(mask.sum() * cell_area),
        }
        if mask.any():
            d = np.where(mask, dist, -1.0)
            ifar = np.unravel_index(np.argmax(d), d.shape)
            L = float(dist[ifar])
            H = zt - float(dem[ifar])
            rec.update(
                runout_length_m=L,
                drop_H_m=H,
                travel_angle_deg=math.degrees(math.atan2(H, L)) if L > 0 else None,
                farthest_cell={"x": float(X[ifar]), "y": float(Y[ifar]), "z": float(dem[ifar])},
            )
        out["pft_gt_" + key] = rec
    return out


def find_result_dem(ava_dir, site, res_hdr):
    """The DEM on the grid of the result rasters: the Inputs DEM, or a remeshed one."""
    cands = [ava_dir / "Inputs" / (f"{site}.asc")]
    cands += sorted((ava_dir / "Inputs").rglob("remeshed*/*.asc"))
    for c in cands:
        dem, h = read_asc(c)
        if same_grid(h, res_hdr):
            return dem, c
    raise RuntimeError(f"no DEM with the grid of the result rasters found in {ava_dir}/Inputs")


def _num(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return s


# --------------------------------------------------------------------------------------
# one run
# --------------------------------------------------------------------------------------
def run_one(data_dir, site, model, work_dir, mesh_cell_size, ncpu):
    t_all = time.perf_counter()
    site_dir = data_dir / site
    polygons, _rel_json = load_release(site_dir)
    ava_dir = (work_dir / site / model).resolve()
    dem_copy, _rel_name = setup_avalanche_dir(ava_dir, site, site_dir, polygons)
    _, dem_hdr = read_asc(dem_copy)

    reset_logging()
    from avaframe.com1DFA import com1DFA
    from avaframe.in3Utils import logUtils

    logUtils.initiateLogger(str(ava_dir), f"avaframe_peer_{site}_{model}")
    cfg_main, cfg, changed = build_configs(
        ava_dir, model, dem_hdr["cellsize"], mesh_cell_size, ncpu
    )

    t_sim = time.perf_counter()
    _, _, report_list, sim_df = com1DFA.com1DFAMain(cfg_main, cfgInfo=cfg)
    t_sim = time.perf_counter() - t_sim
    if not report_list:
        raise RuntimeError(f"com1DFA performed no simulation in {ava_dir}")
    rep = report_list[0]
    sim_name = rep["simName"]["name"]

    peak_dir = ava_dir / "Outputs" / "com1DFA" / "peakFiles"
    rasters = {}
    for rt in ("pft", "pfv", "ppr"):
        hits = sorted(peak_dir.glob(f"{sim_name}_{rt}.*"))
        hits = [h for h in hits if h.suffix in (".asc", ".tif")]
        if not hits:
            raise RuntimeError(f"no {rt} raster for {sim_name} in {peak_dir}")
        rasters[rt] = hits[0]
    if any(p.suffix != ".asc" for p in rasters.values()):
        raise RuntimeError(f"expected .asc peak rasters (the DEM is .asc): {rasters}")
    pft, hdr = read_asc(rasters["pft"])
    pfv, hv = read_asc(rasters["pfv"])
    ppr, hp = read_asc(rasters["ppr"])
    assert same_grid(hdr, hv) and same_grid(hdr, hp)
    dem, dem_used = find_result_dem(ava_dir, site, hdr)
    met = runout_metrics(dem, hdr, pft, pfv, ppr, polygons)

    sp = rep.get("Simulation Parameters", {})
    ra = rep.get("Release Area", {})
    n_part = None
    try:
        n_part = int(float(sim_df["nPart"].iloc[0]))
    except Exception:
        pass
    m0, m1 = _num(sp.get("Initial mass [kg]")), _num(sp.get("Final mass [kg]"))
    t_all = time.perf_counter() - t_all

    frict_model, params = MODELS[model]
    rec = {
        "site": site,
        "model": model,
        "avaframe_frictModel": frict_model,
        "friction_params": params,
        "sim_name": sim_name,
        "avalanche_dir": str(ava_dir),
        "rasters": {k: str(v) for k, v in rasters.items()},
        "dem_used_for_metrics": str(dem_used),
        "result_grid": hdr,
        "dem_cellsize_m": dem_hdr["cellsize"],
        "mesh_cell_size_m": float(cfg["GENERAL"]["meshCellSize"]),
        "wall_time_sim_s": t_sim,
        "wall_time_total_s": t_all,
        "avaframe_dfa_computation_time_s": _num(sp.get("Computation time [s]")),
        "stop_criterion": sp.get("Stop criterion"),
        "end_time_s": _num(sp.get("Process run time [s]")),
        "n_particles_initial": n_part,
        "release_volume_m3": _num(ra.get("Model release volume [m3]")),
        "release_area_projected_m2": _num(ra.get("Projected Area [m2]")),
        "release_area_actual_m2": _num(ra.get("Actual Area [m2]")),
        "release_thickness_m": RELEASE_THICKNESS,
        "density_kg_m3": _num(sp.get("Density [kgm-3]")),
        "initial_mass_kg": m0,
        "final_mass_kg": m1,
        "mass_lost_fraction": (1.0 - m1 / m0)
        if isinstance(m0, float) and isinstance(m1, float) and m0
        else None,
        "changed_from_default": changed,
    }
    rec.update(met)
    # flat convenience fields
    r1, r2 = met["pft_gt_0.1"], met["pft_gt_0.01"]
    rec["runout_length_m"] = r1.get("runout_length_m")
    rec["drop_H_m"] = r1.get("drop_H_m")
    rec["travel_angle_deg"] = r1.get("travel_angle_deg")
    rec["area_gt_0.1_m2"] = r1["area_m2"]
    rec["area_gt_0.01_m2"] = r2["area_m2"]
    rec["runout_length_0.01_m"] = r2.get("runout_length_m")
    rec["travel_angle_0.01_deg"] = r2.get("travel_angle_deg")
    return rec


def fmt(v, f):
    return "-" if v is None else format(v, f)


def print_table(records, file=sys.stdout):
    cols = (
        "site      model      L0.1[m]  H[m]   angle[°]  vmax[m/s]  pmax[kPa]  A0.1[m²]  A0.01[m²]"
        "  Vrel[m³]  tend[s]  sim[s]  total[s]"
    )
    print(cols, file=file)
    print("-" * len(cols), file=file)
    for r in records:
        if "error" in r:
            print(f"{r['site']:<9} {r['model']:<9}  ERROR: {r['error']}", file=file)
            continue
        values = (
            r["site"],
            r["model"],
            fmt(r["runout_length_m"], ".0f"),
            fmt(r["drop_H_m"], ".0f"),
            fmt(r["travel_angle_deg"], ".2f"),
            fmt(r["max_pfv_ms"], ".1f"),
            fmt(r["max_ppr_kPa"], ".0f"),
            fmt(r["area_gt_0.1_m2"], ".0f"),
            fmt(r["area_gt_0.01_m2"], ".0f"),
            fmt(r["release_volume_m3"], ".0f")
            if isinstance(r["release_volume_m3"], float)
            else "-",
            fmt(r["end_time_s"], ".1f") if isinstance(r["end_time_s"], float) else "-",
            fmt(r["wall_time_sim_s"], ".0f"),
            fmt(r["wall_time_total_s"], ".0f"),
        )
        widths = (-9, -9, 8, 6, 9, 10, 10, 9, 10, 9, 8, 7, 9)
        print(
            " ".join(
                f"{v!s:{'<' if w < 0 else '>'}{abs(w)}}"
                for v, w in zip(values, widths, strict=True)
            ),
            file=file,
        )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=Path("/work/shared/data/real-terrain"))
    ap.add_argument("--sites", default=",".join(SITES))
    ap.add_argument("--models", default="coulomb,voellmy")
    ap.add_argument(
        "--work", type=Path, required=True, help="scratch dir for the avalanche directories"
    )
    ap.add_argument("--out", type=Path, required=True, help="results JSON")
    ap.add_argument(
        "--mesh-cell-size",
        default="dem",
        help="'dem' (default: meshCellSize = DEM cell size, no remeshing), "
        "'default' (AvaFrame's 5 m, DEM resampled), or a number in m",
    )
    ap.add_argument(
        "--ncpu", type=int, default=1, help="AvaFrame nCPU (one simulation per call anyway)"
    )
    args = ap.parse_args(argv)

    sites = [s.strip() for s in args.sites.split(",") if s.strip()]
    models = [m.strip().lower() for m in args.models.split(",") if m.strip()]
    for m in models:
        if m not in MODELS:
            ap.error("unknown model {!r} (choose from {})".format(m, ", ".join(MODELS)))
    args.work.mkdir(parents=True, exist_ok=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)

    try:
        ava_version = metadata.version("avaframe")
    except metadata.PackageNotFoundError:
        ava_version = None
    settings = {
        "release_thickness_m": RELEASE_THICKNESS,
        "release_thickness_convention": "slope-normal (AvaFrame)",
        "density_kg_m3": DENSITY,
        "models": {k: {"frictModel": v[0], **v[1]} for k, v in MODELS.items() if k in models},
        "entrainment": False,
        "resistance": False,
        "secondary_release": False,
        "mesh_cell_size": args.mesh_cell_size,
        "stop_criterion": (
            "AvaFrame default (stopCritType = kinEnergy, stopCrit = 0.01, tEnd = 400 s)"
        ),
        "particles": (
            "AvaFrame default (MPPDH, deltaTh = 0.25 m, random initial distribution, seed 12345)"
        ),
        "thresholds_m": list(THRESHOLDS),
        "ppr_unit": "kPa (as written by AvaFrame)",
        "runout_definition": (
            "horizontal distance from the highest DEM cell inside the release polygon "
            "to the farthest cell with pft > threshold"
        ),
    }
    result = {
        "benchmark": "avaframe_peer",
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "avaframe_version": ava_version,
        "python": platform.python_version(),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
        "command": " ".join([sys.executable, *sys.argv]),
        "data": str(args.data),
        "settings": settings,
        "records": [],
    }

    for site in sites:
        for model in models:
            print(f"=== {site} / {model} ===", flush=True)
            try:
                rec = run_one(args.data, site, model, args.work, args.mesh_cell_size, args.ncpu)
            except Exception as exc:  # keep going with the other runs
                logging.getLogger("avaframe_peer").exception("run failed")
                rec = {"site": site, "model": model, "error": f"{type(exc).__name__}: {exc}"}
            result["records"].append(rec)
            with open(args.out, "w") as f:  # after every run, so partial results survive
                json.dump(result, f, indent=1)
            if "error" not in rec:
                print(
                    "{}/{}: L={} m, angle={} deg, vmax={:.1f} m/s, sim {:.0f} s".format(
                        site,
                        model,
                        fmt(rec["runout_length_m"], ".0f"),
                        fmt(rec["travel_angle_deg"], ".2f"),
                        rec["max_pfv_ms"],
                        rec["wall_time_sim_s"],
                    ),
                    flush=True,
                )

    print()
    print(
        "AvaFrame {} com1DFA, release {:.1f} m (slope-normal), rho {:.0f} kg/m3, "
        "thresholds {} m".format(
            ava_version, RELEASE_THICKNESS, DENSITY, "/".join(f"{t:g}" for t in THRESHOLDS)
        )
    )
    print_table(result["records"])
    print(f"\nresults: {args.out}")
    return 0 if all("error" not in r for r in result["records"]) else 1


if __name__ == "__main__":
    sys.exit(main())
