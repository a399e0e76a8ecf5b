"""The same scene at 1, 2 and 4 times the cell size must tell the same story.

A synthetic mountain valley (5 m cells): a 35° slope, a 70° cliff band, 20° below it,
then a 5° fan, a parabolic cross-section and gentle bumps; a 1 m release near the top,
Voellmy (μ 0.155, ξ 4000 m/s²) and Coulomb (μ 0.45), run through the scene runner with
``terrain.coarsen`` = 1, 2, 4. The runout must stay within 10 % and the run's peak
speed within 20 % of the finest grid's, and no cell whose eight neighbours were all
reached may have a peak speed above 1.5 × the largest of its neighbours'.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import runout
from runout.scene.raster import Raster, write_raster

SPACING = 5.0
RHEOLOGIES = {
    "voellmy": {
        "model": "Voellmy",
        "friction_coefficient": 0.155,
        "turbulence_coefficient": 4000.0,
    },
    "coulomb": {"model": "Coulomb", "friction_angle": math.degrees(math.atan(0.45))},
}


def _mountain() -> np.ndarray:
    """Elevation at the cell centres (row 0 the southernmost), 120 x 400 cells."""
    x = (np.arange(400) + 0.5) * SPACING
    y = (np.arange(120) + 0.5) * SPACING
    t35, t70, t20, t5 = (math.tan(math.radians(a)) for a in (35.0, 70.0, 20.0, 5.0))
    z = np.select(
        [x < 500.0, x < 560.0, x < 1100.0],
        [
            -t35 * x,
            -t35 * 500.0 - t70 * (x - 500.0),
            -t35 * 500.0 - t70 * 60.0 - t20 * (x - 560.0),
        ],
        -t35 * 500.0 - t70 * 60.0 - t20 * 540.0 - t5 * (x - 1100.0),
    )
    X, Y = np.meshgrid(x, y)
    valley = 2.5e-3 * (Y - 300.0) ** 2
    bumps = 3.0 * np.sin(X / 37.0) * np.cos(Y / 23.0)
    return 1500.0 + z[None, :] + valley + bumps


@pytest.fixture(scope="module", params=sorted(RHEOLOGIES))
def runs(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"mountain_{request.param}")
    write_raster(folder / "dem.asc", Raster(_mountain(), SPACING, (0.5 * SPACING, 0.5 * SPACING)))
    release = [[[40.0, 240.0], [140.0, 240.0], [140.0, 360.0], [40.0, 360.0]]]
    results = {}
    for factor in (1, 2, 4):
        scene = {
            "scene": {"name": f"mountain_c{factor}"},
            "terrain": {"path": str(folder / "dem.asc"), "coarsen": factor},
            "release": {"polygons": release, "thickness": 1.0},
            "rheology": RHEOLOGIES[request.param],
            "run": {"end_time": 150.0, "output_interval": 10.0},
        }
        results[factor] = runout.run(scene, output=folder / f"c{factor}.nc")
    return results


def _spike(ds) -> float:
    speed = np.nan_to_num(ds["flow__speed_max"].values)
    reached = np.nan_to_num(ds["flow__thickness_max"].values) >= 0.01
    s = np.pad(np.where(reached, speed, np.nan), 1, constant_values=np.nan)
    n = np.stack(
        [
            s[1 + a : s.shape[0] - 1 + a, 1 + b : s.shape[1] - 1 + b]
            for a in (-1, 0, 1)
            for b in (-1, 0, 1)
            if (a, b) != (0, 0)
        ]
    )
    full = reached & np.all(np.isfinite(n), axis=0) & (np.max(n, axis=0) > 0.0)
    return float(np.max(speed[full] / np.max(n, axis=0)[full]))


@pytest.mark.parametrize("factor", [2, 4])
def test_coarser_grids_tell_the_same_story(runs, factor):
    fine, coarse = runs[1].attrs, runs[factor].attrs
    runout_change = coarse["summary_runout_length"] / fine["summary_runout_length"] - 1.0
    speed_change = coarse["summary_max_speed"] / fine["summary_max_speed"] - 1.0
    print(
        f"coarsen {factor}: runout {coarse['summary_runout_length']:.0f} m "
        f"({100 * runout_change:+.1f} %), peak speed {coarse['summary_max_speed']:.1f} m/s "
        f"({100 * speed_change:+.1f} %)"
    )
    assert abs(runout_change) <= 0.10
    assert abs(speed_change) <= 0.20


@pytest.mark.parametrize("factor", [1, 2, 4])
def test_no_single_cell_speed_spikes(runs, factor):
    spike = _spike(runs[factor])
    print(f"coarsen {factor}: largest peak speed over its neighbours' {spike:.3f}")
    assert spike <= 1.5
