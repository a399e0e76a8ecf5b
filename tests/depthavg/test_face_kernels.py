"""The branch-free face kernels against case-by-case references.

The face loops of the sweep compute every face between two core cells with
``interior_face`` (branch-free, so that the loops vectorise) and recompute the others
with ``face_values``. These tests hold the two to the same numbers, the row kernel to
face-by-face calls, and the HLL flux to a case-by-case textbook version.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.depthavg._faces import _row_faces, face_values, interior_face
from runout.depthavg._reconstruct import CLOSED, CORE, OPEN, cell_slopes
from runout.depthavg._riemann import hll_flux

G = 9.81
THR = 1e-4


def _random_cell(rng, status=CORE):
    """A cell tuple (V, z, c2, cosθ, status, u_n, u_t, β): dry, film or wet."""
    kind = rng.integers(3)
    V = (0.0, 0.5 * THR, rng.uniform(0.01, 2.0))[kind]
    c2 = rng.uniform(0.3, 1.0)
    u = (0.0, 0.0, rng.normal(0.0, 2.0))[kind]
    w = (0.0, 0.0, rng.normal(0.0, 2.0))[kind]
    beta = float(rng.choice([0.0, 1.0, rng.uniform()]))
    return (V, rng.normal(0.0, 1.0), c2, math.sqrt(c2), status, u, w, beta)


def _random_slopes(rng):
    if rng.uniform() < 0.3:
        return (0.0, 0.0, 0.0, 0.0)
    return tuple(float(x) for x in rng.normal(0.0, 0.05, 4))


def test_interior_face_equals_face_values_between_core_cells():
    rng = np.random.default_rng(7)
    for _ in range(4000):
        C0, C1 = _random_cell(rng), _random_cell(rng)
        S0, S1 = _random_slopes(rng), _random_slopes(rng)
        zf = 0.5 * (C0[1] + C1[1])
        zs = max(C0[1], C1[1]) + rng.uniform(-0.05, 0.05)
        a = interior_face(C0, C1, S0, S1, zf, zs, G, THR)
        b = face_values(C0, C1, S0, S1, zf, zs, G, THR)
        assert a == b, (C0, C1, S0, S1, zf, zs)


def _textbook_hll(WL, uL, vL, WR, uR, vR, c2L, c2R, g):
    """HLL with Toro's two-rarefaction speeds and exact dry-front speeds, case by case.

    Each side converts its pressure depth to volume with its own ``cos²θ`` (its own
    advected volume and wave speed); the star state's volume jump uses the face's larger
    ``cos²θ``, so that equal pressure depths carry no numerical diffusion of mass.
    """
    if WL <= 0.0 and WR <= 0.0:
        return 0.0, 0.0, 0.0
    aL = math.sqrt(g * c2L * WL) if WL > 0.0 else 0.0
    aR = math.sqrt(g * c2R * WR) if WR > 0.0 else 0.0
    if WL <= 0.0:
        sL, sR = uR - 2.0 * aR, uR + aR
    elif WR <= 0.0:
        sL, sR = uL - aL, uL + 2.0 * aL
    else:
        a_star = max(0.0, 0.5 * (aL + aR) + 0.25 * (uL - uR))
        u_star = 0.5 * (uL + uR) + aL - aR
        sL = min(uL - aL, u_star - a_star)
        sR = max(uR + aR, u_star + a_star)
    VL, VR = WL / c2L, WR / c2R
    fL = (VL * uL, VL * uL * uL + 0.5 * g * WL * WL)
    fR = (VR * uR, VR * uR * uR + 0.5 * g * WR * WR)
    jump = ((WR - WL) / max(c2L, c2R), VR * uR - VL * uL)
    if sL >= 0.0:
        flux = fL
    elif sR <= 0.0:
        flux = fR
    else:
        flux = tuple((sR * fL[k] - sL * fR[k] + sL * sR * jump[k]) / (sR - sL) for k in range(2))
    return flux[0], flux[1], flux[0] * (vL if flux[0] > 0.0 else vR)


@pytest.mark.parametrize("case", ["wet", "dry left", "dry right", "both dry", "supersonic"])
def test_hll_flux_matches_the_case_by_case_formulas(case):
    rng = np.random.default_rng(3)
    for _ in range(500):
        WL, WR = rng.uniform(0.01, 2.0, 2)
        uL, uR, vL, vR = rng.normal(0.0, 1.0, 4)
        if case == "dry left":
            WL, uL, vL = 0.0, 0.0, 0.0
        elif case == "dry right":
            WR, uR, vR = 0.0, 0.0, 0.0
        elif case == "both dry":
            WL = WR = uL = uR = vL = vR = 0.0
        elif case == "supersonic":
            uL = uR = 3.0 * math.sqrt(G * max(WL, WR)) * (1 if rng.uniform() < 0.5 else -1)
        c2L, c2R = rng.uniform(0.3, 1.0, 2)
        got = hll_flux(WL, uL, vL, WR, uR, vR, c2L, c2R, G)
        want = _textbook_hll(WL, uL, vL, WR, uR, vR, c2L, c2R, G)
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)


def test_hll_flux_of_equal_states_is_the_physical_flux():
    rng = np.random.default_rng(5)
    for _ in range(200):
        W, c2 = rng.uniform(0.01, 2.0), rng.uniform(0.3, 1.0)
        u, v = rng.normal(0.0, 3.0, 2)
        m, p, t = hll_flux(W, u, v, W, u, v, c2, c2, G)
        V = W / c2
        np.testing.assert_allclose([m, p, t], [V * u, V * u * u + 0.5 * G * W * W, V * u * v],
                                   rtol=1e-12, atol=1e-14)  # fmt: skip


def test_cell_slopes_limit_like_minmod():
    theta = 1.5
    # a smooth rise: the central difference; an extremum: zero; films: no velocity slope
    cell = lambda V, z, u, s=CORE: (V, z, 1.0, 1.0, s, u, 0.0, 1.0)  # noqa: E731
    dW, de, du, _ = cell_slopes(cell(1.1, 0.0, 1.2), cell(1.0, 0.0, 1.0), cell(1.2, 0.0, 1.4),
                                THR, theta)  # fmt: skip
    assert dW == pytest.approx(0.1) and de == pytest.approx(0.1) and du == pytest.approx(0.2)
    dW, de, du, _ = cell_slopes(cell(1.2, 0.0, 1.0), cell(1.0, 0.0, 1.1), cell(1.0, 0.0, 0.9),
                                THR, theta)  # fmt: skip
    assert dW == 0.0 and de == 0.0 and du == pytest.approx(-0.1)
    # a closed neighbour mirrors the cell: flat surface and reversed normal velocity
    wall = cell(0.0, 9.0, 0.0, CLOSED)
    dW, de, du, _ = cell_slopes(cell(1.2, 0.0, 1.0), cell(1.0, 0.0, 0.8), wall, THR, theta)
    assert dW == 0.0 and de == 0.0 and du == 0.0  # u - u_m = 0.2 > 0, -u - u = -2 < 0
    # an open (outflow ghost) cell and a dry cell have no slopes
    assert cell_slopes(cell(1.0, 0.0, 1.0, OPEN), cell(0.5, 0.0, 0.0), cell(2.0, 0.0, 2.0),
                       THR, theta) == (0.0, 0.0, 0.0, 0.0)  # fmt: skip
    assert cell_slopes(cell(0.0, 0.0, 0.0), cell(0.5, 0.0, 0.0), cell(2.0, 0.0, 2.0),
                       THR, theta) == (0.0, 0.0, 0.0, 0.0)  # fmt: skip


def test_cell_slopes_of_a_uniform_layer_across_a_slope_break_are_zero():
    """A layer of one bed-normal thickness over a 30°/60°/75° bed: no depth slope.

    (The pressure depth W = h cosθ jumps at the breaks; reconstructed from W, the cell
    on the break would extrapolate a thinner face towards the steeper side and hold
    back its outflow.)
    """
    h = 0.4

    def cell(angle, u):
        c = math.cos(math.radians(angle))
        return (h / c, 0.0, c * c, c, CORE, u, 0.0, 0.0)

    dW, _, _, _ = cell_slopes(cell(60.0, 3.0), cell(30.0, 4.0), cell(75.0, 2.0), THR, 1.5)
    assert abs(dW) < 1e-15  # round-off of h / cosθ · cosθ


@pytest.mark.parametrize(("dj", "di"), [(1, 0), (0, 1)])
def test_row_of_faces_equals_face_by_face_with_walls_and_open_ghosts(dj, di):
    """A row mixing core cells, walls and an open ghost: the fix-up must catch them all."""
    rng = np.random.default_rng(11)
    NY, NX = 4, 40
    V = rng.uniform(0.0, 1.5, (NY, NX))
    V[rng.uniform(size=V.shape) < 0.2] = 0.0
    z = rng.normal(0.0, 0.3, (NY, NX))
    c2 = rng.uniform(0.5, 1.0, (NY, NX))
    cth = np.sqrt(c2)
    st = np.full((NY, NX), CORE, dtype=np.int8)
    st[:, [0, 7, 8, 23]] = CLOSED
    st[:, NX - 1] = OPEN
    st[2, 15] = CLOSED
    st[2, 30] = OPEN
    UN, UT = rng.normal(0.0, 1.0, (2, NY, NX))
    B = rng.uniform(0.0, 1.0, (NY, NX))
    zf = rng.normal(0.0, 0.3, (2, NY, NX))
    S0, S1 = rng.normal(0.0, 0.05, (2, 4, NX))
    F = np.zeros((NY, NX))
    AD = np.zeros((NY, NX), dtype=np.uint8)
    out = np.zeros((4, NX))
    j, a, b = 1, 1, NX - 1
    _row_faces(V, z, c2, cth, st, UN, UT, B, zf, F, j, a, b, dj, di, G, THR, S0, S1,
               out[0], out[1], out[2], out[3], True, AD, 1.0, (0.0, 0.5))  # fmt: skip

    def cell(jj, ii):
        return (V[jj, ii], z[jj, ii], c2[jj, ii], cth[jj, ii], st[jj, ii], UN[jj, ii],
                UT[jj, ii], B[jj, ii])  # fmt: skip

    special = 0
    for i in range(a, b):
        want = face_values(cell(j, i), cell(j + dj, i + di), tuple(S0[:, i]),
                           tuple(S1[:, i + di]), zf[0, j, i], zf[1, j, i], G, THR)  # fmt: skip
        assert tuple(out[:, i]) == want, i
        assert F[j, i] == want[0]
        special += st[j, i] != CORE or st[j + dj, i + di] != CORE
    assert special >= 5  # the row did test walls and the open ghost
