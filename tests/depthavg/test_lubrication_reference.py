"""The inertia-less reference of slow layers (:func:`runout.depthavg.analytic.lubrication_layer`).

It is the reference for the solver's slow phase, so it is checked against an exact
solution first: a Newtonian current of fixed area spreading on a flat bed against a
wall follows Huppert's (1982) similarity solution ``h = (A²/(G t))^(1/5) f(ξ)``,
``x = ξ (A³ G t)^(1/5)``, ``f = (3/10)^(1/3) (ξ_N² − ξ²)^(1/3)``, ``G = g/(3ν)``, with
``ξ_N`` from the area. A Bingham layer below its yield profile everywhere does not move.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import gamma

from runout.constants import GRAVITY
from runout.depthavg.analytic import lubrication_layer
from runout.rheology import Bingham, Newtonian


def test_newtonian_current_follows_huppert_similarity_solution():
    mud = Newtonian(viscosity=50.0, density=2000.0)
    G = GRAVITY / (3.0 * mud.viscosity / mud.density)
    area, dx = 1.0, 0.05
    integral = math.sqrt(math.pi) * gamma(4.0 / 3.0) / (2.0 * gamma(11.0 / 6.0))
    xi_n = ((10.0 / 3.0) ** (1.0 / 3.0) / integral) ** 0.6
    x = (np.arange(240) + 0.5) * dx
    times = np.array([0.0, 20.0, 80.0, 160.0])
    h = lubrication_layer(mud, np.where(x < area, 1.0, 0.0), dx, times)
    for k, t in enumerate(times[1:], start=1):
        front = x[h[k] > 1e-6].max() + 0.5 * dx
        exact_front = xi_n * (area**3 * G * t) ** 0.2
        exact_top = (area**2 / (G * t)) ** 0.2 * 0.3 ** (1.0 / 3.0) * xi_n ** (2.0 / 3.0)
        print(f"t = {t:.0f} s: front {front:.3f} m (exact {exact_front:.3f}), "
              f"top {h[k].max():.4f} m (exact {exact_top:.4f})")  # fmt: skip
        assert front == pytest.approx(exact_front, rel=0.01)
        assert h[k].max() == pytest.approx(exact_top, rel=0.005)
        assert h[k].sum() * dx == pytest.approx(area, rel=1e-9)


def test_bingham_layer_below_its_yield_profile_stays_put():
    mud = Bingham(yield_stress=400.0, viscosity=300.0, density=2000.0)
    dx, length = 0.05, 6.0
    x = (np.arange(160) + 0.5) * dx
    depth = 2.0 * mud.yield_stress / (mud.density * GRAVITY)
    h0 = 0.95 * np.sqrt(depth * np.clip(length - x, 0.0, None))
    h = lubrication_layer(mud, h0, dx, [0.0, 50.0])
    np.testing.assert_array_equal(h[-1], h0)
    # and above it (1.2 times the profile) it spreads
    h = lubrication_layer(mud, 1.2 * h0, dx, [0.0, 50.0])
    assert np.max(np.abs(h[-1] - 1.2 * h0)) > 1e-3


@pytest.mark.parametrize(
    ("thickness", "spacing", "times", "message"),
    [
        ([1.0], 0.1, [0.0, 1.0], "1-D array"),
        ([1.0, -0.1], 0.1, [0.0, 1.0], "1-D array"),
        ([1.0, 0.0], 0.0, [0.0, 1.0], "spacing"),
        ([1.0, 0.0], 0.1, [1.0, 1.0], "increasing"),
    ],
)
def test_bad_input_is_refused(thickness, spacing, times, message):
    with pytest.raises(ValueError, match=message):
        lubrication_layer(Newtonian(viscosity=1.0, density=1000.0), thickness, spacing, times)
