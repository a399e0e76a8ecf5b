"""Profile scenes: a slope section given as points, run as a one-row channel.

A :class:`BedProfile` interpolates the points of a longitudinal section with a cubic
spline (:class:`scipy.interpolate.CubicSpline`, natural or clamped ends) and exposes
the spline, its slope, angle, curvature, arc length and bed normal, so that the
depth-averaged solver and the DEM can share the same bed. :func:`profile_grid`
samples it onto a landlab grid of three rows whose outer rows are the channel's side
walls (closed nodes) and whose middle row, at y = 0, is the channel of ``width``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import quad

from runout._section import section_spline

__all__ = ["BedProfile", "profile_grid"]


class BedProfile:
    """A bed z(x) through given points of a section, as a cubic spline.

    Parameters
    ----------
    x : sequence of float
        Horizontal distances along the section (m), strictly increasing, at least 2.
    z : sequence of float
        Elevations at those distances (m).
    end_conditions : {"natural", "clamped"}
        ``"natural"``: zero curvature at both ends. ``"clamped"``: given slopes at both
        ends, ``end_slopes`` (zero slope, scipy's ``"clamped"``, by default).
    end_slopes : (float, float), optional
        dz/dx at the first and the last point for clamped ends.

    Attributes
    ----------
    spline : scipy.interpolate.CubicSpline
        The interpolant; ``spline(x, 1)`` is dz/dx, ``spline(x, 2)`` d²z/dx².
    """

    def __init__(
        self,
        x: Sequence[float],
        z: Sequence[float],
        end_conditions: str = "natural",
        end_slopes: tuple[float, float] | None = None,
    ):
        if end_conditions == "natural":
            if end_slopes is not None:
                raise ValueError("end_slopes are given only with clamped ends")
            bc = "natural"
        elif end_conditions == "clamped":
            bc = "clamped" if end_slopes is None else ((1, end_slopes[0]), (1, end_slopes[1]))
        else:
            raise ValueError(
                f"end_conditions must be 'natural' or 'clamped', got {end_conditions!r}"
            )
        self.end_conditions = end_conditions
        self.end_slopes = tuple(end_slopes) if end_slopes is not None else None
        self.spline = section_spline(x, z, bc)
        self.points = (np.asarray(x, dtype=float), np.asarray(z, dtype=float))

    @property
    def x_min(self) -> float:
        """First point of the section (m)."""
        return float(self.points[0][0])

    @property
    def x_max(self) -> float:
        """Last point of the section (m)."""
        return float(self.points[0][-1])

    def elevation(self, x: ArrayLike) -> NDArray[np.float64]:
        """Bed elevation z(x) (m)."""
        return self.spline(np.asarray(x, dtype=float))

    def slope(self, x: ArrayLike) -> NDArray[np.float64]:
        """Bed gradient dz/dx (negative where the bed falls towards +x)."""
        return self.spline(np.asarray(x, dtype=float), 1)

    def angle(self, x: ArrayLike) -> NDArray[np.float64]:
        """Bed inclination (degrees), positive where the bed falls towards +x."""
        return np.degrees(np.arctan(-self.slope(x)))

    def curvature(self, x: ArrayLike) -> NDArray[np.float64]:
        """Signed curvature of the bed (1/m), positive where it is concave up."""
        x = np.asarray(x, dtype=float)
        d1 = self.spline(x, 1)
        return self.spline(x, 2) / (1.0 + d1**2) ** 1.5

    def normal(self, x: ArrayLike) -> NDArray[np.float64]:
        """Unit bed normal ``(n_x, n_z)`` pointing out of the bed, shape ``x.shape + (2,)``."""
        d1 = self.slope(x)
        norm = np.sqrt(1.0 + d1**2)
        return np.stack([-d1 / norm, 1.0 / norm], axis=-1)

    def arc_length(self, x0: float, x1: float) -> float:
        """Length along the bed (m) between horizontal positions ``x0`` and ``x1``."""
        value, _ = quad(lambda s: float(np.sqrt(1.0 + self.spline(s, 1) ** 2)), x0, x1, limit=200)
        return float(value)

    def sample(self, spacing: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Nodes ``x`` from the first point at ``spacing`` (not beyond the last) and ``z(x)``."""
        if not spacing > 0.0:
            raise ValueError(f"spacing must be > 0, got {spacing!r}")
        n = int(np.floor((self.x_max - self.x_min) / spacing + 1e-9)) + 1
        if n < 3:
            raise ValueError(f"spacing {spacing:g} m leaves fewer than 3 nodes on the profile")
        x = self.x_min + spacing * np.arange(n)
        return x, self.elevation(x)


def profile_grid(profile: BedProfile, spacing: float, width: float):
    """A landlab grid of one channel row along ``profile``.

    Parameters
    ----------
    profile : BedProfile
        The bed.
    spacing : float
        Node spacing along the section (m).
    width : float
        Channel width (m): the grid's row spacing, so that a node holds ``spacing × width``
        of plan area.

    Returns
    -------
    landlab.RasterModelGrid
        Shape ``(3, n)``, spacing ``(spacing, width)``, the middle row at y = 0, with the
        field ``topographic__elevation``; the outer rows are closed (the side walls).
    """
    from landlab import RasterModelGrid

    if not width > 0.0:
        raise ValueError(f"width must be > 0, got {width!r}")
    x, z = profile.sample(spacing)
    grid = RasterModelGrid(
        (3, x.size), xy_spacing=(spacing, width), xy_of_lower_left=(x[0], -width)
    )
    grid.add_field("topographic__elevation", np.tile(z, 3), at="node")
    grid.status_at_node[grid.nodes_at_top_edge] = grid.BC_NODE_IS_CLOSED
    grid.status_at_node[grid.nodes_at_bottom_edge] = grid.BC_NODE_IS_CLOSED
    return grid
