"""The bench report: sentences decided by the numbers, and the page."""

from __future__ import annotations

import math

import pandas as pd
import xarray as xr

from runout.bench.report import summarise_case, write_report


def _row(code, order, setting, error, updates, wall, status="stable"):
    return {"case": "ritter", "code": code, "order": order, "setting": setting,
            "error_name": "l1_thickness", "error": error, "updates": updates,
            "wall_time_best": wall, "status": status, "note": ""}  # fmt: skip


ROWS = [
    _row("runout", 1, "n=50", 0.03, 1e3, 0.001),
    _row("runout", 2, "n=200", 0.003, 1e5, 0.02),
    _row("runout", 2, "n=400", math.nan, 4e5, 0.05, "detected-unstable"),
    _row("peer", 1, "n=50", 0.1, 1e3, 0.03),
    _row("ANUGA", 0, "", math.nan, math.nan, math.nan, "absent"),
]


def test_sentences_follow_the_numbers():
    lines = summarise_case(ROWS)
    assert lines[0].startswith("Most accurate runout: l1_thickness 0.003 (order 2, n=200)")
    assert lines[1].startswith("Most accurate peer: l1_thickness 0.1")
    # the cheapest within ten times the best error (0.03): runout order 1 n=50, 1e3 updates
    assert "Cheapest within ten times the best error: runout order 1 n=50" in lines[2]
    assert "1 run(s) stopped with an error: runout order 2 n=400" in lines[3]
    assert lines[4] == "Peers not installed here: ANUGA."


def test_a_case_without_a_stable_run_says_so():
    assert (
        summarise_case([_row("runout", 1, "n=50", math.nan, 1e3, 0.1, "silently-wrong")])[0]
        == "No run of this case finished stable."
    )


def test_report_page_has_the_machine_and_the_tables(tmp_path):
    ds = xr.Dataset.from_dataframe(pd.DataFrame(ROWS).rename_axis("row"))
    ds.attrs.update({"machine": "test-box", "cpu_count": 2, "ladder": "quick"})
    page = write_report(ds, tmp_path / "run", path=tmp_path / "docs" / "benchmarks.md")
    text = page.read_text()
    assert "| machine | test-box |" in text and "| cores | 2 |" in text
    assert "## ritter" in text
    assert "| runout | 2 | n=200 | l1_thickness 0.003 | 0.02 | 5e+06 | stable |" in text
