"""The Bingham slump's slow phase against its inertia-less limit.

The slump of ``tests/depthavg/test_yield_equilibria.py`` (τ_y 400 Pa, μ_B 300 Pa s,
ρ 2000 kg/m³, a 4 m × 1 m column against a wall on a flat bed, dx 5 cm, default
settings) is run to rest, and :func:`runout.depthavg.analytic.lubrication_layer` (the
same closure without inertia) is run

* from the released column, at dx 5 cm and (from its 5 s state) 2.5 cm, to 300 s: how
  fast the model's own slow dynamics come to rest;
* from the solver's state at 20, 30 and 40 s, for 40 s: whether the solver's slow phase
  moves faster than that limit;

and the solver's slump is also run at dx 10 and 2.5 cm: whether its time to rest, against
the time its front takes to reach 95 % of its final extent (t95), converges as the cells
shrink (the issue's criterion: at rest within 2 t95).

Fronts are the last cell thicker than the wet threshold (1e-4 m). Run:
``python benchmarks/depthavg_bingham_creep.py``; the table is printed and written to
``benchmarks/results/depthavg_bingham_creep.json``.
"""

from __future__ import annotations

import json
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # runout and the test scenes from this tree

import runout  # noqa: E402
from runout.depthavg import DepthAveragedFlow  # noqa: E402
from runout.depthavg.analytic import lubrication_layer  # noqa: E402
from tests.depthavg.scenes import BINGHAM_COLUMN, slump  # noqa: E402
from tests.depthavg.scenes import BINGHAM_MUD as MUD  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
(LENGTH, HEIGHT, DX), EXTENT = BINGHAM_COLUMN, 20.0
WET = 1e-4  # m: the default wet threshold, the fronts' thickness


def front(h: np.ndarray, dx: float) -> float:
    """Downstream edge of the last cell thicker than the wet threshold (m)."""
    x = (np.arange(h.size) + 0.5) * dx
    return float(x[h > WET].max() + 0.5 * dx)


def solver_slump(dx: float = DX, snapshots=(20.0, 30.0, 40.0), t_end: float = 200.0) -> dict:
    """The solver's slump at cell size ``dx``: fronts every 0.05 s, the rest time (at most
    ``t_end``), profiles at ``snapshots``."""
    grid = slump(LENGTH, HEIGHT, dx, EXTENT)
    flow = DepthAveragedFlow(grid, MUD)
    fronts, profiles = [], {}

    def record(f):
        row = grid.at_node["flow__thickness"].reshape(3, -1)[1, 1:-1]
        fronts.append((f.time, front(row, dx)))
        for t in snapshots:
            if f.time >= t and t not in profiles:
                profiles[t] = row.copy()

    end = flow.run_until(t_end, output_interval=0.05, callback=record)
    return {"rest": end, "fronts": np.array(fronts), "profiles": profiles}


def rest_and_t95(run: dict, dx: float) -> dict:
    """The rest time, final front and t95 of a :func:`solver_slump` run."""
    fr = run["fronts"]
    final = float(fr[-1, 1])
    t95 = float(fr[np.argmax(fr[:, 1] >= 0.95 * final), 0])
    return {"dx": dx, "rest": float(run["rest"]), "front": final, "t95": t95,
            "ratio": float(run["rest"]) / t95}  # fmt: skip


def lubrication_from_column() -> list[dict]:
    """The inertia-less limit from the released column to 300 s, at dx 5 and 2.5 cm."""
    out = []
    times = np.arange(0.0, 300.01, 0.5)
    x = (np.arange(round(EXTENT / DX)) + 0.5) * DX
    coarse = lubrication_layer(MUD, np.where(x < LENGTH, HEIGHT, 0.0), DX, times)
    fine_dx = 0.5 * DX
    xf = (np.arange(round(EXTENT / fine_dx)) + 0.5) * fine_dx
    start = int(np.flatnonzero(times >= 5.0)[0])
    h5 = np.maximum(np.interp(xf, x, coarse[start]), 0.0)
    h5 *= coarse[start].sum() * DX / (h5.sum() * fine_dx)
    fine = lubrication_layer(MUD, h5, fine_dx, times[start:])
    for dx, t, hs in ((DX, times, coarse), (fine_dx, times[start:], fine)):
        fr = np.array([front(h, dx) for h in hs])
        t95 = float(t[np.argmax(fr >= 0.95 * fr[-1])])
        out.append({"dx": dx, "t95": t95, "front_200": float(fr[np.argmin(abs(t - 200.0))]),
                    "front_300": float(fr[-1])})  # fmt: skip
    return out


def main() -> int:
    slump = solver_slump()
    fr = slump["fronts"]
    ours = rest_and_t95(slump, DX)
    final, t95 = ours["front"], ours["t95"]
    ladder = sorted(
        [ours] + [rest_and_t95(solver_slump(dx, (), 300.0), dx) for dx in (2.0 * DX, 0.5 * DX)],
        key=lambda r: -r["dx"],
    )
    rows = []
    for t0, h0 in sorted(slump["profiles"].items()):
        times = t0 + np.array([0.0, 20.0, 40.0])
        ref = lubrication_layer(MUD, np.maximum(h0, 0.0), DX, times)
        for t, h in zip(times, ref, strict=True):
            ours = float(fr[np.argmin(np.abs(fr[:, 0] - t)), 1])
            rows.append({"from": t0, "t": float(t), "solver_front": ours,
                         "limit_front": front(h, DX)})  # fmt: skip
    column = lubrication_from_column()
    lines = [
        f"solver: at rest at {slump['rest']:.2f} s, front {final:.3f} m, t95 {t95:.2f} s "
        f"({slump['rest'] / t95:.2f} x t95)",
        "| from (s) | t (s) | solver front (m) | inertia-less limit (m) |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {r['from']:.0f} | {r['t']:.0f} | {r['solver_front']:.3f} | {r['limit_front']:.3f} |"
        for r in rows
    ]
    lines += [
        f"inertia-less limit from the column, dx {c['dx']:g} m: t95 {c['t95']:.1f} s "
        f"(of its 300 s front), front {c['front_200']:.3f} m at 200 s, "
        f"{c['front_300']:.3f} m at 300 s"
        for c in column
    ]
    lines += ["", "| dx (m) | at rest (s) | t95 (s) | rest / t95 | final front (m) |",
              "|---|---|---|---|---|"]  # fmt: skip
    lines += [
        f"| {r['dx']:g} | {r['rest']:.2f} | {r['t95']:.2f} | {r['ratio']:.2f} | {r['front']:.3f} |"
        for r in ladder
    ]
    text = "\n".join(lines)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "depthavg_bingham_creep.json").write_text(
        json.dumps(
            {
                "runout_version": runout.__version__,
                "machine": platform.platform(),
                "solver": {"rest": slump["rest"], "front": final, "t95": t95},
                "from_solver_state": rows,
                "from_column": column,
                "resolution": ladder,
                "table": text,
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
