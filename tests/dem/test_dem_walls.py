"""Walls, terrain and obstacles: heightfields, bed profiles, boxes, cylinders, finite planes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.dem import (
    BedProfile,
    Box,
    Cylinder,
    Heightfield,
    LinearSpringDashpot,
    Plane,
    Simulation,
)
from runout.dem.walls import wall_contacts
from tests.dem.dem_helpers import run_impact

R = 0.05
MAT = LinearSpringDashpot(normal_stiffness=1e5, damping_ratio=0.2, friction=0.4)


def raster(fn, nrows=12, ncols=14, dx=0.1, dy=0.1):
    from landlab import RasterModelGrid

    g = RasterModelGrid((nrows, ncols), xy_spacing=(dx, dy))
    g.add_field("topographic__elevation", fn(g.x_of_node, g.y_of_node), at="node")
    return g


def drop(wall, xy, v0=1.0):
    sim = Simulation(dim=3, gravity=(0, 0, 0), dt_fraction=0.01)
    sim.add_particles(
        [[xy[0], xy[1], R + 0.2]], R, density=2500.0, velocities=[[0.0, 0.0, -v0]], material=MAT
    )
    sim.add_wall(wall, material=MAT)

    def overlap(s):
        return R - (s.positions[0, 2] - 0.2)

    # move to contact first
    sim.positions = [[xy[0], xy[1], R + 0.2]]
    tc, _ = run_impact(sim, overlap, chunk=1)
    return tc, sim.velocities[0].copy(), sim


@pytest.mark.parametrize(
    "xy",
    [(0.53, 0.47), (0.55, 0.55), (0.6, 0.47), (0.53, 0.5), (0.6, 0.5), (0.6 + 1e-9, 0.5)],
    ids=["face", "diagonal-edge", "vertical-edge", "horizontal-edge", "vertex", "near-vertex"],
)
def test_flat_heightfield_equals_plane(xy):
    """Faces, edges and vertices of a flat heightfield act exactly like one plane."""
    hf = Heightfield(raster(lambda x, y: 0.2 + 0 * x))
    tc_h, v_h, _ = drop(hf, xy)
    tc_p, v_p, _ = drop(Plane(point=(0, 0, 0.2), normal=(0, 0, 1)), xy)
    wt, ip, fp, data, _ = hf.pack(3)
    out = np.zeros((4, 4))
    n = wall_contacts(wt, ip, fp, data, xy[0], xy[1], 0.2 + R - 1e-3, R, out)
    assert n == 1  # one contact, not one per triangle touching the sphere
    np.testing.assert_allclose(out[0], [0, 0, 1, 1e-3], atol=1e-12)
    assert tc_h == pytest.approx(tc_p, rel=1e-9)
    np.testing.assert_allclose(v_h, v_p, rtol=0, atol=1e-12)


@pytest.mark.parametrize("slope", [(0.3, 0.0), (0.2, 0.15)])
def test_tilted_heightfield_rolls_like_the_inclined_plane(slope):
    a, b = slope
    hf = Heightfield(raster(lambda x, y: 1.0 - a * x - b * y, nrows=30, ncols=60, dx=0.05, dy=0.05))
    nrm = np.array([a, b, 1.0]) / math.sqrt(1 + a * a + b * b)
    down = np.array([a, b, -(a * a + b * b)])
    down /= np.linalg.norm(down)
    sin_t = math.sqrt(a * a + b * b) / math.sqrt(1 + a * a + b * b)
    mat = LinearSpringDashpot(normal_stiffness=1e6, damping_ratio=0.3, friction=0.6)

    def roll(wall):
        sim = Simulation(dim=3, dt_fraction=0.1)
        p0 = np.array([0.3, 0.3, 1.0 - a * 0.3 - b * 0.3])
        m = 2500 * 4 / 3 * math.pi * R**3
        sim.add_particles(
            [p0 + (R - m * 9.81 / 1e6 * nrm[2]) * nrm], R, density=2500.0, material=mat
        )
        sim.add_wall(wall, material=mat)
        sim.run(0.1)
        v1 = sim.velocities[0] @ down
        sim.run(0.5)
        return (sim.velocities[0] @ down - v1) / 0.4

    a_h = roll(hf)
    a_p = roll(Plane(point=(0, 0, 1.0), normal=tuple(nrm)))
    assert a_h == pytest.approx(5 / 7 * 9.81 * sin_t, rel=0.01)
    assert a_h == pytest.approx(a_p, rel=1e-6)


def test_trough_gives_two_contacts_and_rest_height():
    s = 1.0  # side slopes ±45°
    hf = Heightfield(raster(lambda x, y: 0.5 + s * np.abs(x - 0.7), nrows=8, ncols=15))
    mat = LinearSpringDashpot(normal_stiffness=1e6, damping_ratio=0.5, friction=0.0)
    sim = Simulation(dim=3, dt_fraction=0.1)
    sim.add_particles(
        [[0.7, 0.35, 0.5 + R * math.sqrt(1 + s * s) + 0.001]], R, density=2500.0, material=mat
    )
    sim.add_wall(hf, material=mat)
    sim.run(0.3)
    assert sim._pcount[0] == 2
    m = sim.masses[0]
    # each face carries m g / (2 cos45°); overlap = that / k
    d = m * 9.81 / (2 * math.cos(math.pi / 4)) / 1e6
    zc = 0.5 + (R - d) * math.sqrt(1 + s * s)
    assert sim.positions[0, 2] == pytest.approx(zc, abs=1e-9)
    assert sim.positions[0, 0] == pytest.approx(0.7, abs=1e-9)


def test_heightfield_rejects_nan_terrain():
    g = raster(lambda x, y: 0 * x)
    g.at_node["topographic__elevation"][5] = np.nan
    sim = Simulation(dim=3)
    with pytest.raises(ValueError, match="not finite at node 5"):
        sim.add_wall(Heightfield(g), material=MAT)


@pytest.mark.parametrize("bc", ["natural", "clamped"])
def test_bed_profile_spline(bc):
    from scipy.interpolate import CubicSpline

    x = np.linspace(0.0, 2.0, 9)
    z = 0.3 * np.sin(2 * x)
    prof = BedProfile(x, z, bc_type=bc)
    xs = np.linspace(0, 2, 101)
    np.testing.assert_allclose(prof(xs), CubicSpline(x, z, bc_type=bc)(xs), atol=1e-14)
    other = "clamped" if bc == "natural" else "natural"
    assert np.abs(prof(xs) - BedProfile(x, z, bc_type=other)(xs)).max() > 1e-4


@pytest.mark.parametrize("dim", [2, 3])
def test_straight_profile_rolls_like_incline(dim):
    th = math.radians(20)
    x = np.linspace(-1, 3, 7)
    prof = BedProfile(x, -math.tan(th) * x)
    mat = LinearSpringDashpot(normal_stiffness=1e6, damping_ratio=0.3, friction=0.6)
    sim = Simulation(dim=dim, dt_fraction=0.1)
    nrm = np.array([math.sin(th), math.cos(th)])
    p = (R - 2500 * 4 / 3 * math.pi * R**3 * 9.81 * math.cos(th) / 1e6) * nrm
    sim.add_particles([p] if dim == 2 else [[p[0], 0.0, p[1]]], R, density=2500.0, material=mat)
    sim.add_wall(prof, material=mat)
    s = np.array([math.cos(th), -math.sin(th)])
    sim.run(0.1)
    v1 = sim.velocities[0][[0, -1]] @ s
    sim.run(0.5)
    a = (sim.velocities[0][[0, -1]] @ s - v1) / 0.4
    assert a == pytest.approx(5 / 7 * 9.81 * math.sin(th), rel=0.01)


def test_profile_bowl_rest_at_minimum():
    x = np.linspace(-1, 1, 21)
    prof = BedProfile(x, 0.5 * x**2)
    mat = LinearSpringDashpot(
        normal_stiffness=1e6, damping_ratio=0.5, friction=0.5, rolling_friction=0.05
    )
    sim = Simulation(dim=2, dt_fraction=0.1, mass_damping=2.0)
    sim.add_particles([[0.3, 0.5 * 0.09 + R + 0.01]], R, density=2500.0, material=mat)
    sim.add_wall(prof, material=mat)
    sim.run(6.0)
    x0 = sim.positions[0, 0]
    assert abs(x0) <= 0.05 + 1e-3  # rests where the bed slope x is below μ_r = 0.05
    assert np.linalg.norm(sim.velocities[0]) < 1e-3
    assert sim.positions[0, 1] == pytest.approx(0.5 * x0**2 + R, abs=2e-3)


@pytest.mark.parametrize("dim", [3, 2])
def test_box_obstacle_impulse_and_restitution(dim):
    box_mat = LinearSpringDashpot(normal_stiffness=2e5, damping_ratio=0.1, friction=0.3)
    sim = Simulation(dim=dim, gravity=(0.0,) * dim, dt_fraction=0.01)
    z = (0.0,) * (dim - 1)
    sim.add_particles([(-R, *z)], R, density=2500.0, velocities=[(2.0, *z)], material=MAT)
    half = (0.2,) * dim
    w = sim.add_wall(Box(center=(0.2, *z), half_extents=half), material=box_mat)

    def overlap(s):
        return R - (0.0 - s.positions[0, 0])

    run_impact(sim, overlap)
    m = sim.masses[0]
    v_out = sim.velocities[0, 0]
    assert -v_out / 2.0 == pytest.approx(box_mat.restitution, rel=0.01)  # box's own e
    imp = sim.wall_impulses[w]
    assert imp[0] == pytest.approx(m * (2.0 - v_out), rel=1e-9)  # momentum balance
    ds = sim.results()
    assert "wall_force" in ds and ds["wall_kind"].values[0] == "Box"


def test_box_edge_and_corner_contacts():
    """A sphere thrown at a box edge rebounds along the edge's outward diagonal."""
    box_mat = LinearSpringDashpot(normal_stiffness=2e5, damping_ratio=0.0, friction=0.0)
    sim = Simulation(dim=3, gravity=(0, 0, 0), dt_fraction=0.01)
    d = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    edge = np.array([0.2, 0.2, 0.0])
    sim.add_particles([edge + d * R], R, density=2500.0, velocities=[-d * 1.0], material=MAT)
    sim.add_wall(Box(center=(0, 0, 0), half_extents=(0.2, 0.2, 0.2)), material=box_mat)
    sim.step(2000)
    v = sim.velocities[0]
    np.testing.assert_allclose(v, d * 1.0, atol=1e-4)  # e = 1 to the O(dt²) start error


def test_cylinder_obstacle():
    mat = LinearSpringDashpot(normal_stiffness=2e5, damping_ratio=0.0, friction=0.0)
    sim = Simulation(dim=3, gravity=(0, 0, 0), dt_fraction=0.01)
    sim.add_particles(
        [[-0.1 - R, 0.0, 0.0]], R, density=2500.0, velocities=[[1.0, 0, 0]], material=mat
    )
    w = sim.add_wall(
        Cylinder(center=(0, 0, 0), radius=0.1, axis=(0, 0, 1), half_length=0.5), material=mat
    )
    sim.step(3000)
    np.testing.assert_allclose(sim.velocities[0], [-1.0, 0, 0], atol=1e-4)
    v_out = -sim.velocities[0, 0]
    assert sim.wall_impulses[w][0] == pytest.approx((1.0 + v_out) * sim.masses[0], rel=1e-9)


def test_finite_plane_has_edges():
    wall = Plane(point=(0, 0, 0), normal=(0, 0, 1), half_extents=(0.2, 0.2))
    inside = Simulation(dim=3, dt_fraction=0.05)
    inside.add_particles([[0.1, 0.0, 0.1]], R, density=2500.0, material=MAT)
    inside.add_wall(wall, material=MAT)
    outside = Simulation(dim=3, dt_fraction=0.05)
    outside.add_particles([[0.3, 0.0, 0.1]], R, density=2500.0, material=MAT)
    outside.add_wall(wall, material=MAT)
    inside.run(0.5)
    outside.run(0.5)
    assert inside.positions[0, 2] > 0.0  # caught
    assert outside.positions[0, 2] < -0.5  # fell past the edge


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_force_peaks_are_the_largest_per_step_force(dim):
    """A ball bouncing on a plane: the peak is the largest per-step force magnitude seen
    stepping one step at a time, per interval between calls (reset), and per record."""
    mat = LinearSpringDashpot.from_restitution(2e5, 0.5, friction=0.5)
    sim = Simulation(dim=dim, dt_fraction=0.2)
    z = (0.0,) * (dim - 1)
    sim.add_particles(
        [(0.5, *z[1:], 0.3)], 0.05, density=2650.0, velocities=[(0.5, *z[1:], 0.0)], material=mat
    )
    sim.add_wall(Plane(point=(0.0,) * dim, normal=(*z, 1.0)), material=mat)
    sim.add_wall(
        Plane(point=(-1.0, *z[1:], 0.0), normal=(1.0, *z[1:], 0.0)), material=mat
    )  # untouched
    sim.record()
    mags = []
    peaks = []
    for k in range(900):
        sim.step(1)
        f = sim.wall_forces
        mags.append([math.sqrt(sum(c * c for c in row)) for row in f])
        if k in (299, 899):
            peaks.append(sim.wall_force_peaks())
            sim.record()
    mags = np.array(mags)
    assert mags[:300, 0].max() > 10.0 * sim.masses[0] * 9.81  # it did hit the plane
    np.testing.assert_array_equal(peaks[0], mags[:300].max(axis=0))
    np.testing.assert_array_equal(peaks[1], mags[300:].max(axis=0))
    assert peaks[1][0] < peaks[0][0]  # the later bounces are gentler
    assert peaks[0][1] == 0.0
    # without reset the peak keeps growing from where it was; after a reset it starts at 0
    assert np.all(sim.wall_force_peaks(reset=False) == 0.0)
    sim.step(50)
    p1 = sim.wall_force_peaks(reset=False)
    sim.step(50)
    p2 = sim.wall_force_peaks(reset=False)
    assert np.all(p2 >= p1)
    # the records keep their own per-interval peaks
    ds = sim.results()
    np.testing.assert_array_equal(ds["wall_force_peak"].isel(time=1).values, peaks[0])
    np.testing.assert_array_equal(ds["wall_force_peak"].isel(time=2).values, peaks[1])
    assert ds["wall_force_peak"].dims == ("wall", "time")


def test_heightfield_window_holds_the_grid_heights_inside_the_bounds():
    g = raster(lambda x, y: 0.3 + 0.2 * x - 0.1 * y + 0.05 * np.sin(7 * x * y))
    bounds = (0.25, 0.35, 0.95, 0.8)  # 0.8 lies on a node row: included
    hf = Heightfield(g, bounds=bounds)
    x, y, z, (rows, cols) = hf.window()
    inside = (
        (g.x_of_node >= bounds[0])
        & (g.x_of_node <= bounds[2])
        & (g.y_of_node >= bounds[1])
        & (g.y_of_node <= bounds[3] + 1e-12)
    )
    np.testing.assert_array_equal(z.ravel(), g.at_node["topographic__elevation"][inside])
    np.testing.assert_allclose(x, np.arange(3, 10) * 0.1, rtol=1e-12)
    np.testing.assert_allclose(y, np.arange(4, 9) * 0.1, rtol=1e-12)
    assert z.shape == (5, 7) and (rows, cols) == (slice(4, 9), slice(3, 10))
    _, ip, fp, data, _ = hf.pack(3)
    assert ip[0] == 5 and ip[1] == 7
    np.testing.assert_array_equal(data, g.at_node["topographic__elevation"][inside])
    assert fp[0] == x[0] and fp[1] == y[0] and fp[2] == 0.1 and fp[3] == 0.1
    # a window reaching past the grid is cut to it; no bounds: the whole grid
    x2, y2, z2, _ = Heightfield(g, bounds=(-5.0, -5.0, 0.35, 0.15)).window()
    assert z2.shape == (2, 4) and x2[0] == g.x_of_node[0] and y2[0] == g.y_of_node[0]
    assert Heightfield(g).window()[2].shape == g.shape


@pytest.mark.parametrize(
    "bounds,match",
    [
        ((0.5, 0.2, 0.5, 0.8), "empty window"),
        ((0.9, 0.2, 0.1, 0.8), "empty window"),
        ((5.0, 0.2, 6.0, 0.8), "outside the grid"),
        ((0.2, -3.0, 0.8, -2.0), "outside the grid"),
        ((0.22, 0.2, 0.28, 0.8), "hold 7 × 0 nodes"),
        ((0.2, 0.2, 0.35, 0.29), "hold 1 × 2 nodes"),
        ((0.2, 0.2, np.nan, 0.8), "four finite numbers"),
        ((0.2, 0.2, 0.8), "four finite numbers"),
    ],
)
def test_a_bad_heightfield_window_is_a_clear_error(bounds, match):
    g = raster(lambda x, y: 0.2 + 0 * x)
    with pytest.raises(ValueError, match=match):
        Heightfield(g, bounds=bounds)


def test_a_windowed_heightfield_acts_like_the_whole_grid_inside_the_window():
    g = raster(lambda x, y: 0.5 - 0.3 * x + 0.1 * np.abs(y - 0.55), nrows=12, ncols=14)

    def roll(wall):
        sim = Simulation(dim=3, dt=2e-5)
        sim.add_particles(
            [[0.62, 0.5, 0.5 - 0.3 * 0.62 + R + 0.02]], R, density=2500.0, material=MAT
        )
        sim.add_wall(wall, material=MAT)
        sim.run(0.15)
        return sim

    whole = roll(Heightfield(g))
    part = roll(Heightfield(g, bounds=(0.3, 0.2, 1.0, 0.9)))
    assert np.abs(whole.velocities).max() > 0.1  # it rolled down the slope
    np.testing.assert_allclose(part.positions, whole.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(part.velocities, whole.velocities, rtol=0, atol=1e-10)
