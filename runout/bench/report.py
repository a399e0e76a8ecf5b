"""The bench report: ``benchmarks.md``, the tables and charts of a run in plain words.

:func:`write_report` writes a Markdown page beside the charts of a run: the machine and
versions, then for every case a table of its runs (code, order, setting, error, best wall
time, updates per second, status) and sentences that the numbers decide — where each
method is most accurate, which run is cheapest at an error within ten times the best,
which runs failed and how — followed by the stability maps. ``runout bench`` writes it
into the output folder, and into ``docs/benchmarks.md`` of a source checkout with
``--docs``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["summarise_case", "write_report"]

_MACHINE_KEYS = (
    ("machine", "machine"),
    ("processor", "processor"),
    ("cpu_count", "cores"),
    ("numba_threads", "threads"),
    ("python", "Python"),
    ("numpy", "NumPy"),
    ("numba", "Numba"),
    ("runout", "runout"),
    ("ladder", "ladder"),
    ("run_time_s", "run time (s)"),
    ("first_call_s_depthavg", "first call, depth-averaged (s, compile)"),
    ("first_call_s_dem", "first call, DEM (s, compile)"),
)


def _fmt(value, digits: int = 3) -> str:
    if value is None:
        return ""
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            return ""
        return f"{value:.{digits}g}"
    return str(value)


def _rows(ds) -> list[dict]:
    names = list(ds.data_vars) + [c for c in ds.coords if c != "row"]
    out = []
    for i in range(ds.sizes["row"]):
        row = {}
        for k in names:
            value = ds[k].values[i] if ds[k].ndim else ds[k].values
            row[k] = value.item() if hasattr(value, "item") else value
        out.append(row)
    return out


def summarise_case(rows: Sequence[dict]) -> list[str]:
    """Sentences about one case's runs, decided by their numbers.

    The most accurate stable run of each code; the cheapest stable run (fewest updates)
    whose error is within ten times the best; the runs that failed, by class.
    """
    done = [r for r in rows if r.get("status") not in ("absent",)]
    ok = [r for r in done if r["status"] == "stable" and math.isfinite(float(r["error"]))]
    lines: list[str] = []
    if not ok:
        lines.append("No run of this case finished stable.")
    else:
        name = ok[0]["error_name"]
        for code in dict.fromkeys(r["code"] for r in ok):
            mine = [r for r in ok if r["code"] == code]
            best = min(mine, key=lambda r: float(r["error"]))
            lines.append(
                f"Most accurate {code}: {name} {_fmt(best['error'])} (order {best['order']}, "
                f"{best['setting']}), {_fmt(best['wall_time_best'])} s."
            )
        best_error = min(float(r["error"]) for r in ok)
        good = [r for r in ok if float(r["error"]) <= 10.0 * best_error]
        cheap = min(good, key=lambda r: (float(r["updates"]), float(r["wall_time_best"])))
        lines.append(
            f"Cheapest within ten times the best error: {cheap['code']} order {cheap['order']} "
            f"{cheap['setting']} ({name} {_fmt(cheap['error'])}, {_fmt(cheap['updates'])} "
            f"updates, {_fmt(cheap['wall_time_best'])} s)."
        )
    for status in ("detected-unstable", "silently-wrong", "failed"):
        bad = [r for r in done if r["status"] == status]
        if bad:
            where = "; ".join(f"{r['code']} order {r['order']} {r['setting']}" for r in bad)
            verb = (
                "stopped with an error"
                if status == "detected-unstable"
                else "did not run (the peer failed)"
                if status == "failed"
                else "finished but broke a checked property (silently wrong)"
            )
            lines.append(f"{len(bad)} run(s) {verb}: {where}.")
    absent = [r for r in rows if r.get("status") == "absent"]
    if absent:
        lines.append("Peers not installed here: " + ", ".join(sorted({r["code"] for r in absent}))
                     + ".")  # fmt: skip
    return lines


def _table(rows: Sequence[dict]) -> list[str]:
    head = "| code | order | setting | error | best wall (s) | updates/s | status |"
    out = [head, "|---|---:|---|---:|---:|---:|---|"]
    for r in rows:
        wall = float(r.get("wall_time_best", math.nan))
        updates = float(r.get("updates", math.nan))
        rate = updates / wall if wall and math.isfinite(wall) and wall > 0 else math.nan
        err = f"{r.get('error_name', '')} {_fmt(r.get('error'))}".strip()
        out.append(
            f"| {r['code']} | {r['order']} | {r.get('setting', '')} | {err} | {_fmt(wall)} | "
            f"{_fmt(rate)} | {r['status']} |"
        )
    return out


_MAP_KEYS = (
    ("order", "order {:g}"),
    ("courant", "C {:.3g}"),
    ("damping_ratio", "ζ {:g}"),
    ("dt_over_critical", "dt/dt_c {:.3g}"),
    ("rheology", "{}"),
    ("bed", "{}"),
    ("restitution", "e {:g}"),
    ("speed", "v {:g} m/s"),
    ("dt_over_limit", "dt/limit {:.3g}"),
    ("dt_source", "dt from the {}"),
)


def _map_setting(row: dict) -> str:
    """The setting of a stability map's row (its axes), for the list of its failures."""
    parts = []
    for key, fmt in _MAP_KEYS:
        value = row.get(key)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        parts.append(fmt.format(value))
    return ", ".join(parts)


def write_report(
    ds,
    directory: str | Path,
    stability: Sequence | None = None,
    path: str | Path | None = None,
) -> Path:
    """Write ``benchmarks.md`` for a bench table ``ds`` whose charts are in ``directory``.

    Parameters
    ----------
    ds : xarray.Dataset
        The table of :func:`runout.bench.run_bench`.
    directory : str or Path
        Where the run's charts are (the page links them relative to itself).
    stability : sequence of xarray.Dataset, optional
        The stability maps, in the order of :data:`runout.bench.stability.MAP_STEMS`.
    path : str or Path, optional
        The page; default ``directory / "benchmarks.md"``.
    """
    import os

    directory = Path(directory)
    page = Path(path) if path is not None else directory / "benchmarks.md"
    page.parent.mkdir(parents=True, exist_ok=True)
    rel = Path(os.path.relpath(directory, page.parent))
    rows = _rows(ds)
    lines = [
        "# Benchmarks",
        "",
        "Written by `runout bench`: every verification case over its ladder, its error against "
        "the exact solution, its cost, and its status (stable, detected-unstable: the run "
        "stopped with an error; silently-wrong: it finished but broke a checked property). "
        "Wall times are the best of the repeats on the machine below; updates (cells × steps "
        "or particles × steps) are the machine-independent cost.",
        "",
        "| machine | |",
        "|---|---|",
    ]
    for key, label in _MACHINE_KEYS:
        if key in ds.attrs:
            lines.append(f"| {label} | {_fmt(ds.attrs[key], 4)} |")
    lines.append("")
    for case in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == case]
        lines += [f"## {case}", ""]
        lines += [f"- {s}" for s in summarise_case(mine)]
        lines.append("")
        lines += _table(mine)
        chart = directory / f"work_precision_{case}.png"
        if chart.exists():
            lines += ["", f"![work–precision, {case}]({(rel / chart.name).as_posix()})"]
        lines.append("")
    for name, title in (("convergence.png", "Convergence"), ("dem_dt.png", "DEM time step")):
        if (directory / name).exists():
            lines += [f"## {title}", "", f"![{title}]({(rel / name).as_posix()})", ""]
    if stability:
        lines += ["## Stability maps", ""]
        from runout.bench.stability import MAP_STEMS

        for sds, stem in zip(stability, MAP_STEMS, strict=False):
            srows = _rows(sds)
            counts: dict[str, int] = {}
            for r in srows:
                counts[r["status"]] = counts.get(r["status"], 0) + 1
            lines.append(
                f"- {stem}: {len(srows)} runs, "
                + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
                + "."
            )
            wrong = [r for r in srows if r["status"] == "silently-wrong"]
            for r in wrong:
                lines.append(f"  - silently wrong ({_map_setting(r)}): {r.get('note', '')}")
            if (directory / f"{stem}.png").exists():
                lines += ["", f"![{stem}]({(rel / (stem + '.png')).as_posix()})", ""]
    page.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return page
