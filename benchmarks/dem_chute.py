"""DEM performance benchmark: the LAMMPS ``bench/in.chute`` scene, ours vs LAMMPS/LIGGGHTS.

Scene (Silbert et al. 2001, as in LAMMPS's ``bench/in.chute``): 32,000 spheres of diameter
1 (mass 1) on a frozen base layer, periodic in x and y, gravity 1 tilted 26° (the chute),
linear spring–dashpot with tangential history: k_n = 2e5, k_t = 2/7 k_n, γ_n = 50,
γ_t = γ_n/2 (LAMMPS damping ``m_eff γ v``), μ = 0.5, dt = 1e-4, skin 0.1, reduced units.
The initial state is an fcc packing (spacing 0.9999 d, so contacts are active from the
start) whose bottom (111) layer is frozen; the same positions go to both codes.

A Hertz–Mindlin variant (E = 1e7, ν = 0.25, e = 0.9, μ = 0.5) runs against LIGGGHTS
(``pair_style gran model hertz tangential history``).

Reported: particle-steps per second (all particles, frozen ones included, as LAMMPS's
"atom-steps") on 1 and 2 threads, the first-call compile time (a fresh process with an
empty Numba cache), the ratio to LAMMPS on 1 process and on 2 MPI ranks, and the cost per
particle-step for N = 1e3 … 1e5. The peers' decks say ``processors * * 1``: the box is
tall (1 000 above the flow), and LAMMPS's default 2-rank grid split it along z, leaving one
rank with every particle (2 ranks then ran no faster than 1). Each peer run records its
processor grid and the "CPU use" LAMMPS reports: well below 100 % means that its ranks did
not each have a core (a machine shared with other work), and then the 2-thread ratio to
the peer on 1 process (``ratio_to_1_rank``) is the fair one.

Protocol: every timed run starts from the same initial state, as LAMMPS does (a new
simulation, 10 untimed steps — compilation from the cache and the first neighbour list —
then ``--steps`` timed steps); the repeats of ours and of LAMMPS/LIGGGHTS (and of the
``--baseline`` code) are interleaved, and the best of ``--repeats`` of each is kept, so
that the load of a shared machine affects them alike. The N-scaling runs the same number
of steps from the same kind of initial state for every N (the cost per particle-step of
the chute changes as its packing evolves, so unequal step counts would not compare).

Run from the repository root::

    python benchmarks/dem_chute.py            # full benchmark (several minutes)
    python benchmarks/dem_chute.py --quick    # smaller, for a smoke test
    # also time another source tree (e.g. an older commit) in the same run:
    git archive <commit> runout | tar -x -C /tmp/base
    python benchmarks/dem_chute.py --baseline /tmp/base

Results go to ``benchmarks/results/dem_chute.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

KN = 2e5
KT = 2.0 / 7.0 * KN
GAMMA_N = 50.0
GAMMA_T = 0.5 * GAMMA_N
MU = 0.5
DT = 1e-4
SKIN = 0.1
ANGLE = 26.0
DENSITY = 6.0 / math.pi  # mass 1 for diameter 1
HERTZ_E = 1e7
HERTZ_NU = 0.25
HERTZ_E_REST = 0.9


def chute_positions(n_total: int, lx: float = 40.0, rows: int = 24, spacing: float = 0.9999):
    """An fcc packing, (111) layers parallel to the base; the first layer is the base.

    Returns positions (n_total, 3), the frozen mask and the box (lx, ly, lz).
    """
    a = spacing
    nx = round(lx / a)
    lx = nx * a
    ly = rows * a * math.sqrt(3) / 2
    dz = a * math.sqrt(2.0 / 3.0)
    per_layer = nx * rows
    nlayers = math.ceil(n_total / per_layer)
    pts = []
    for k in range(nlayers):
        shift = k % 3
        ox = (shift * 0.5) * a
        oy = shift * a * math.sqrt(3) / 6
        for j in range(rows):
            for i in range(nx):
                x = (i + 0.5 * (j % 2)) * a + ox
                y = j * a * math.sqrt(3) / 2 + oy
                pts.append((x % lx, y % ly, 0.5 + k * dz))
                if len(pts) == n_total:
                    break
            if len(pts) == n_total:
                break
        if len(pts) == n_total:
            break
    pos = np.array(pts)
    frozen = np.zeros(n_total, dtype=bool)
    frozen[:per_layer] = True
    lz = float(pos[:, 2].max() + 2.0)
    return pos, frozen, (lx, ly, lz)


def linear_materials():
    from runout.dem import LinearSpringDashpot

    # LAMMPS damping force m_eff γ v; ours 2 ζ √(k m_eff) v: ζ = γ √m_eff / (2 √k).
    # Mobile pairs m_eff = 1/2; with a frozen particle m_eff = 1. The arithmetic-mean
    # mixing rule then gives the base material ζ_b = 2 ζ(m_eff=1) − ζ(1/2).
    zf = GAMMA_N * math.sqrt(0.5) / (2 * math.sqrt(KN))
    zb = 2 * GAMMA_N / (2 * math.sqrt(KN)) - zf
    ztf = GAMMA_T * math.sqrt(0.5) / (2 * math.sqrt(KT))
    ztb = 2 * GAMMA_T / (2 * math.sqrt(KT)) - ztf
    flow = LinearSpringDashpot(
        normal_stiffness=KN, damping_ratio=zf, friction=MU, tangential_damping_ratio=ztf
    )
    base = LinearSpringDashpot(
        normal_stiffness=KN, damping_ratio=zb, friction=MU, tangential_damping_ratio=ztb
    )
    return flow, base


def hertz_materials():
    from runout.dem import HertzMindlin

    m = HertzMindlin(
        youngs_modulus=HERTZ_E, poisson_ratio=HERTZ_NU, restitution=HERTZ_E_REST, friction=MU
    )
    return m, m


def build_sim(pos, frozen, box, law="linear"):
    from runout.dem import Simulation

    g = (math.sin(math.radians(ANGLE)), 0.0, -math.cos(math.radians(ANGLE)))
    lx, ly, lz = box
    sim = Simulation(
        dim=3,
        gravity=g,
        dt=DT,
        domain=((0, 0, -5.0), (lx, ly, lz + 1000.0)),
        periodic=(True, True, False),
        skin=SKIN,
        energy_growth_limit=0.0,
    )
    flow, base = linear_materials() if law == "linear" else hertz_materials()
    sim.add_particles(
        pos[frozen], 0.5, density=DENSITY, material=base, fixed=True, overlap_tolerance=1e-3
    )
    sim.add_particles(pos[~frozen], 0.5, density=DENSITY, material=flow, overlap_tolerance=1e-3)
    return sim


def time_ours(pos, frozen, box, steps, threads, law="linear", spatial_sort=None):
    """One timed run from the initial state: a new simulation, 10 untimed steps, ``steps``."""
    import numba

    numba.set_num_threads(threads)
    sim = build_sim(pos, frozen, box, law)
    if spatial_sort is not None:
        sim.spatial_sort = spatial_sort
    sim.step(10)  # compile (cached) and first neighbour list
    t0 = time.perf_counter()
    sim.step(steps)
    sec = time.perf_counter() - t0
    return {
        "seconds": sec,
        "steps": steps,
        "particle_steps_per_s": pos.shape[0] * steps / sec,
        "rebuilds": sim.n_rebuilds,
        "contacts_per_particle": 2.0 * len(sim.contact_pairs()) / pos.shape[0],
        "threads": threads,
        "parallel_kernels": bool(sim._ipar[8]),
        "spatially_sorted": bool(getattr(sim, "_sorted", False)),
    }


def _best(runs):
    ok = [r for r in runs if r and "error" not in r]
    if not ok:
        return runs[-1] if runs else None
    best = dict(min(ok, key=lambda r: r["seconds"]))
    best["repeats"] = len(ok)
    return best


BASELINE_SNIPPET = r"""
import json, sys
sys.path.insert(0, {bench!r})
import dem_chute as b
sys.path.insert(0, {root!r})  # runout from the baseline tree
pos, frozen, box = b.chute_positions({n})
r = b.time_ours(pos, frozen, box, {steps}, {threads}, {law!r})
import runout
r["runout_file"] = runout.__file__
print("RESULT", json.dumps(r))
"""


def time_baseline(root, n, steps, threads, law):
    """:func:`time_ours` of the ``runout`` in another source tree, in a subprocess."""
    code = BASELINE_SNIPPET.format(
        bench=str(Path(__file__).resolve().parent),
        root=str(root),
        n=n,
        steps=steps,
        threads=threads,
        law=law,
    )
    return run_in_tree(code, root)


def run_in_tree(code: str, root) -> dict:
    """Run ``code`` in a subprocess with ``root`` first on the path; its ``RESULT {json}``
    line, or the end of its stderr as ``{"error": ...}``."""
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=3600
    )
    for line in out.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return {"error": out.stderr[-2000:]}


# ---------------------------------------------------------------- LAMMPS / LIGGGHTS decks
def write_data(path: Path, pos, frozen, box):
    lx, ly, lz = box
    lines = [
        "LAMMPS data file: runout.dem chute benchmark (fcc, frozen base = type 2)",
        "",
        f"{pos.shape[0]} atoms",
        "2 atom types",
        "",
        f"0 {lx:.10f} xlo xhi",
        f"0 {ly:.10f} ylo yhi",
        f"-5 {lz + 1000.0:.10f} zlo zhi",
        "",
        "Atoms # sphere: id type diameter density x y z",
        "",
    ]
    for i, (p, f) in enumerate(zip(pos, frozen, strict=True)):
        lines.append(
            f"{i + 1} {2 if f else 1} 1.0 {DENSITY:.12f} {p[0]:.10f} {p[1]:.10f} {p[2]:.10f}"
        )
    path.write_text("\n".join(lines) + "\n")


def lammps_deck(steps: int) -> str:
    return f"""# runout.dem benchmark: chute flow (LAMMPS bench/in.chute setup), by dem_chute.py
units           lj
atom_style      sphere
boundary        p p f
newton          off
comm_modify     vel yes
processors      * * 1
read_data       data.chute
pair_style      gran/hooke/history {KN} NULL {GAMMA_N} NULL {MU} 0
pair_coeff      * *
neighbor        {SKIN} bin
neigh_modify    every 1 delay 0 check yes exclude type 2 2
timestep        {DT}
group           bottom type 2
group           active subtract all bottom
fix             1 all gravity 1.0 chute {ANGLE}
fix             2 bottom freeze
fix             3 active nve/sphere
thermo          {max(steps // 2, 1)}
run             10
run             {steps}
"""


def liggghts_deck(steps: int) -> str:
    gx = math.sin(math.radians(ANGLE))
    gz = -math.cos(math.radians(ANGLE))
    e = HERTZ_E_REST
    return f"""# runout.dem benchmark: Hertz–Mindlin chute for LIGGGHTS, written by dem_chute.py
atom_style      granular
atom_modify     map array
boundary        p p f
newton          off
communicate     single vel yes
processors      * * 1
units           si
read_data       data.chute
neighbor        {SKIN} bin
neigh_modify    delay 0 exclude type 2 2
fix m1 all property/global youngsModulus peratomtype {HERTZ_E} {HERTZ_E}
fix m2 all property/global poissonsRatio peratomtype {HERTZ_NU} {HERTZ_NU}
fix m3 all property/global coefficientRestitution peratomtypepair 2 {e} {e} {e} {e}
fix m4 all property/global coefficientFriction peratomtypepair 2 {MU} {MU} {MU} {MU}
pair_style      gran model hertz tangential history
pair_coeff      * *
timestep        {DT}
group           bottom type 2
group           active subtract all bottom
fix             grav all gravity 1.0 vector {gx} 0.0 {gz}
fix             integr active nve/sphere
thermo          {max(steps // 2, 1)}
run             10
run             {steps}
"""


LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
GRID = re.compile(r"(\d+ by \d+ by \d+) MPI processor grid")
CPU_USE = re.compile(r"([0-9.]+)% CPU use with (\d+) MPI tasks")


def run_external(exe: str, deck: str, workdir: Path, ranks: int, tag: str):
    (workdir / f"in.{tag}").write_text(deck)
    cmd = [exe, "-in", f"in.{tag}", "-log", "none"]
    if ranks > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            return None
        cmd = [
            mpirun,
            "--allow-run-as-root",
            "--oversubscribe",
            "--bind-to",
            "core",
            "-np",
            str(ranks),
            *cmd,
        ]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, env=env, timeout=3600)
    loops = LOOP.findall(out.stdout)
    if out.returncode != 0 or not loops:
        return {"error": (out.stdout[-2000:] + out.stderr[-2000:])}
    sec, procs, steps, atoms = loops[-1]
    sec, steps, atoms = float(sec), int(steps), int(atoms)
    grid = GRID.findall(out.stdout)
    cpu = CPU_USE.findall(out.stdout)
    return {
        "seconds": sec,
        "steps": steps,
        "particle_steps_per_s": atoms * steps / sec,
        "ranks": int(procs),
        # the domain decomposition, and the CPU time per wall time of the timed run (%):
        # well below 100 means the ranks did not each have a core (a shared machine)
        "processor_grid": grid[-1] if grid else None,
        "cpu_use_percent": float(cpu[-1][0]) if cpu else None,
        "load_average": os.getloadavg()[0],
    }


# ---------------------------------------------------------------- compile time
COMPILE_SNIPPET = r"""
import sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
import numpy as np
from benchmarks.dem_chute import chute_positions, build_sim
t_import = time.perf_counter() - t0
pos, frozen, box = chute_positions(2400, lx=20.0, rows=12)
sim = build_sim(pos, frozen, box)
sim.parallel = {parallel}
t0 = time.perf_counter(); sim.step(1); t_first = time.perf_counter() - t0
t0 = time.perf_counter(); sim.step(1); t_second = time.perf_counter() - t0
print(t_import, t_first, t_second)
"""


def compile_time(parallel: bool):
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        code = COMPILE_SNIPPET.format(root=str(ROOT), parallel=parallel)
        out = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
            timeout=1800,
        )
        if out.returncode != 0:
            return {"error": out.stderr[-2000:]}
        t_import, t_first, t_second = (float(v) for v in out.stdout.split()[-3:])
        # the same code again with the now-warm cache: loading instead of compiling
        out2 = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
            timeout=1800,
        )
        t_cached = float(out2.stdout.split()[-2]) if out2.returncode == 0 else math.nan
    return {
        "first_call_s": t_first,
        "compile_s": t_first - t_second,
        "first_call_cached_s": t_cached,
        "import_s": t_import,
    }


def _git_commit():
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True
        )
        return out.stdout.strip() or None
    except OSError:
        return None


# ---------------------------------------------------------------- main
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=32000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="small scene, few steps")
    ap.add_argument("--no-external", action="store_true", help="skip LAMMPS/LIGGGHTS")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--no-compile", action="store_true")
    ap.add_argument(
        "--baseline",
        default=None,
        help="another source tree holding runout/ (e.g. an older commit) to time alike",
    )
    ap.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "dem_chute.json"))
    args = ap.parse_args(argv)
    if args.quick:
        args.n, args.steps, args.repeats = 4000, 200, 1

    import numba

    results = {
        "scene": {
            "n": args.n,
            "steps": args.steps,
            "dt": DT,
            "kn": KN,
            "kt": KT,
            "gamma_n": GAMMA_N,
            "gamma_t": GAMMA_T,
            "mu": MU,
            "angle_deg": ANGLE,
            "skin": SKIN,
        },
        "machine": {
            "cpus": os.cpu_count(),
            "numba": numba.__version__,
            "threading_layer_default": numba.config.THREADING_LAYER,
        },
        "protocol": (
            "every run from the initial state (new simulation, 10 untimed steps, then the "
            "timed steps; LAMMPS: run 10, run steps); ours, baseline and external runs "
            "interleaved, best of the repeats of each"
        ),
        "commit": _git_commit(),
    }
    if args.baseline:
        results["baseline_tree"] = str(args.baseline)
    pos, frozen, box = chute_positions(args.n)
    print(
        f"chute: {args.n} spheres ({int(frozen.sum())} frozen), box {box[0]:.2f} x "
        f"{box[1]:.2f}, {args.steps} steps, best of {args.repeats}"
    )

    if not args.no_compile:
        for par in (False, True):
            r = compile_time(par)
            results[f"compile_{'parallel' if par else 'serial'}"] = r
            print(
                f"first call, cold Numba cache ({'parallel' if par else 'serial'} path): "
                f"{r.get('first_call_s', float('nan')):.1f} s "
                f"(cached: {r.get('first_call_cached_s', float('nan')):.2f} s)"
            )

    lmp = shutil.which("lmp")
    lig = shutil.which("liggghts")
    work = Path(tempfile.mkdtemp(prefix="dem_chute_"))
    write_data(work / "data.chute", pos, frozen, box)
    rows = []
    if args.baseline:  # warm the baseline's Numba cache (not timed)
        time_baseline(args.baseline, 2400, 2, 1, "linear")
    for law, exe, deck in (
        ("linear", lmp, lammps_deck(args.steps)),
        ("hertz", lig, liggghts_deck(args.steps)),
    ):
        ext_1 = None
        for threads in (1, 2):
            runs_o, runs_b, runs_e = [], [], []
            for _ in range(args.repeats):  # interleaved
                runs_o.append(time_ours(pos, frozen, box, args.steps, threads, law))
                if args.baseline:
                    runs_b.append(time_baseline(args.baseline, args.n, args.steps, threads, law))
                if exe and not args.no_external:
                    runs_e.append(run_external(exe, deck, work, threads, law))
            ours, base, ext = _best(runs_o), _best(runs_b), _best(runs_e)
            ratio = None
            if ext and "error" not in ext:
                ratio = ours["particle_steps_per_s"] / ext["particle_steps_per_s"]
            entry = {
                "ours": ours,
                "external": ext,
                "ratio": ratio,
                "external_code": Path(exe).name if exe else None,
            }
            if threads == 1:
                ext_1 = ext
            elif ext_1 and "error" not in ext_1:
                # ours on 2 threads against the peer on 1 process: the fair ratio when the
                # peer's 2 ranks did not have a core each (cpu_use_percent well below 100)
                entry["ratio_to_1_rank"] = (
                    ours["particle_steps_per_s"] / ext_1["particle_steps_per_s"]
                )
            if args.baseline:
                entry["baseline"] = base
                if base and "error" not in base and ext and "error" not in ext:
                    entry["baseline_ratio"] = (
                        base["particle_steps_per_s"] / ext["particle_steps_per_s"]
                    )
            results[f"{law}_{threads}"] = entry
            rows.append((law, threads, ours, ext, ratio, base))
            ext_s = (
                f"{ext['particle_steps_per_s'] / 1e6:8.3f}"
                if ext and "error" not in ext
                else "   n/a  "
            )
            base_s = ""
            if base and "error" not in base:
                base_s = f"  (baseline {base['particle_steps_per_s'] / 1e6:.3f} M/s)"
            print(
                f"{law:7s} {threads} thr/rank: ours {ours['particle_steps_per_s'] / 1e6:7.3f}"
                f" M/s  {'LAMMPS' if law == 'linear' else 'LIGGGHTS'} {ext_s} M/s  ratio "
                f"{ratio if ratio is None else round(ratio, 3)}  (contacts/particle "
                f"{ours['contacts_per_particle']:.2f}, rebuilds {ours['rebuilds']}){base_s}"
            )
            if ext and "error" in ext:
                print("   external run failed:", ext["error"][-400:])
            if base and "error" in base:
                print("   baseline run failed:", base["error"][-400:])

    if not args.no_scaling:
        scaling = []
        steps = 50 if args.quick else 200
        for n in [1000, 10000, 30000] if args.quick else [1000, 3000, 10000, 30000, 100000]:
            # ~10 layers deep: the area grows with N
            per_layer = n / 10
            lx = math.sqrt(per_layer * 2.0 * math.sqrt(3) / 2) * 1.0
            rows_ = max(4, round(per_layer / lx))
            rows_ += rows_ % 2
            p, f, b = chute_positions(n, lx=lx, rows=rows_)
            entry = {"n": n, "steps": steps}
            configs = (("1", 1, None), ("2", 2, None), ("1_unsorted", 1, False))
            runs = {key: [] for key, _, _ in configs}
            for _ in range(args.repeats):  # interleaved
                for key, threads, srt in configs:
                    runs[key].append(time_ours(p, f, b, steps, threads, "linear", srt))
            for key, _, _ in configs:
                best = _best(runs[key])
                entry[f"us_per_particle_step_{key}"] = 1e6 / best["particle_steps_per_s"]
                entry[f"sorted_{key}"] = best["spatially_sorted"]
            scaling.append(entry)
            print(
                f"N = {n:7d}: {entry['us_per_particle_step_1']:.3f} µs/particle-step (1 thr)"
                f", {entry['us_per_particle_step_2']:.3f} (2 thr), "
                f"{entry['us_per_particle_step_1_unsorted']:.3f} (1 thr, no spatial sort)"
            )
        results["scaling"] = scaling

    print(
        "\n| scene | threads/ranks | baseline | ratio | ours (M particle-steps/s) | "
        "reference | ratio |"
    )
    print("|---|---|---|---|---|---|---|")
    for law, threads, ours, ext, ratio, base in rows:
        ok = ext and "error" not in ext
        ref = f"{ext['particle_steps_per_s'] / 1e6:.3f}" if ok else "n/a"
        b_s, br_s = "n/a", "n/a"
        if base and "error" not in base:
            b_s = f"{base['particle_steps_per_s'] / 1e6:.3f}"
            if ok:
                br_s = f"{base['particle_steps_per_s'] / ext['particle_steps_per_s']:.2f}"
        print(
            f"| {law} | {threads} | {b_s} | {br_s} | {ours['particle_steps_per_s'] / 1e6:.3f} "
            f"| {ref} | {'n/a' if ratio is None else f'{ratio:.2f}'} |"
        )
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(json.dumps(results, indent=2, default=float))
    print(f"\nwritten {args.output}")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
