"""The ``runout bench`` subcommand."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_command"]


def _cmd_bench(args: argparse.Namespace) -> int:
    from runout.bench.cases import CASES
    from runout.bench.run import run_bench

    unknown = [c for c in args.cases or [] if c not in CASES]
    if unknown:
        print(
            f"runout: error: unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}",
            file=sys.stderr,
        )
        return 2
    out = Path(args.output_dir)
    ladder = "quick" if args.quick else "full"
    print(f"bench      {ladder} ladder into {out.resolve()}", flush=True)
    start = time.perf_counter()
    ds = run_bench(
        quick=args.quick,
        cases=args.cases,
        directory=out,
        repeat=args.repeat,
        charts=not args.no_charts,
        stability=not args.no_stability,
        progress=True,
        report=_docs_page(out) if args.docs else None,
    )
    statuses = ds["status"].values
    counts = {s: int((statuses == s).sum()) for s in sorted(set(statuses))}
    print(
        f"\n{ds.sizes['row']} rows: "
        + ", ".join(f"{n} {s}" for s, n in counts.items())
        + f"; compile (first calls) {ds.attrs['first_call_s_depthavg']:.1f} s depth-averaged, "
        f"{ds.attrs['first_call_s_dem']:.1f} s DEM; runs {ds.attrs['run_time_s']:.1f} s; "
        f"total {time.perf_counter() - start:.1f} s"
    )
    for path in sorted(out.iterdir()):
        print(f"  {path.resolve()}")
    return 0


def _docs_page(out: Path) -> Path | None:
    """``docs/benchmarks.md`` of the source checkout runout runs from (None outside one)."""
    import runout

    root = Path(runout.__file__).resolve().parents[1]
    if not (root / "pyproject.toml").exists() or not (root / "docs").is_dir():
        print("bench      --docs: not running from a source checkout; the report stays in "
              f"{out}", file=sys.stderr)  # fmt: skip
        return None
    return root / "docs" / "benchmarks.md"


def add_command(sub) -> None:
    """Add ``bench`` to the ``runout`` subparsers."""
    from runout.bench.cases import CASES

    bench = sub.add_parser(
        "bench",
        help="speed against accuracy, and stability, of the solvers on exact solutions",
        description="Run the verification cases of the depth-averaged solver and the DEM "
        "over a ladder of resolutions and time steps; write one table (bench.csv, "
        "bench.nc: errors against the exact solutions, wall times, updates, memory, "
        "status stable / detected-unstable / silently-wrong), the work-precision and "
        "convergence charts and the stability maps.",
    )
    bench.add_argument(
        "--quick", action="store_true", help="the short ladder (under two minutes on 2 cores)"
    )
    bench.add_argument(
        "--cases", nargs="+", metavar="CASE", help=f"only these cases ({', '.join(CASES)})"
    )
    bench.add_argument(
        "-o", "--output-dir", default="runout-bench", help="folder (default: %(default)s)"
    )
    bench.add_argument(
        "--repeat", type=int, default=None, help="timed repeats per run (default 3 quick, 5 full)"
    )
    bench.add_argument("--no-charts", action="store_true", help="write the table only")
    bench.add_argument("--no-stability", action="store_true", help="skip the stability maps")
    bench.add_argument(
        "--docs",
        action="store_true",
        help="also write the report to docs/benchmarks.md of the source checkout (the "
        "charts it links stay in the output folder)",
    )
    bench.set_defaults(func=_cmd_bench)
