"""Maps and sections: what is drawn, where, and the errors for impossible requests."""

from __future__ import annotations

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg

from runout.scene.maps import _hillshade, _nice_length, plot_map, plot_section


@pytest.mark.parametrize(
    ("target", "nice"),
    [(37.0, 20.0), (180.0, 100.0), (260.0, 200.0), (999.0, 500.0), (1.0, 1.0), (0.3, 0.2)],
)
def test_scale_bar_length(target, nice):
    assert _nice_length(target) == pytest.approx(nice)


def test_map_decorations(bowl_run, tmp_path):
    prepared, _ = bowl_run
    fig = plot_map(prepared.output, "flow__pressure_max", path=tmp_path / "p.png")
    ax = fig.axes[0]
    cbar = ax.images[1].colorbar
    assert cbar.ax.get_ylabel() == "peak flow pressure (rho v^2) (kPa)"
    (legend,) = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[0] == "release"
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    # the map spans the cells, not just the node centres
    x0, x1 = ax.get_xlim()
    assert (x0, x1) == pytest.approx((-2.0, 202.0))
    plt.close(fig)
    assert (tmp_path / "p.png").stat().st_size > 20_000


def test_map_of_a_snapshot(bowl_run):
    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        fig = plot_map(ds, "flow__thickness", time=3.1)
        assert "t = 3.0 s" in fig.axes[0].get_title()
        plt.close(fig)
        with pytest.raises(ValueError, match="no time dimension"):
            plot_map(ds, "flow__speed_max", time=3.0)
        with pytest.raises(KeyError, match="no field 'speed'"):
            plot_map(ds, "speed")


def test_section_samples_terrain_and_flow(bowl_run):
    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        fig = plot_section(ds, (0.0, 95.0), (200.0, 95.0), time=6.0)
        top, bottom = fig.axes
        line = top.get_lines()[0]  # the terrain
        s, z = line.get_xdata(), line.get_ydata()
        assert s[0] == 0.0 and s[-1] == pytest.approx(200.0)
        expected = 0.005 * ((s - 160.0) ** 2 + 0.0) + 0.02 * s
        assert np.allclose(z, expected, atol=0.05)  # bilinear between 4 m nodes
        names = [t.get_text() for t in bottom.get_legend().get_texts()]
        assert names[:2] == ["peak flow", "deposit"] and names[2].startswith("flow at t = 6")
        plt.close(fig)
        with pytest.raises(ValueError, match="outside the grid"):
            plot_section(ds, (1000.0, 1000.0), (1200.0, 1000.0))
        with pytest.raises(ValueError, match="the same"):
            plot_section(ds, (10.0, 10.0), (10.0, 10.0))


@pytest.mark.parametrize(("facing", "brighter"), [("north", True), ("south", False)])
def test_hillshade_light_comes_from_the_north_west(tmp_path, facing, brighter):
    """A slope facing north is lit (light from the north-west), one facing south is dark;
    the west half of the map is flat ground for reference."""
    import matplotlib.image as mpimg

    x = np.arange(0.0, 200.0, 5.0)
    y = np.arange(0.0, 120.0, 5.0)
    xx, yy = np.meshgrid(x, y)
    rise = -yy if facing == "north" else yy  # north-facing: higher in the south
    z = np.where(xx >= 100.0, 0.8 * rise, 0.0)
    zeros = np.zeros_like(z)
    ds = xr.Dataset(
        {"topographic__elevation": (("y", "x"), z), "flow__thickness_max": (("y", "x"), zeros)},
        coords={"x": x, "y": y},
    )
    fig = plot_map(ds, "flow__thickness_max", path=tmp_path / "shade.png")
    ax = fig.axes[0]
    image = mpimg.imread(tmp_path / "shade.png")[..., :3].mean(axis=2)
    box = ax.get_window_extent()
    scale = image.shape[1] / fig.bbox.width
    plt.close(fig)
    row = int(image.shape[0] - 0.5 * (box.y0 + box.y1) * scale)
    west = image[row, int((box.x0 + 0.25 * box.width) * scale)]
    east = image[row, int((box.x0 + 0.75 * box.width) * scale)]
    assert (east > west) == brighter


def test_snapshot_time_outside_the_run_is_an_error(bowl_run):
    """A time within the snapshots takes the nearest; one outside them is refused.

    The run ends at its end time (30 s) or, if its material comes to rest first, earlier:
    the snapshot times are read from the file, so that this tests the maps, not when
    the bowl's Coulomb deposit stops (its last cells move near the rest speed, and a
    small change of the scheme has made it stop at 13.8 s).
    """
    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        times = ds["time"].values
        last, before = float(times[-1]), float(times[-2])
        assert times[0] == 0.0 and last <= 30.0 + 1e-9 and times.size >= 3
        near_last = last - 0.25 * (last - before)  # nearest: the last
        fig = plot_map(ds, "flow__thickness", time=near_last)
        assert f"t = {last:.1f} s" in fig.axes[0].get_title()
        expected = (
            r"time {t:g} s is outside the snapshots of flow__thickness, which run from "
            rf"t = 0 s to t = {last:g} s \({times.size} snapshots\)"
        )
        for t in (last + 5.0, 1e4, -1.0):
            with pytest.raises(ValueError, match=expected.format(t=t)):
                plot_map(ds, "flow__thickness", time=t)
            with pytest.raises(ValueError, match=expected.format(t=t)):
                plot_section(ds, (0.0, 95.0), (200.0, 95.0), time=t)


@pytest.mark.parametrize(
    ("start", "end", "outside"),
    [
        ((0.0, 95.0), (400.0, 95.0), "point (400, 95) lies"),
        ((-10.0, 95.0), (200.0, 95.0), "point (-10, 95) lies"),
        ((50.0, -5.0), (50.0, 125.0), "points (50, -5) and (50, 125) lie"),
    ],
)
def test_section_beyond_the_grid_is_an_error(bowl_run, start, end, outside):
    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        with pytest.raises(ValueError) as info:
            plot_section(ds, start, end)
    message = str(info.value)
    assert f"the section's end {outside} outside the grid" in message
    assert message.endswith(
        "which spans x -2 to 202 m and y -2 to 122 m (the edges of its cells, as the map "
        "shows them)"
    )


def test_section_to_the_edges_of_the_map(bowl_run):
    """End points on the map's frame (the outer cell edges) are on the grid."""
    prepared, _ = bowl_run
    with xr.open_dataset(prepared.output) as ds:
        fig = plot_section(ds, (-2.0, 96.0), (202.0, 96.0))  # along a row of nodes
    line = fig.axes[0].get_lines()[0]
    s, z = line.get_xdata(), line.get_ydata()
    assert s[-1] == pytest.approx(204.0)
    assert np.all(np.isfinite(z))  # the outer half cells take the outermost nodes' values
    assert z[-1] == pytest.approx(0.005 * (40.0**2 + 1.0**2) + 0.02 * 200.0)


# -- what the map looks like: legend, north arrow, colour bar, hillshade ---------------------
def _flume_like(slope: float = 31.0) -> xr.Dataset:
    """A 112 m x 16 m strip (as wide as the flume example): a chute at ``slope`` down to
    the east onto flat ground, a release at its head and a deposit on the flat."""
    x = np.arange(0.0, 112.0, 0.5)
    y = np.arange(-8.0, 8.01, 0.5)
    xx, yy = np.meshgrid(x, y)
    z = np.where(xx < 80.0, (80.0 - xx) * np.tan(np.radians(slope)), 0.0)
    h = np.where(np.abs(yy) < 1.0, 0.3, 0.0) * (xx < 90.0)
    release = np.where((xx < 6.0) & (np.abs(yy) < 1.0), 1.0, 0.0)
    deposit = np.where((xx > 80.0) & (xx < 88.0) & (np.abs(yy) < 2.0), 0.5, 0.0)
    fields = {
        "topographic__elevation": z,
        "flow__thickness_max": h,
        "release__thickness": release,
        "deposit__thickness": deposit,
    }
    return xr.Dataset({k: (("y", "x"), v) for k, v in fields.items()}, coords={"x": x, "y": y})


def _drawn(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


@pytest.mark.parametrize("shape", ["wide", "square"])
def test_legend_is_off_the_map(bowl_run, shape):
    ds = _flume_like() if shape == "wide" else xr.open_dataset(bowl_run[0].output)
    with ds:
        fig = plot_map(ds)
    renderer = _drawn(fig)
    ax = fig.axes[0]
    legends = [*fig.legends, *([ax.get_legend()] if ax.get_legend() else [])]
    assert len(legends) == 1
    box = legends[0].get_window_extent(renderer)
    assert not box.overlaps(ax.get_window_extent(renderer))  # outside the map
    assert fig.bbox.contains(box.x0, box.y0) and fig.bbox.contains(box.x1, box.y1)
    plt.close(fig)


def test_north_label_is_clear_of_its_arrow():
    fig = plot_map(_flume_like())
    renderer = _drawn(fig)
    ax = fig.axes[0]
    (label,) = [t for t in ax.texts if t.get_text() == "N"]
    arrows = [t.arrow_patch for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
    assert arrows
    text_box = label.get_window_extent(renderer)
    for arrow in arrows:
        arrow_box = arrow.get_window_extent(renderer)
        assert not text_box.overlaps(arrow_box)
        assert arrow_box.height > 2.0 * arrow_box.width  # it points north
    # both inside the map
    assert ax.get_window_extent(renderer).contains(text_box.x0, text_box.y0)
    plt.close(fig)


@pytest.mark.parametrize("shape", ["wide", "square"])
def test_colour_bar_matches_the_map(bowl_run, shape):
    """As tall as the map drawn (after the equal aspect shrank it), or as wide below it."""
    ds = _flume_like() if shape == "wide" else xr.open_dataset(bowl_run[0].output)
    with ds:
        fig = plot_map(ds)
    renderer = _drawn(fig)
    ax = fig.axes[0]
    bar = ax.images[1].colorbar.ax.get_window_extent(renderer)
    box = ax.get_window_extent(renderer)
    if bar.width > bar.height:  # horizontal, below the map and its x axis
        assert bar.width == pytest.approx(box.width, rel=0.01)
        assert bar.x0 == pytest.approx(box.x0, abs=1.0)
        assert bar.y1 < ax.xaxis.get_tightbbox(renderer).y0
    else:
        assert shape == "square"
        assert bar.height == pytest.approx(box.height, rel=0.01)
        assert bar.y0 == pytest.approx(box.y0, abs=1.0)
        assert bar.x0 > box.x1
    assert fig.bbox.contains(bar.x0, bar.y0) and fig.bbox.contains(bar.x1, bar.y1)
    plt.close(fig)


def _grey_at(path, fig, fx: float, fy: float = 0.5) -> float:
    """Mean grey level (0 black, 1 white) of the written image at axes fraction (fx, fy)."""
    image = mpimg.imread(path)[..., :3].mean(axis=2)
    box = fig.axes[0].get_window_extent()
    scale = image.shape[1] / fig.bbox.width
    row = int(image.shape[0] - (box.y0 + fy * box.height) * scale)
    col = int((box.x0 + fx * box.width) * scale)
    return float(image[row - 2 : row + 3, col - 2 : col + 3].mean())


@pytest.mark.parametrize("slope", [31.0, 45.0])
def test_steep_slopes_shade_grey_not_black(tmp_path, slope):
    ds = _flume_like(slope)
    ds["flow__thickness_max"][:] = 0.0  # the terrain alone
    fig = plot_map(ds, path=tmp_path / "shade.png")
    chute = _grey_at(tmp_path / "shade.png", fig, 0.35, 0.8)  # 31°/45° facing east
    flat = _grey_at(tmp_path / "shade.png", fig, 0.85, 0.8)
    plt.close(fig)
    assert chute > 0.35  # mid grey, not (nearly) black
    assert flat > chute + 0.1  # still shaded darker than the flat, lit ground


def test_hillshade_is_not_stretched_to_the_map():
    """A gentle slope is shaded as gently on its own as next to a cliff, and never black."""
    x = np.arange(0.0, 200.0, 5.0)
    xx, yy = np.meshgrid(x, x)
    gentle = np.where(xx < 100.0, (100.0 - xx) * np.tan(np.radians(5.0)), 0.0)
    shade = _hillshade(np.flipud(gentle), 5.0, 5.0)
    flat, slope = shade[20, 30], shade[20, 5]
    assert flat == pytest.approx(0.25 + 0.75 * np.sin(np.radians(45.0)), abs=1e-9)
    assert flat - 0.05 < slope < flat  # a 5° slope facing east: a little darker
    cliff = np.where(xx < 100.0, (100.0 - xx) * np.tan(np.radians(85.0)), 0.0)
    cliff += yy * np.tan(np.radians(85.0))  # facing south-east, away from the light
    shade = _hillshade(np.flipud(cliff), 5.0, 5.0)
    assert shade.min() == pytest.approx(0.25) and shade.max() <= 1.0
