"""Cubic-spline bed sections shared by the profile scenes and the DEM's 2-D bed."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.interpolate import CubicSpline


def section_spline(x: Sequence[float], z: Sequence[float], bc_type: object = "natural"):
    """A :class:`scipy.interpolate.CubicSpline` through the points of a section.

    Parameters
    ----------
    x, z : sequence of float
        Horizontal distances (m), strictly increasing, at least 2, and elevations (m).
    bc_type : str or tuple
        Passed to :class:`~scipy.interpolate.CubicSpline` (``"natural"``,
        ``"clamped"``, or ``((1, s0), (1, s1))`` for given end slopes).

    Raises
    ------
    ValueError
        If the points are not 1-D of the same length >= 2, not finite, or ``x`` is not
        strictly increasing.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    if x.ndim != 1 or x.shape != z.shape or x.size < 2:
        raise ValueError("x and z must be 1-D sequences of the same length, at least 2")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
        raise ValueError("x and z must be finite")
    if np.any(np.diff(x) <= 0.0):
        raise ValueError("x must be strictly increasing")
    return CubicSpline(x, z, bc_type=bc_type)
