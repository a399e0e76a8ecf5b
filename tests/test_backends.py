"""Library figures never switch the caller's matplotlib backend nor leave pyplot figures open.

A script or notebook that chose a backend (an interactive one, or ``svg`` here) must
still have it after drawing a map, a section, the rheology figure or a bench chart.
"""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr

from runout.bench.chart import speed_accuracy_chart
from runout.cli import demo_models
from runout.rheology import plot_profiles
from runout.scene.maps import plot_map, plot_section


def _small_result() -> xr.Dataset:
    x = 5.0 * np.arange(30)
    y = 5.0 * np.arange(20)
    xx, yy = np.meshgrid(x, y)
    z = 0.3 * (150.0 - xx)
    h = np.exp(-((xx - 60.0) ** 2 + (yy - 50.0) ** 2) / 400.0)
    return xr.Dataset(
        {
            "topographic__elevation": (("y", "x"), z),
            "flow__thickness_max": (("y", "x"), h),
            "flow__thickness": (("time", "y", "x"), np.stack([h, 0.5 * h])),
        },
        coords={"x": x, "y": y, "time": [0.0, 5.0]},
    )


DRAWINGS = {
    "plot_map": lambda tmp: plot_map(_small_result(), path=tmp / "map.png"),
    "plot_section": lambda tmp: plot_section(
        _small_result(), (0.0, 50.0), (145.0, 50.0), time=5.0, path=tmp / "section.png"
    ),
    "plot_profiles": lambda tmp: plot_profiles(demo_models()[:3], 2.0, 15.0, tmp / "rh.png"),
    "speed_accuracy_chart": lambda tmp: speed_accuracy_chart(
        [{"label": "a", "wall_time": 1.0, "error": 0.1}], tmp / "chart.png", title="t"
    ),
}


@pytest.fixture
def svg_backend():
    """The caller's backend is svg (not Agg, which the library used to switch to)."""
    previous = matplotlib.get_backend()
    matplotlib.use("svg", force=True)
    try:
        yield "svg"
    finally:
        matplotlib.use(previous, force=True)


@pytest.mark.parametrize("name", sorted(DRAWINGS))
def test_drawing_keeps_the_callers_backend(svg_backend, tmp_path, name):
    open_before = plt.get_fignums()
    DRAWINGS[name](tmp_path)
    assert matplotlib.get_backend() == svg_backend
    assert plt.get_fignums() == open_before  # nothing left open in pyplot
    assert any(p.suffix == ".png" and p.stat().st_size > 5_000 for p in tmp_path.iterdir())
