"""Exact solutions the depth-averaged solver is verified against.

Kept beside the solver (as AvaFrame keeps its analytic test cases), used by the
tests and the benchmarks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.sparse import diags_array

from runout.constants import GRAVITY
from runout.rheology import Rheology

__all__ = [
    "ArcBed",
    "coulomb_block_acceleration",
    "lubrication_layer",
    "mangeney",
    "point_mass_on_arc_bed",
    "ritter",
    "uniform_layer_speed",
]


def ritter(x: ArrayLike, t: float, h0: float, *, gravity: float = GRAVITY, x0: float = 0.0):
    """Ritter's dam break over a dry, flat, frictionless bed.

    At ``t = 0`` the depth is ``h0`` for ``x < x0`` and 0 beyond. For ``t > 0``, with
    ``c0 = sqrt(g h0)`` and ``ξ = (x − x0)/t``: ``h = h0`` for ``ξ ≤ −c0``,
    ``h = (2c0 − ξ)² / (9g)`` and ``u = 2(ξ + c0)/3`` for ``−c0 < ξ < 2c0``, and a dry
    bed beyond the front ``ξ = 2c0``.

    Returns
    -------
    h, u : ndarray
        Depth (m) and velocity (m/s).
    """
    x = np.asarray(x, dtype=float)
    if t <= 0.0:
        h = np.where(x < x0, h0, 0.0)
        return h, np.zeros_like(h)
    c0 = math.sqrt(gravity * h0)
    xi = (x - x0) / t
    fan = (xi > -c0) & (xi < 2.0 * c0)
    h = np.where(xi <= -c0, h0, np.where(fan, (2.0 * c0 - xi) ** 2 / (9.0 * gravity), 0.0))
    u = np.where(fan, 2.0 * (xi + c0) / 3.0, 0.0)
    return h, u


def mangeney(
    xi: ArrayLike,
    t: float,
    h0: float,
    slope: float,
    friction_angle: float,
    *,
    gravity: float = GRAVITY,
):
    """Dam break of a Coulomb material on an inclined plane (Mangeney et al. 2000).

    In slope-parallel coordinates ``ξ`` (downslope), with bed-normal thickness, the
    solution is Ritter's with gravity ``g cosθ`` in a frame accelerating at
    ``m = g cosθ (tanθ − tanδ)``: with ``c0 = sqrt(g h0 cosθ)`` and
    ``s = (ξ − m t²/2) / t``, ``h = (2c0 − s)² / (9 g cosθ)`` for ``−c0 < s < 2c0``,
    ``h0`` upslope of the rarefaction and 0 beyond the front. Valid while the
    material keeps moving (``tanθ > tanδ``).

    Returns
    -------
    h, u : ndarray
        Bed-normal thickness (m) and slope-parallel velocity (m/s).
    """
    th, de = math.radians(slope), math.radians(friction_angle)
    g_n = gravity * math.cos(th)
    m = g_n * (math.tan(th) - math.tan(de))
    xi = np.asarray(xi, dtype=float)
    h, u = ritter(xi - 0.5 * m * t * t, t, h0, gravity=g_n)
    return h, np.where(h > 0.0, u + m * t, 0.0) if t > 0 else u


def coulomb_block_acceleration(slope: float, friction_angle: float, *, gravity: float = GRAVITY):
    """Slope-parallel acceleration ``g (sinθ − cosθ tanδ)`` of a sliding Coulomb block."""
    th, de = math.radians(slope), math.radians(friction_angle)
    return gravity * (math.sin(th) - math.cos(th) * math.tan(de))


def uniform_layer_speed(
    rheology: Rheology, depth: float, slope: float, times: ArrayLike, speed0: float = 0.0
) -> NDArray[np.float64]:
    """Speed of an infinite uniform layer: ``du/dt = g sinθ − τ_b(h, u)/(ρ h)``.

    Integrated with scipy's implicit Radau method (stiff friction) to a relative
    tolerance of 1e-10; the speed cannot go negative (friction stops, never reverses).
    """
    times = np.asarray(times, dtype=float)
    drive = GRAVITY * math.sin(math.radians(slope))
    rho_h = rheology.density * depth

    def rate(_t, u):
        v = max(float(u[0]), 0.0)
        du = drive - float(rheology.basal_shear_stress(depth, v, slope)) / rho_h
        return [0.0 if (v <= 0.0 and du < 0.0) else du]

    sol = solve_ivp(
        rate,
        (0.0, float(times.max())),
        [speed0],
        method="Radau",
        t_eval=times,
        rtol=1e-10,
        atol=1e-12,
    )
    if not sol.success:  # pragma: no cover - scipy failure
        raise RuntimeError(f"reference ODE failed: {sol.message}")
    return np.maximum(sol.y[0], 0.0)


@dataclass(frozen=True)
class ArcBed:
    """A slope section: straight at ``upper`` degrees, a circular arc, straight at ``lower``.

    ``x`` is horizontal (map) distance, downslope positive; the bed falls at ``upper``
    degrees for ``0 <= x < length`` (horizontal length), then follows an arc of
    ``radius`` (m) to ``lower`` degrees, then stays at ``lower``. ``lower < upper``
    makes the arc concave (the bed flattens), ``lower > upper`` convex. On the arc the
    sine of the slope angle is linear in ``x`` (``d sinθ / dx = ∓1/R``: a circle), so
    the elevation is exact: ``z = z_a + (cosθ(x) − cosθ_a) / k`` with ``k = d sinθ/dx``.
    ``z(0) = 0``.
    """

    upper: float
    lower: float
    radius: float
    length: float

    @property
    def arc_end(self) -> float:
        """Horizontal position of the end of the arc (m)."""
        s1, s2 = (math.sin(math.radians(a)) for a in (self.upper, self.lower))
        return self.length + abs(s2 - s1) * self.radius

    @property
    def concave(self) -> bool:
        return self.lower < self.upper

    def _k(self) -> float:
        return (-1.0 if self.concave else 1.0) / self.radius

    def slope_sine(self, x: ArrayLike) -> NDArray[np.float64]:
        """Sine of the slope angle (downslope positive) at ``x``."""
        x = np.asarray(x, dtype=float)
        s1, s2 = (math.sin(math.radians(a)) for a in (self.upper, self.lower))
        arc = s1 + self._k() * (x - self.length)
        return np.where(x < self.length, s1, np.where(x > self.arc_end, s2, arc))

    def elevation(self, x: ArrayLike) -> NDArray[np.float64]:
        """Bed elevation (m) at ``x``."""
        x = np.asarray(x, dtype=float)
        t1 = math.tan(math.radians(self.upper))
        c1 = math.cos(math.radians(self.upper))
        za = -t1 * self.length
        k = self._k()
        s = self.slope_sine(np.clip(x, self.length, self.arc_end))
        on_arc = za + (np.sqrt(1.0 - s * s) - c1) / k
        zb = za + (math.cos(math.radians(self.lower)) - c1) / k
        t2 = math.tan(math.radians(self.lower))
        return np.where(
            x < self.length,
            -t1 * x,
            np.where(x > self.arc_end, zb - t2 * (x - self.arc_end), on_arc),
        )

    def curvature(self, x: ArrayLike) -> NDArray[np.float64]:
        """Signed curvature (1/m): ``+1/R`` on a concave arc, ``−1/R`` on a convex one."""
        x = np.asarray(x, dtype=float)
        on = (x >= self.length) & (x <= self.arc_end)
        return np.where(on, (1.0 if self.concave else -1.0) / self.radius, 0.0)


def point_mass_on_arc_bed(
    bed: ArcBed,
    friction_coefficient: float,
    x0: float,
    t_end: float,
    *,
    curvature: bool = True,
    gravity: float = GRAVITY,
):
    """A Coulomb point mass released at rest at ``x0`` on an :class:`ArcBed`.

    Along the bed ``du/dt = g sinθ − μ (g cosθ + κ u²)`` while it moves (``κ`` the signed
    curvature: the centripetal part of the normal stress, added on a concave bed and
    taken off on a convex one; without ``curvature``: ``μ g cosθ`` alone), with
    ``dx/dt = u cosθ``. Where the normal stress would be negative the mass is airborne
    and feels no friction (it is kept on the bed: use arcs where that does not
    happen). Integrated by scipy's RK45 to ``rtol = 1e-10``; it stops for good where the
    drive cannot overcome static friction.

    Returns
    -------
    scipy.integrate.OdeSolution, float
        The dense solution of ``(x, u)`` in time, and the time at which it stopped
        (``inf`` if it did not).
    """

    def rate(_t, y):
        x, u = y
        s = float(bed.slope_sine(x))
        c = math.sqrt(1.0 - s * s)
        normal = gravity * c + (float(bed.curvature(x)) * u * u if curvature else 0.0)
        a = gravity * s - friction_coefficient * max(normal, 0.0)
        if u <= 0.0 and a <= 0.0:
            return [0.0, 0.0]
        return [u * c, a]

    def stopped(t, y):
        return y[1] if t > 0.0 else 1.0

    stopped.terminal = True
    stopped.direction = -1
    sol = solve_ivp(
        rate, (0.0, t_end), [x0, 0.0], dense_output=True, events=stopped, rtol=1e-10, atol=1e-10
    )
    if not sol.success:  # pragma: no cover - scipy failure
        raise RuntimeError(f"reference ODE failed: {sol.message}")
    t_stop = float(sol.t_events[0][0]) if sol.t_events[0].size else math.inf
    return sol.sol, t_stop


def lubrication_layer(
    rheology: Rheology,
    thickness: ArrayLike,
    spacing: float,
    times: ArrayLike,
    *,
    rtol: float = 1e-7,
    atol: float = 1e-9,
) -> NDArray[np.float64]:
    """A slow layer on a flat bed between two walls: the inertia-less limit.

    Where inertia is negligible (the late, slow phase of a viscous or viscoplastic
    slump), the depth-averaged momentum balance reduces to the steady-flow law: the
    layer moves at the mean velocity of steady uniform flow driven by its own surface
    slope, ``Ū = rheology.mean_velocity(h, asin|∂h/∂x|)``, and
    ``∂h/∂t + ∂(h Ū)/∂x = 0`` (lubrication theory; for Bingham,
    ``h Ū = ρ g |∂h/∂x| Y² (3h − Y) / (6 μ_B)`` with ``Y = h − τ_y / (ρ g |∂h/∂x|)``,
    Liu & Mei 1989, Balmforth et al. 2006). This is the same closure the solver uses
    (Buckingham's cubic for Bingham), so it is the reference for the solver's slow
    phase: a deposit may move on only as fast as this.

    Finite volumes on the cells of ``thickness`` (the face's depth the mean of its two
    cells, its slope their difference over ``spacing``, taken as the sine of at most
    89.9°: a face that steep is far from the slow limit anyway), no flux through the two
    ends, integrated by scipy's BDF with a banded Jacobian.

    Parameters
    ----------
    rheology : Rheology
        A model with a steady uniform flow (``mean_velocity``).
    thickness : array_like
        Thickness of the cells at ``times[0]`` (m), >= 0.
    spacing : float
        Cell size (m), > 0.
    times : array_like
        Increasing times (s) at which to return the thickness; the first is the start.

    Returns
    -------
    ndarray, shape (len(times), len(thickness))
        The thickness of the cells at ``times``.
    """
    h0 = np.asarray(thickness, dtype=float)
    t = np.asarray(times, dtype=float)
    if h0.ndim != 1 or h0.size < 2 or np.any(~np.isfinite(h0)) or np.any(h0 < 0.0):
        raise ValueError("thickness must be a 1-D array of at least 2 finite values >= 0")
    if not spacing > 0.0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0.0):
        raise ValueError("times must be at least 2 increasing values")

    def flux(h):
        slope = np.diff(h) / spacing
        depth = 0.5 * (h[1:] + h[:-1])
        angle = np.minimum(np.degrees(np.arcsin(np.minimum(np.abs(slope), 1.0))), 89.9)
        q = -np.sign(slope) * depth * np.asarray(rheology.mean_velocity(depth, angle))
        return np.concatenate(([0.0], q, [0.0]))

    def rate(_t, h):
        q = flux(np.maximum(h, 0.0))
        return -(q[1:] - q[:-1]) / spacing

    n = h0.size
    pattern = diags_array([np.ones(n - abs(k)) for k in range(-2, 3)], offsets=range(-2, 3))
    sol = solve_ivp(
        rate, (t[0], t[-1]), h0, method="BDF", t_eval=t, jac_sparsity=pattern,
        rtol=rtol, atol=atol,
    )  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the lubrication reference failed: {sol.message}")
    return sol.y.T.copy()
