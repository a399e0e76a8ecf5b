"""DEM performance benchmark: a small 2-D column collapse, ours vs LAMMPS (issue 13).

Scene: 1 640 disks of diameter 1 (mass 1: the mass and inertia of a sphere of the same
radius, as LAMMPS's ``atom_style sphere`` with ``fix nve/sphere`` gives them in 2-D) in a
hexagonal column 40 disks wide and 41 rows high, resting on a row of 301 frozen base disks
(spacing 0.9999 d everywhere, so contacts are active from the start), gravity 1 along −z
(ours: disks in the x–z plane, ``Simulation(dim=2)``; LAMMPS: ``dimension 2``, the x–y
plane, gravity along −y). The contact law and its constants are those of
:mod:`dem_chute` (linear spring–dashpot with tangential history and Coulomb friction:
k_n = 2e5, k_t = 2/7 k_n, γ_n = 50, γ_t = γ_n/2, μ = 0.5; LAMMPS
``pair_style gran/hooke/history``), dt = 5e-4 (τ = √(d/g) = 1), skin 0.1, reduced units.
The same positions go to both codes. The base disks are frozen (ours ``fixed=True``;
LAMMPS ``fix freeze`` on their group, which is left out of ``fix nve/sphere``); base–base
pairs are not listed by either code.

Differences: LAMMPS's box is closed (``boundary f f p``, wide enough that no disk leaves it
in the timed steps); ours has no domain. LAMMPS's ``fix enforce2d`` zeroes the out-of-plane
force and spin components; ours integrates the disks in the x–z plane (no out-of-plane
components arise). Ours keeps its energy ledger at every step (LAMMPS computes no energy
between thermo outputs); the energy-growth check is off, as in :mod:`dem_chute`.

Reported: milliseconds per step (wall clock, and CPU time: ours the process's, LAMMPS its
loop time times the "CPU use" it reports, per rank) for ours on 1 and 2 threads (the
default kernels — below ``Simulation.PARALLEL_THRESHOLD`` particles that is the serial path
on 2 threads too — and the parallel kernels forced on) and for LAMMPS on 1 and 2 MPI ranks,
with the ratios LAMMPS/ours (> 1: ours faster); the cost of a step taken by one
:meth:`Simulation.step` call each (the per-call overhead); and the cost per particle-step
for columns of other sizes. On a shared machine the CPU times are the steadier measure of
the serial code (they leave out the waits for a core, not the sharing of caches).

Protocol: as :mod:`dem_chute` — every timed run starts from the same initial state (a new
simulation, 10 untimed steps, then ``--steps`` timed steps; LAMMPS ``run 10`` then
``run steps``), the repeats of ours, of the ``--baseline`` tree and of LAMMPS are
interleaved and the best of ``--repeats`` of each is kept.

Run from the repository root::

    python benchmarks/dem_column_2d.py            # full benchmark (a few minutes)
    python benchmarks/dem_column_2d.py --quick    # smaller, for a smoke test
    git archive <commit> runout | tar -x -C /tmp/base
    python benchmarks/dem_column_2d.py --baseline /tmp/base

Results go to ``benchmarks/results/dem_column_2d.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import dem_chute as chute  # noqa: E402  (the contact law, the LAMMPS runner, best-of)

DT = 5e-4
SKIN = chute.SKIN
GRAVITY = 1.0
SPACING = 0.9999


def column_positions(
    width: int = 40, rows: int = 41, n_base: int = 301, spacing: float = SPACING
) -> tuple[np.ndarray, np.ndarray]:
    """The base row and the hexagonal column on it, as ``(x, z)`` centres.

    Parameters
    ----------
    width, rows : int
        Disks per row and rows of the column.
    n_base : int
        Disks of the frozen base row (the column stands on its middle).
    spacing : float
        Centre distance of neighbouring disks (diameter 1).

    Returns
    -------
    base, column : ndarray
        ``(n_base, 2)`` and ``(width * rows, 2)`` positions.
    """
    a = spacing
    base = np.column_stack([0.5 + a * np.arange(n_base), np.full(n_base, 0.5)])
    x0 = 0.5 + a * ((n_base - width) // 2)
    pts = [
        (x0 + (i + 0.5 * (r % 2)) * a, 0.5 + r * a * math.sqrt(3.0) / 2.0)
        for r in range(1, rows + 1)
        for i in range(width)
    ]
    return base, np.array(pts)


def build_sim(base: np.ndarray, column: np.ndarray, parallel: bool | None = None):
    """The 2-D column of ``column`` disks on the frozen ``base`` (a new simulation)."""
    from runout.dem import Simulation

    sim = Simulation(
        dim=2,
        gravity=(0.0, -GRAVITY),
        dt=DT,
        skin=SKIN,
        energy_growth_limit=0.0,
        parallel=parallel,
    )
    flow, base_mat = chute.linear_materials()
    kw = {"density": chute.DENSITY, "overlap_tolerance": 1e-3}
    sim.add_particles(base, 0.5, material=base_mat, fixed=True, **kw)
    sim.add_particles(column, 0.5, material=flow, **kw)
    return sim


def time_ours(
    base: np.ndarray,
    column: np.ndarray,
    steps: int,
    threads: int,
    parallel: bool | None = None,
    per_call: bool = False,
) -> dict:
    """One timed run from the initial state: a new simulation, 10 untimed steps, ``steps``.

    ``per_call``: the steps as ``steps`` calls of ``step(1)`` (the per-call overhead).
    """
    import numba

    numba.set_num_threads(threads)
    sim = build_sim(base, column, parallel)
    sim.step(10)  # compile (cached) and first neighbour list
    t0 = time.perf_counter()
    c0 = time.process_time()
    if per_call:
        for _ in range(steps):
            sim.step(1)
    else:
        sim.step(steps)
    sec = time.perf_counter() - t0
    cpu = time.process_time() - c0
    n = base.shape[0] + column.shape[0]
    return {
        "seconds": sec,
        "steps": steps,
        "ms_per_step": 1e3 * sec / steps,
        # CPU time of the process (all threads): on a shared machine, less sensitive to
        # the waits for a core than the wall time (but not to cache sharing)
        "cpu_seconds": cpu,
        "cpu_ms_per_step": 1e3 * cpu / steps,
        "particle_steps_per_s": n * steps / sec,
        "rebuilds": sim.n_rebuilds,
        "contacts_per_particle": 2.0 * len(sim.contact_pairs()) / n,
        "threads": threads,
        "parallel_kernels": bool(sim._ipar[8]),
        "per_call": per_call,
        "load_average": os.getloadavg()[0],
    }


BASELINE_SNIPPET = r"""
import json, sys
sys.path.insert(0, {bench!r})
import dem_column_2d as b
sys.path.insert(0, {root!r})  # runout from the baseline tree
base, column = b.column_positions()
r = b.time_ours(base, column, {steps}, {threads}, {parallel!r}, {per_call!r})
import runout
r["runout_file"] = runout.__file__
print("RESULT", json.dumps(r))
"""


def time_baseline(
    root: str, steps: int, threads: int, parallel: bool | None, per_call: bool
) -> dict:
    """:func:`time_ours` of the ``runout`` in another source tree, in a subprocess."""
    code = BASELINE_SNIPPET.format(
        bench=str(HERE),
        root=str(root),
        steps=steps,
        threads=threads,
        parallel=parallel,
        per_call=per_call,
    )
    return chute.run_in_tree(code, root)


# ---------------------------------------------------------------- LAMMPS
def write_data(path: Path, base: np.ndarray, column: np.ndarray) -> None:
    """LAMMPS data file: our ``(x, z)`` as LAMMPS's ``(x, y)``; the base is type 2."""
    pos = np.vstack([base, column])
    lo = pos.min(0) - 20.0
    hi = pos.max(0) + 20.0
    lines = [
        "LAMMPS data file: runout.dem 2-D column benchmark (frozen base = type 2)",
        "",
        f"{pos.shape[0]} atoms",
        "2 atom types",
        "",
        f"{lo[0]:.10f} {hi[0]:.10f} xlo xhi",
        f"{lo[1] - 20.0:.10f} {hi[1]:.10f} ylo yhi",
        "-0.5 0.5 zlo zhi",
        "",
        "Atoms # sphere: id type diameter density x y z",
        "",
    ]
    nb = base.shape[0]
    for i, p in enumerate(pos):
        t = 2 if i < nb else 1
        lines.append(f"{i + 1} {t} 1.0 {chute.DENSITY:.12f} {p[0]:.10f} {p[1]:.10f} 0.0")
    path.write_text("\n".join(lines) + "\n")


def lammps_deck(steps: int) -> str:
    """The LAMMPS input of the column (``processors * * 1``: a 2-D decomposition)."""
    return f"""# runout.dem benchmark: 2-D column collapse, written by dem_column_2d.py
units           lj
dimension       2
atom_style      sphere
boundary        f f p
newton          off
comm_modify     vel yes
processors      * * 1
read_data       data.column
pair_style      gran/hooke/history {chute.KN} NULL {chute.GAMMA_N} NULL {chute.MU} 0
pair_coeff      * *
neighbor        {SKIN} bin
neigh_modify    every 1 delay 0 check yes exclude type 2 2
timestep        {DT}
group           bottom type 2
group           active subtract all bottom
fix             1 all gravity {GRAVITY} vector 0 -1 0
fix             2 bottom freeze
fix             3 active nve/sphere
fix             4 all enforce2d
thermo          {max(steps // 2, 1)}
run             10
run             {steps}
"""


def _ms(r: dict | None) -> float:
    if not r or "error" in r:
        return math.nan
    return 1e3 * r["seconds"] / r["steps"]


def _cpu_ms(r: dict | None) -> float:
    """CPU milliseconds per step (per rank for LAMMPS: loop time × its "CPU use")."""
    if not r or "error" in r:
        return math.nan
    if "cpu_seconds" in r:
        return 1e3 * r["cpu_seconds"] / r["steps"]
    if r.get("cpu_use_percent") is not None:
        return 1e3 * r["seconds"] * r["cpu_use_percent"] / 100.0 / r["steps"]
    return math.nan


def _best_cpu(runs: list) -> dict | None:
    """The run with the least CPU time per step."""
    ok = [r for r in runs if r and "error" not in r and not math.isnan(_cpu_ms(r))]
    return min(ok, key=_cpu_ms) if ok else None


def _git_commit() -> str | None:
    out = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    return out.stdout.strip() or None


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring) and write its JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="few steps and repeats")
    ap.add_argument("--no-external", action="store_true", help="skip LAMMPS")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--baseline", default=None, help="another source tree holding runout/")
    ap.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "dem_column_2d.json"))
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.repeats = 500, 2

    import numba

    base, column = column_positions()
    n = base.shape[0] + column.shape[0]
    results: dict = {
        "scene": {
            "n_mobile": int(column.shape[0]),
            "n_frozen": int(base.shape[0]),
            "steps": args.steps,
            "dt": DT,
            "kn": chute.KN,
            "kt": chute.KT,
            "gamma_n": chute.GAMMA_N,
            "gamma_t": chute.GAMMA_T,
            "mu": chute.MU,
            "skin": SKIN,
        },
        "machine": {"cpus": os.cpu_count(), "numba": numba.__version__, "shared": True},
        "protocol": (
            "every run from the initial state (new simulation, 10 untimed steps, then the "
            "timed steps; LAMMPS: run 10, run steps); ours, baseline and LAMMPS runs "
            "interleaved, best of the repeats of each"
        ),
        "commit": _git_commit(),
        "baseline_tree": args.baseline,
    }
    print(f"2-D column: {column.shape[0]} disks on {base.shape[0]} frozen, {args.steps} steps")
    lmp = None if args.no_external else shutil.which("lmp")
    work = Path(tempfile.mkdtemp(prefix="dem_column_2d_"))
    write_data(work / "data.column", base, column)
    if args.baseline:  # warm the baseline's Numba cache (not timed)
        time_baseline(args.baseline, 2, 1, None, False)
    # (key, threads, parallel, per_call, LAMMPS ranks timed alongside)
    configs = [
        ("1", 1, None, False, 1),
        ("2", 2, None, False, 2),
        ("2_parallel", 2, True, False, 0),
        ("1_per_call", 1, None, True, 0),
    ]
    runs: dict[str, list] = {}
    for _ in range(args.repeats):  # interleaved
        for key, threads, par, per_call, ranks in configs:
            steps = args.steps // 4 if per_call else args.steps
            runs.setdefault(key, []).append(time_ours(base, column, steps, threads, par, per_call))
            if args.baseline:
                runs.setdefault("baseline_" + key, []).append(
                    time_baseline(args.baseline, steps, threads, par, per_call)
                )
            if lmp and ranks:
                runs.setdefault(f"lammps_{ranks}", []).append(
                    chute.run_external(lmp, lammps_deck(args.steps), work, ranks, "column")
                )
    best = {k: chute._best(v) for k, v in runs.items()}
    results["runs"] = best
    table = []
    for key, *_, ranks in configs:
        ours = _ms(best[key])
        row = {"config": key, "ours_ms_per_step": ours}
        row["ours_cpu_ms_per_step"] = _cpu_ms(_best_cpu(runs[key]))
        if args.baseline:
            row["baseline_ms_per_step"] = _ms(best.get("baseline_" + key))
            row["baseline_cpu_ms_per_step"] = _cpu_ms(_best_cpu(runs["baseline_" + key]))
        if ranks:
            ref = _ms(best.get(f"lammps_{ranks}"))
            row["lammps_ranks"] = ranks
            row["lammps_ms_per_step"] = ref
            row["ratio_lammps_over_ours"] = ref / ours
            row["ratio_lammps_1_rank_over_ours"] = _ms(best.get("lammps_1")) / ours
            row["lammps_cpu_ms_per_step_per_rank"] = _cpu_ms(_best_cpu(runs[f"lammps_{ranks}"]))
            lam = best.get(f"lammps_{ranks}") or {}
            row["lammps_cpu_use_percent"] = lam.get("cpu_use_percent")
            row["lammps_processor_grid"] = lam.get("processor_grid")
        table.append(row)
        print(json.dumps(row))
    results["table"] = table

    if not args.no_scaling:
        scaling = []
        steps = 200 if args.quick else 1000
        for width, rows in ((10, 10), (20, 21), (40, 41), (80, 82)):
            b_, c_ = column_positions(width, rows, n_base=max(301, 4 * width))
            nn = b_.shape[0] + c_.shape[0]
            entry = {"n": nn, "steps": steps}
            for threads in (1, 2):
                r = chute._best(
                    [time_ours(b_, c_, steps, threads) for _ in range(max(args.repeats // 2, 1))]
                )
                entry[f"us_per_particle_step_{threads}"] = 1e6 / r["particle_steps_per_s"]
                entry[f"ms_per_step_{threads}"] = r["ms_per_step"]
                entry[f"parallel_kernels_{threads}"] = r["parallel_kernels"]
            scaling.append(entry)
            print(json.dumps(entry))
        results["scaling"] = scaling

    print(
        "\n| run | ours (ms/step) | baseline | LAMMPS (ms/step) | LAMMPS / ours "
        "| CPU ms/step: ours | baseline | LAMMPS per rank |"
    )
    print("|---|---|---|---|---|---|---|---|")
    nan = math.nan
    for row in table:
        print(
            f"| {row['config']} | {row['ours_ms_per_step']:.4f} "
            f"| {row.get('baseline_ms_per_step', nan):.4f} "
            f"| {row.get('lammps_ms_per_step', nan):.4f} "
            f"| {row.get('ratio_lammps_over_ours', nan):.2f} "
            f"| {row['ours_cpu_ms_per_step']:.4f} | {row.get('baseline_cpu_ms_per_step', nan):.4f}"
            f" | {row.get('lammps_cpu_ms_per_step_per_rank', nan):.4f} |"
        )
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2, default=float))
    print(f"\nwritten {out} ({n} particles)")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
