"""Thin layers over circular-arc beds against the point-mass solutions along the bed.

A frictionless thin layer must keep ``½u² + g z`` along its path (concave and convex
bends: energy neither destroyed nor created by the change of slope), and a Coulomb
layer must follow ``du/dt = g sinθ − μ (g cosθ ± u²/R)`` (the centripetal part of the
normal stress in the friction: + on a concave bed, − on a convex one), at two
resolutions. Without the curvature term it must follow the ODE without it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from runout.constants import GRAVITY
from runout.depthavg import DepthAveragedFlow
from runout.depthavg.analytic import ArcBed, point_mass_on_arc_bed
from runout.rheology import Coulomb, Frictionless

RELEASE = (10.0, 20.0)  # m, horizontal: short next to the radii (a point mass)
THICKNESS = 0.05  # m: thin, sqrt(g h) = 0.7 m/s, far below the speeds on the arcs
CONCAVE = ArcBed(upper=37.0, lower=0.0, radius=130.0, length=60.0)
CONVEX = ArcBed(upper=31.0, lower=48.0, radius=110.0, length=60.0)


def _strip(bed: ArcBed, dx: float, rheology, **kw):
    """One row of cells over the bed, closed upslope and at the sides, open at the end."""
    n = int((bed.arc_end + 150.0) / dx)
    grid = RasterModelGrid((3, n + 2), xy_spacing=dx, xy_of_lower_left=(-dx, 0.0))
    grid.add_field("topographic__elevation", bed.elevation(grid.x_of_node), at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    x = grid.x_of_node
    h[(grid.status_at_node == 0) & (x > RELEASE[0]) & (x < RELEASE[1])] = THICKNESS
    flow = DepthAveragedFlow(grid, rheology, wet_threshold=1e-6, **kw)
    return grid, flow


def _row(grid, name):
    return grid.at_node[name].reshape(3, -1)[1, 1:-1]


def _centroid(grid, bed):
    """The layer's centroid: position along x, height (the mean bed elevation under its
    volume) and mean speed along the bed, all volume-weighted."""
    x = grid.x_of_node.reshape(3, -1)[1, 1:-1]
    s = bed.slope_sine(x)
    volume = _row(grid, "flow__thickness") / np.sqrt(1.0 - s * s)
    total = volume.sum()
    return (
        float((volume * x).sum() / total),
        float((volume * bed.elevation(x)).sum() / total),
        float((volume * _row(grid, "flow__speed")).sum() / total),
    )


def _track(grid, flow, bed, t_end, dt=0.1):
    """Times, centroid positions and speeds while the whole layer is on the grid."""
    end = grid.x_of_node.max() - 10.0
    out = []
    while flow.time < t_end - 1e-9:
        flow.run_until(min(t_end, flow.time + dt), stop_at_rest=False)
        h = _row(grid, "flow__thickness")
        x = grid.x_of_node.reshape(3, -1)[1, 1:-1]
        if x[h > 1e-5].max() > end:  # the front reaches the outlet
            break
        out.append((flow.time, *_centroid(grid, bed)))
    return np.array(out).T


@pytest.mark.parametrize("bed", [CONCAVE, CONVEX], ids=["concave", "convex"])
def test_frictionless_layer_keeps_its_energy_over_an_arc(bed):
    grid, flow = _strip(bed, 0.8, Frictionless())
    _, z0, _ = _centroid(grid, bed)
    _, xc, zc, u = _track(grid, flow, bed, 20.0)
    drop = z0 - zc
    # once the drop dwarfs the release's pressure head (on the arc and after it)
    judged = (drop > 20.0) & (xc > bed.length)
    assert judged.sum() > 10 and xc[judged].max() > bed.arc_end
    u, drop = u[judged], drop[judged]
    error = np.abs(0.5 * u**2 - GRAVITY * drop) / (GRAVITY * drop)
    print(f"{'concave' if bed.concave else 'convex'}: max energy error {error.max():.4f}")
    assert np.all(error <= 0.02)


CASES = [
    pytest.param(CONCAVE, 10.0, id="concave-tan10"),
    pytest.param(CONCAVE, 21.0, id="concave-tan21-stops"),
    pytest.param(CONVEX, 23.0, id="convex-tan23"),
]


@pytest.mark.parametrize("dx", [0.8, 0.4])
@pytest.mark.parametrize(("bed", "friction"), CASES)
@pytest.mark.parametrize("curvature", [True, False])
def test_coulomb_layer_follows_the_point_mass_with_curvature(bed, friction, dx, curvature):
    """Speed within 2 % of the peak speed, stopping point within 2 % of the travel."""
    mu = math.tan(math.radians(friction))
    grid, flow = _strip(bed, dx, Coulomb(friction_angle=friction), curvature=curvature)
    x0, _, _ = _centroid(grid, bed)
    t, xc, _, u = _track(grid, flow, bed, 30.0)
    ode, t_stop = point_mass_on_arc_bed(bed, mu, x0, 40.0, curvature=curvature)
    _, u_ref = ode(np.minimum(t, min(t_stop, 40.0)))
    # speeds up to half a second before the point mass stops (a layer of finite length
    # stops over a few hundredths of a second about that instant; where it stops is
    # judged below)
    moving = t < t_stop - 0.5
    speed_error = np.abs(u - u_ref)[moving].max() / u_ref.max()
    message = f"speed error {100 * speed_error:.2f} % of the peak"
    if t_stop <= t[-1]:  # it stops on the grid
        travel = ode(t_stop)[0] - x0
        stop_error = abs(xc[-1] - ode(t_stop)[0]) / travel
        message += f", stop {xc[-1]:.2f} m vs {ode(t_stop)[0]:.2f} m ({100 * stop_error:.2f} %)"
        assert stop_error <= 0.02, message
        assert u[-1] == 0.0
    print(message)
    assert speed_error <= 0.02, message


def test_the_curvature_term_changes_where_a_concave_runout_stops():
    """The two ODEs differ by 12 % of the travel here: the test above can tell them apart."""
    mu = math.tan(math.radians(21.0))
    with_term, t1 = point_mass_on_arc_bed(CONCAVE, mu, 20.0, 60.0)
    without, t2 = point_mass_on_arc_bed(CONCAVE, mu, 20.0, 60.0, curvature=False)
    travel = with_term(t1)[0] - 20.0
    assert (without(t2)[0] - with_term(t1)[0]) / travel > 0.1
