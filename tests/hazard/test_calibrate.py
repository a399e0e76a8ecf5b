"""Back-analysis recovers a known friction coefficient from an outline made by the solver."""

from __future__ import annotations

import numpy as np
import pytest

from runout.hazard.calibrate import Observation, calibrate, metrics
from runout.scene.results import open_result
from runout.scene.runner import prepare, run_prepared

SCENE = {
    "terrain": {"synthetic": "inclined_plane", "spacing": 8.0},
    "release": {"polygons": [[[10, 35], [40, 35], [40, 65], [10, 65]]], "thickness": 2.0},
    "rheology": {"model": "Voellmy", "friction_coefficient": 0.3, "turbulence_coefficient": 500.0},
    "run": {"end_time": 30.0, "output_interval": 5.0, "threads": 1},
}
TRUE = 0.36
geometry: dict = {}  # the observed event's grid, filled by the fixture


def test_metrics_by_hand():
    sim = np.array([[1, 1, 0], [1, 0, 0]], dtype=bool)
    obs = np.array([[1, 0, 0], [1, 1, 1]], dtype=bool)
    m = metrics(sim, obs, cell_area=2.0, alpha=1.0, beta=2.0)
    assert (m["tp"], m["fp"], m["fn"]) == (4.0, 2.0, 4.0)
    assert m["csi"] == pytest.approx(2 / 5)
    assert m["f1"] == pytest.approx(4 / 7)
    assert m["tversky"] == pytest.approx(2 / (2 + 1 + 4))
    assert m["conservativeness"] == pytest.approx(3 / 4)


@pytest.fixture(scope="module")
def observed(tmp_path_factory, warm):
    """The solver's own event at the true coefficient: its affected area and farthest
    point (its grid's spacing and lower-left node go into ``geometry``)."""
    folder = tmp_path_factory.mktemp("observed")
    scene = {**SCENE, "rheology": {**SCENE["rheology"], "friction_coefficient": TRUE}}
    run_prepared(prepare(scene, output=folder / "event.nc"), progress=False)
    with open_result(folder / "event.nc") as ds:
        mask = ds["flow__thickness_max"].values > 0.1
        far = (ds.attrs["summary_farthest_point_x"], ds.attrs["summary_farthest_point_y"])
        geometry["spacing"] = float(ds.x[1] - ds.x[0])
        geometry["lower_left"] = (float(ds.x[0]), float(ds.y[0]))
    return mask, far


def test_calibrate_recovers_the_friction_coefficient(observed, tmp_path):
    mask, far = observed
    result = calibrate(
        SCENE,
        Observation(mask=mask, runout_point=far),
        {"rheology.friction_coefficient": (0.2, 0.6)},
        objective="csi",
        budget=30,
        directory=tmp_path,
    )
    mu = result.best["rheology.friction_coefficient"]
    assert abs(mu - TRUE) / TRUE < 0.10, mu
    assert result.objective < 0.05
    assert len(result.evaluations) >= 20
    assert all("csi" in e and "runout_distance" in e for e in result.evaluations)
    fig = result.plot(tmp_path / "objective.png")
    assert (tmp_path / "objective.png").is_file() and fig is not None


def test_latin_hypercube_search(observed, tmp_path):
    mask, _ = observed
    result = calibrate(
        SCENE,
        mask,
        {"rheology.friction_coefficient": (0.2, 0.6)},
        method="lhs",
        budget=10,
        directory=tmp_path,
    )
    assert len(result.evaluations) == 10
    assert abs(result.best["rheology.friction_coefficient"] - TRUE) / TRUE < 0.10


def test_calibrate_from_the_cli(observed, tmp_path, capsys):
    """runout calibrate with an observed area as a raster: the table, the figure, and the
    friction coefficient within 10 % (a Latin hypercube of 10 points, in this process)."""
    import json

    from runout.cli import main
    from runout.scene.raster import Raster, write_esri_ascii

    mask, _ = observed
    raster = Raster(mask.astype(float), geometry["spacing"], geometry["lower_left"])
    write_esri_ascii(tmp_path / "area.asc", raster)
    toml = tmp_path / "scene.toml"
    lines = []
    for section, table in SCENE.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    toml.write_text("\n".join(lines) + "\n")
    argv = ["calibrate", str(toml), "--parameter", "rheology.friction_coefficient=0.2:0.6",
            "--mask", str(tmp_path / "area.asc"), "--method", "lhs", "--budget", "10",
            "--workers", "0", "-o", str(tmp_path / "cal")]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "best" in out and "rheology.friction_coefficient" in out
    rows = (tmp_path / "cal" / "calibration.csv").read_text().splitlines()
    assert rows[0].startswith("rheology.friction_coefficient,objective") and len(rows) == 11
    best = min((r.split(",") for r in rows[1:]), key=lambda r: float(r[1]))
    assert abs(float(best[0]) - TRUE) / TRUE < 0.10
    assert (tmp_path / "cal" / "calibration.png").is_file()
