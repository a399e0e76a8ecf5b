"""``runout ensemble``, ``runout hazard`` and ``runout compare`` through the CLI's main."""

from __future__ import annotations

import csv

import numpy as np
import xarray as xr

from runout.cli import main
from runout.hazard import read_manifest
from runout.scene.raster import read_raster
from tests.hazard.conftest import SCENE, SMALL

SETS = [a for o in SMALL for a in ("--set", o)]


def test_ensemble_then_hazard(tmp_path, warm, capsys):
    folder = tmp_path / "ens"
    argv = ["ensemble", SCENE, "--sweep", "rheology.friction_angle=18,22,-1",
            "--sample", "release.thickness=1:3", "--n", "2", "--workers", "0", *SETS,
            "-o", str(folder)]  # fmt: skip
    assert main(argv) == 0
    rows = read_manifest(folder)
    assert len(rows) == 6
    assert sorted(r["status"] for r in rows) == ["complete"] * 4 + ["failed"] * 2
    out = capsys.readouterr().out
    assert "4 complete, 2 failed" in out
    # a second run resumes: nothing to do but the failed ones, skipped when asked
    assert main([*argv, "--skip-failed"]) == 0
    assert "4 complete, 2 failed" in capsys.readouterr().out

    hazard = tmp_path / "maps"
    assert main(["hazard", str(folder), "--field", "flow__thickness_max", "--threshold", "0.5",
                 "--quantiles", "0.1", "0.5", "0.9", "--probability", "0.5",
                 "-o", str(hazard)]) == 0  # fmt: skip
    nc = hazard / "exceedance_flow__thickness_max_0.5.nc"
    png = hazard / "exceedance_flow__thickness_max_0.5.png"
    assert nc.is_file() and png.is_file() and png.stat().st_size > 10_000
    with xr.open_dataset(nc) as maps:
        p = maps["exceedance__flow__thickness_max"]
        assert p.attrs["scenarios"] == 4
        assert p.attrs["scenarios_failed"] == 2
        values = p.values[np.isfinite(p.values)]
        assert set(np.unique(values * 4).round(9)) <= {0.0, 1.0, 2.0, 3.0, 4.0}
        assert values.max() == 1.0
        assert "P50__flow__thickness_max" in maps and "intensity_class" in maps
        asc = read_raster(hazard / "exceedance_flow__thickness_max_0.5.asc")
        np.testing.assert_allclose(asc.values, p.values, equal_nan=True)
        first = p.values.copy()
    assert (hazard / "intensity_class_0.5.asc").is_file()
    assert (hazard / "P50__flow__thickness_max.asc").is_file()
    # another threshold into the same folder adds its maps and keeps the first ones
    assert main(["hazard", str(folder), "--field", "flow__thickness_max", "--threshold", "2",
                 "-o", str(hazard)]) == 0  # fmt: skip
    kept = read_raster(hazard / "exceedance_flow__thickness_max_0.5.asc")
    np.testing.assert_allclose(kept.values, first, equal_nan=True)
    with xr.open_dataset(hazard / "exceedance_flow__thickness_max_2.nc") as maps:
        higher = maps["exceedance__flow__thickness_max"].values
    asc = read_raster(hazard / "exceedance_flow__thickness_max_2.asc")
    np.testing.assert_allclose(asc.values, higher, equal_nan=True)
    assert np.nansum(higher) < np.nansum(first)  # fewer scenarios exceed 2 m than 0.5 m


def test_hazard_on_a_missing_folder(tmp_path, capsys):
    assert main(["hazard", str(tmp_path), "--threshold", "1"]) == 2
    assert "no completed scenario" in capsys.readouterr().err


def test_compare_rheologies(tmp_path, warm, capsys):
    argv = ["compare", SCENE, "--rheology", "Coulomb friction_angle=20",
            "--rheology", "Voellmy friction_coefficient=0.36 turbulence_coefficient=500",
            "--rheology", "Voellmy friction_coefficient=-1 turbulence_coefficient=500",
            "--point", "250,50", "--path", str(tmp_path / "path.json"), "--path-width", "100",
            *SETS, "-o", str(tmp_path)]  # fmt: skip
    (tmp_path / "path.json").write_text('{"lines": [[[0, 50], [600, 50]]]}')
    assert main(argv) == 0
    with (tmp_path / "comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["model"] for r in rows] == ["Coulomb", "Voellmy", "Voellmy"]
    assert [r["status"] for r in rows] == ["complete", "complete", "failed"]
    assert float(rows[0]["runout_length"]) > 100.0
    assert float(rows[1]["wall_time"]) > 0.0
    assert "arrival_0" in rows[0]
    # the runout along the path: past the release (x <= 30 m), nothing for the failed run
    assert float(rows[0]["path_runout"]) > 30.0 and rows[2]["path_runout"] == "nan"
    for name in ("deposit.png", "speed.png", "section.png", "1-Coulomb.nc", "2-Voellmy.nc"):
        assert (tmp_path / name).is_file(), name
