"""The charts of runout bench: files, labels that do not overlap, the Pareto front."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from runout.bench.chart import fitted_order, pareto_front, work_precision_chart, write_charts
from runout.bench.run import COLUMNS, to_dataset


def _rows():
    rows = []
    for order, scale in ((1, 1.0), (2, 0.3)):
        for n in (50, 100, 200, 400):
            rows.append({c: np.nan for c in COLUMNS} | {
                "method": "depthavg", "code": "runout", "case": "ritter", "order": order,
                "resolution": n, "dx": 20.0 / n, "updates": n * n * 0.7, "steps": n,
                "wall_time_best": 1e-5 * n * n * order, "error_name": "l1_thickness",
                "error": scale * (50.0 / n) ** order, "status": "stable", "note": "",
                "setting": f"n={n}", "resolution_unit": "cells",
            })  # fmt: skip
    rows[0] |= {"status": "silently-wrong"}
    rows[1] |= {"status": "detected-unstable", "error": np.nan}
    for f, e in ((0.01, 1e-4), (0.1, 1e-3), (2.0, np.nan)):
        rows.append({c: np.nan for c in COLUMNS} | {
            "method": "dem", "code": "runout", "case": "impact-linear-wall", "order": 2,
            "resolution": 1, "dt_over_critical": f, "updates": 10 / f, "steps": 10 / f,
            "wall_time_best": 1e-4 / f, "error_name": "restitution_error", "error": e,
            "restitution_error": e, "contact_time_error": 3 * e, "note": "", "setting": "",
            "status": "stable" if f < 1 else "detected-unstable", "resolution_unit": "",
        })  # fmt: skip
    return rows


def test_charts_are_written_as_png_and_svg(tmp_path):
    written = write_charts(to_dataset(_rows()), tmp_path)
    names = {p.name for p in written}
    for stem in ("work_precision_ritter", "work_precision_impact-linear-wall", "convergence",
                 "dem_dt"):  # fmt: skip
        assert {f"{stem}.png", f"{stem}.svg"} <= names
    assert all(p.stat().st_size > 1000 for p in written)


def test_point_labels_do_not_overlap(tmp_path):
    _, boxes = work_precision_chart(to_dataset(_rows()), "ritter", tmp_path / "wp.png")
    assert len(boxes) == 2 * 6  # the stable points of both panels, each labelled
    for a, b in itertools.combinations(boxes, 2):
        w = min(a[2], b[2]) - max(a[0], b[0])
        h = min(a[3], b[3]) - max(a[1], b[1])
        assert not (w > 0 and h > 0), (a, b)


def test_pareto_front_and_fitted_order():
    cost = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    error = np.array([5.0, 6.0, 2.0, np.nan, 1.0])
    np.testing.assert_array_equal(pareto_front(cost, error), [0, 2, 4])
    dx = np.array([0.4, 0.2, 0.1])
    assert fitted_order(dx, 3.0 * dx**1.5) == pytest.approx(1.5)
