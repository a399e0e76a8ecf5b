"""Walls and rigid obstacles: geometry classes and their Numba closest-point kernels.

Every wall is packed as a type code, an int64 vector, a float64 vector and a slice of a
shared float64 data array, so that one kernel (:func:`wall_contacts`) handles all of them.
A contact is a unit normal ``n`` (from the wall to the particle centre) and an overlap
``δ = R − d`` where ``d`` is the distance from the centre to the closest point of the wall.

* :class:`Plane` — infinite (one-sided half-space: the particle belongs on the side the
  normal points to; a centre that went through is pushed back along ``n``), or finite
  (a two-sided rectangle, a segment in 2-D) when ``half_extents`` is given.
* :class:`Box` — a solid oriented box obstacle.
* :class:`Cylinder` — a solid closed cylinder obstacle (in 2-D with its axis along y: a
  circular obstacle).
* :class:`BedProfile` — a 2-D bed ``z = f(x)`` through points, a
  ``scipy.interpolate.CubicSpline`` (natural or clamped: the seed's Annex V), one-sided
  (particles above it); in 3-D it is extruded along y.
* :class:`Heightfield` — a landlab raster grid's ``topographic__elevation`` as a triangle
  surface (see :mod:`runout.dem.heightfield`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from runout.dem.heightfield import heightfield_contacts

__all__ = [
    "MAX_WALL_CONTACTS",
    "BedProfile",
    "Box",
    "Cylinder",
    "Heightfield",
    "Plane",
    "Wall",
    "wall_contacts",
]

W_PLANE = 0
W_RECT = 1
W_BOX = 2
W_CYLINDER = 3
W_PROFILE = 4
W_HEIGHTFIELD = 5
NFPAR = 24
NIPAR = 4
MAX_WALL_CONTACTS = 4  # contacts one particle may have with one heightfield


def _vec(v, dim: int, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).ravel()
    if a.shape != (dim,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be {dim} finite numbers for a {dim}-D simulation, got {v!r}")
    if dim == 2:
        return np.array([a[0], 0.0, a[1]])
    return a.copy()


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    nrm = np.linalg.norm(v)
    if nrm == 0.0:
        raise ValueError(f"{name} must not be the zero vector")
    return v / nrm


def _perpendicular(n: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = a - np.dot(a, n) * n
    return u / np.linalg.norm(u)


class Wall:
    """Base class of walls; ``pack(dim)`` gives ``(type, ipar, fpar, data, nslots)``."""

    def pack(self, dim: int):  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class Plane(Wall):
    """A plane wall.

    Parameters
    ----------
    point, normal : sequence of float
        A point of the plane and its normal (2 numbers in 2-D: x, z; 3 in 3-D). The normal
        points to the side where the particles are.
    half_extents : sequence of float, optional
        Make the plane a finite two-sided rectangle centred on ``point`` with these half
        sizes along ``axis`` and ``normal × axis`` (in 2-D one number: a segment).
    axis : sequence of float, optional
        First in-plane direction of a finite plane (default: any perpendicular; in 2-D the
        direction in the x–z plane).
    """

    point: tuple
    normal: tuple
    half_extents: tuple | None = None
    axis: tuple | None = None

    def pack(self, dim):
        p = _vec(self.point, dim, "Plane point")
        n = _unit(_vec(self.normal, dim, "Plane normal"), "Plane normal")
        fp = np.zeros(NFPAR)
        fp[0:3] = p
        fp[3:6] = n
        if self.half_extents is None:
            return W_PLANE, np.zeros(NIPAR, np.int64), fp, np.zeros(0), 1
        he = np.asarray(self.half_extents, dtype=float).ravel()
        if dim == 2:
            u = np.array([n[2], 0.0, -n[0]])
            v = np.array([0.0, 1.0, 0.0])
            if he.shape != (1,):
                raise ValueError("a finite Plane in 2-D takes one half extent (a segment)")
            hu, hv = he[0], np.inf
        else:
            if he.shape != (2,):
                raise ValueError("a finite Plane in 3-D takes two half extents")
            u = _perpendicular(n) if self.axis is None else np.asarray(self.axis, float)
            u = _unit(u - np.dot(u, n) * n, "Plane axis")
            v = np.cross(n, u)
            hu, hv = he
        if not (hu > 0 and hv > 0):
            raise ValueError(f"Plane half_extents must be positive, got {self.half_extents!r}")
        fp[6:9] = u
        fp[9:12] = v
        fp[12] = hu
        fp[13] = hv
        return W_RECT, np.zeros(NIPAR, np.int64), fp, np.zeros(0), 1


@dataclass(frozen=True)
class Box(Wall):
    """A solid rectangular obstacle (a rectangle in 2-D).

    Parameters
    ----------
    center : sequence of float
        Centre (x, z in 2-D).
    half_extents : sequence of float
        Half sizes along the box axes (2 numbers in 2-D, 3 in 3-D).
    axes : array_like, optional
        3-D only: rows are the box axes (an orthonormal matrix); default the global axes.
    """

    center: tuple
    half_extents: tuple
    axes: tuple | None = None

    def pack(self, dim):
        c = _vec(self.center, dim, "Box center")
        he = np.asarray(self.half_extents, dtype=float).ravel()
        if he.shape != (dim,) or not np.all(he > 0):
            raise ValueError(f"Box half_extents must be {dim} positive numbers")
        if dim == 2:
            he = np.array([he[0], np.inf, he[1]])
        ax = np.eye(3) if self.axes is None else np.asarray(self.axes, dtype=float)
        if ax.shape != (3, 3) or not np.allclose(ax @ ax.T, np.eye(3), atol=1e-9):
            raise ValueError("Box axes must be a 3×3 orthonormal matrix")
        fp = np.zeros(NFPAR)
        fp[0:3] = c
        fp[3:12] = ax.ravel()
        fp[12:15] = he
        return W_BOX, np.zeros(NIPAR, np.int64), fp, np.zeros(0), 1


@dataclass(frozen=True)
class Cylinder(Wall):
    """A solid closed cylinder obstacle (a circular obstacle in 2-D).

    Parameters
    ----------
    center : sequence of float
        Centre of the axis segment.
    radius : float
        Cylinder radius.
    axis : sequence of float, optional
        3-D: axis direction (default z). 2-D: always y (out of the x–z plane).
    half_length : float
        Half length along the axis (3-D; infinite by default).
    """

    center: tuple
    radius: float
    axis: tuple | None = None
    half_length: float = math.inf

    def pack(self, dim):
        c = _vec(self.center, dim, "Cylinder center")
        if not (self.radius > 0 and math.isfinite(self.radius)):
            raise ValueError(f"Cylinder radius must be positive, got {self.radius!r}")
        if dim == 2:
            a = np.array([0.0, 1.0, 0.0])
            hl = math.inf
        else:
            a = _unit(np.asarray(self.axis if self.axis is not None else (0, 0, 1), float), "axis")
            hl = float(self.half_length)
            if not hl > 0:
                raise ValueError("Cylinder half_length must be positive")
        fp = np.zeros(NFPAR)
        fp[0:3] = c
        fp[3:6] = a
        fp[6] = self.radius
        fp[7] = hl
        return W_CYLINDER, np.zeros(NIPAR, np.int64), fp, np.zeros(0), 1


@dataclass(frozen=True)
class BedProfile(Wall):
    """A bed profile ``z = f(x)`` through points, by ``scipy.interpolate.CubicSpline``.

    Parameters
    ----------
    x, z : sequence of float
        Points of the profile, ``x`` strictly increasing.
    bc_type : str or tuple
        ``"natural"`` (zero curvature at the ends), ``"clamped"`` (zero slope) or a
        CubicSpline boundary tuple such as ``((1, s0), (1, s1))`` for given end slopes.

    Notes
    -----
    The contact is with the closest point of the curve (searched over ``[x − R, x + R]`` and
    refined by Newton's method); the bed's radius of curvature should exceed the particle
    radius where two-sided contact in a narrow trough would matter. Outside
    ``[x_0, x_n]`` there is no bed.
    """

    x: tuple
    z: tuple
    bc_type: object = "natural"
    spline: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        from runout._section import section_spline  # scipy only when a profile is built

        try:
            spline = section_spline(self.x, self.z, self.bc_type)
        except ValueError as err:
            raise ValueError(f"BedProfile: {err}") from None
        object.__setattr__(self, "spline", spline)

    def pack(self, dim):
        sp = self.spline
        nint = sp.x.size - 1
        data = np.concatenate([sp.x, sp.c.T.ravel()])  # breakpoints, then (d, c, b, a) rows
        ip = np.zeros(NIPAR, np.int64)
        ip[0] = nint
        return W_PROFILE, ip, np.zeros(NFPAR), data, 1

    def __call__(self, x):
        """Bed elevation at ``x``."""
        return self.spline(x)


@dataclass(frozen=True)
class Heightfield(Wall):
    """A landlab raster grid's ``topographic__elevation`` as a triangulated bed (3-D only).

    Each cell is split into two triangles along its (SW–NE) diagonal. A particle's contacts
    are the local minima of its distance to the surface (see
    :mod:`runout.dem.heightfield`), which is right on faces, edges and vertices, and gives
    two contacts in a trough narrower than the particle. The heights are read when the wall
    is added to a simulation.

    Parameters
    ----------
    grid : landlab.RasterModelGrid
        Grid with the node field ``topographic__elevation`` (m).
    bounds : (xmin, ymin, xmax, ymax), optional
        A window of the grid (map coordinates, m): the wall is the surface of the nodes
        with ``xmin <= x <= xmax`` and ``ymin <= y <= ymax`` only (e.g. a DEM zone and its
        margin), at least 2 × 2 nodes. A window reaching past the grid is cut to it.
        Default: the whole grid. Particles beyond the window's edge meet its edge
        triangles, as at the edge of a whole grid.

    Raises
    ------
    ValueError
        If ``bounds`` are not four finite numbers with ``xmin < xmax`` and
        ``ymin < ymax``, lie outside the grid, or hold fewer than 2 × 2 nodes; if the grid
        has no (finite) ``topographic__elevation`` (when the wall is packed).
    """

    grid: object
    bounds: tuple[float, float, float, float] | None = None

    def __post_init__(self):
        if self.bounds is not None:
            self.window()  # check the window now

    def window(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[slice, slice]]:
        """The nodes of the wall: ``(x, y, z, (rows, cols))``.

        ``x`` (ncols,) and ``y`` (nrows,) are the node coordinates of the window's columns
        and rows, ``z`` (nrows, ncols) the grid's ``topographic__elevation`` there (the
        whole grid without ``bounds``), and ``rows``, ``cols`` the slices of the grid's
        node rows and columns they are.
        """
        g = self.grid
        nr, nc = g.shape
        xs = np.asarray(g.x_of_node, dtype=float).reshape(nr, nc)[0]
        ys = np.asarray(g.y_of_node, dtype=float).reshape(nr, nc)[:, 0]
        rows, cols = slice(0, nr), slice(0, nc)
        if self.bounds is not None:
            b = np.asarray(self.bounds, dtype=float).ravel()
            if b.shape != (4,) or not np.all(np.isfinite(b)):
                raise ValueError(
                    f"bounds must be four finite numbers (xmin, ymin, xmax, ymax), got "
                    f"{self.bounds!r}"
                )
            xmin, ymin, xmax, ymax = b
            if not (xmin < xmax and ymin < ymax):
                raise ValueError(
                    f"bounds {tuple(b.tolist())} are an empty window: need xmin < xmax and "
                    "ymin < ymax"
                )
            extent = (xs[0], ys[0], xs[-1], ys[-1])
            if xmax < xs[0] or xmin > xs[-1] or ymax < ys[0] or ymin > ys[-1]:
                raise ValueError(
                    f"bounds {tuple(b.tolist())} lie outside the grid, whose nodes span "
                    f"x {extent[0]:g} … {extent[2]:g}, y {extent[1]:g} … {extent[3]:g}"
                )
            tol_x = 1e-9 * float(g.dx)
            tol_y = 1e-9 * float(g.dy)
            ci = np.flatnonzero((xs >= xmin - tol_x) & (xs <= xmax + tol_x))
            ri = np.flatnonzero((ys >= ymin - tol_y) & (ys <= ymax + tol_y))
            if ci.size < 2 or ri.size < 2:
                raise ValueError(
                    f"bounds {tuple(b.tolist())} hold {ri.size} × {ci.size} nodes of the grid "
                    f"(rows × columns; spacing {float(g.dy):g} × {float(g.dx):g} m): a "
                    "heightfield needs at least 2 × 2"
                )
            rows = slice(int(ri[0]), int(ri[-1]) + 1)
            cols = slice(int(ci[0]), int(ci[-1]) + 1)
        if "topographic__elevation" not in g.at_node:
            raise ValueError("the grid has no node field 'topographic__elevation'")
        z = np.asarray(g.at_node["topographic__elevation"], dtype=float).reshape(nr, nc)
        z = z[rows, cols]
        if not np.all(np.isfinite(z)):
            r, c = np.argwhere(~np.isfinite(z))[0]
            bad = (rows.start + int(r)) * nc + cols.start + int(c)
            raise ValueError(f"topographic__elevation is not finite at node {bad}")
        return xs[cols], ys[rows], z.copy(), (rows, cols)

    def pack(self, dim):
        if dim != 3:
            raise ValueError("Heightfield is a 3-D wall; use BedProfile in 2-D")
        g = self.grid
        x, y, z, _ = self.window()
        ip = np.zeros(NIPAR, np.int64)
        ip[0] = z.shape[0]
        ip[1] = z.shape[1]
        fp = np.zeros(NFPAR)
        fp[0] = float(x[0])
        fp[1] = float(y[0])
        fp[2] = float(g.dx)
        fp[3] = float(g.dy)
        return W_HEIGHTFIELD, ip, fp, z.ravel(), MAX_WALL_CONTACTS


@njit(cache=True, error_model="numpy")
def _spline_eval(data, nint, s):
    """Value and first two derivatives of the packed spline at ``s`` (clamped to the ends)."""
    lo = 0
    hi = nint
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if data[mid] <= s:
            lo = mid
        else:
            hi = mid
    t = s - data[lo]
    base = nint + 1 + 4 * lo
    c3 = data[base]
    c2 = data[base + 1]
    c1 = data[base + 2]
    c0 = data[base + 3]
    f = ((c3 * t + c2) * t + c1) * t + c0
    f1 = (3.0 * c3 * t + 2.0 * c2) * t + c1
    f2 = 6.0 * c3 * t + 2.0 * c2
    return f, f1, f2


# inlined into the particle kernel (Numba IR): called for every particle and wall at every
# step, a call of its own with four array views cost ~80 ns of reference counting
@njit(cache=True, error_model="numpy", inline="always")
def wall_contacts(wt, ip, fp, data, px, py, pz, r, out):
    """Contacts of the sphere (centre p, radius r) with one wall.

    Writes rows ``(n_x, n_y, n_z, δ)`` into ``out`` and returns their number
    (at most ``out.shape[0]``).
    """
    if wt == W_PLANE:
        d = (px - fp[0]) * fp[3] + (py - fp[1]) * fp[4] + (pz - fp[2]) * fp[5]
        if d < r:
            out[0, 0] = fp[3]
            out[0, 1] = fp[4]
            out[0, 2] = fp[5]
            out[0, 3] = r - d
            return 1
        return 0
    if wt == W_RECT:
        qx = px - fp[0]
        qy = py - fp[1]
        qz = pz - fp[2]
        dn = qx * fp[3] + qy * fp[4] + qz * fp[5]
        if abs(dn) >= r:
            return 0
        a = min(max(qx * fp[6] + qy * fp[7] + qz * fp[8], -fp[12]), fp[12])
        b = qx * fp[9] + qy * fp[10] + qz * fp[11]
        if fp[13] < np.inf:
            b = min(max(b, -fp[13]), fp[13])
        dx = qx - a * fp[6] - b * fp[9]
        dy = qy - a * fp[7] - b * fp[10]
        dz = qz - a * fp[8] - b * fp[11]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 >= r * r:
            return 0
        d = math.sqrt(d2)
        if d > 0.0:
            out[0, 0] = dx / d
            out[0, 1] = dy / d
            out[0, 2] = dz / d
        else:
            out[0, 0] = fp[3]
            out[0, 1] = fp[4]
            out[0, 2] = fp[5]
        out[0, 3] = r - d
        return 1
    if wt == W_BOX:
        qx = px - fp[0]
        qy = py - fp[1]
        qz = pz - fp[2]
        loc0 = qx * fp[3] + qy * fp[4] + qz * fp[5]
        loc1 = qx * fp[6] + qy * fp[7] + qz * fp[8]
        loc2 = qx * fp[9] + qy * fp[10] + qz * fp[11]
        h0 = fp[12]
        h1 = fp[13]
        h2 = fp[14]
        inside = abs(loc0) < h0 and abs(loc1) < h1 and abs(loc2) < h2
        if inside:
            # push out through the nearest face
            best = h0 - abs(loc0)
            ax = 0
            if h1 - abs(loc1) < best:
                best = h1 - abs(loc1)
                ax = 1
            if h2 - abs(loc2) < best:
                best = h2 - abs(loc2)
                ax = 2
            loc = loc0 if ax == 0 else (loc1 if ax == 1 else loc2)
            sgn = 1.0 if loc >= 0.0 else -1.0
            out[0, 0] = sgn * fp[3 + 3 * ax]
            out[0, 1] = sgn * fp[4 + 3 * ax]
            out[0, 2] = sgn * fp[5 + 3 * ax]
            out[0, 3] = r + best
            return 1
        c0 = min(max(loc0, -h0), h0)
        c1 = min(max(loc1, -h1), h1)
        c2 = min(max(loc2, -h2), h2)
        d0 = loc0 - c0
        d1 = loc1 - c1
        d2_ = loc2 - c2
        dd = d0 * d0 + d1 * d1 + d2_ * d2_
        if dd >= r * r:
            return 0
        d = math.sqrt(dd)
        out[0, 0] = (d0 * fp[3] + d1 * fp[6] + d2_ * fp[9]) / d
        out[0, 1] = (d0 * fp[4] + d1 * fp[7] + d2_ * fp[10]) / d
        out[0, 2] = (d0 * fp[5] + d1 * fp[8] + d2_ * fp[11]) / d
        out[0, 3] = r - d
        return 1
    if wt == W_CYLINDER:
        qx = px - fp[0]
        qy = py - fp[1]
        qz = pz - fp[2]
        s = qx * fp[3] + qy * fp[4] + qz * fp[5]
        rx = qx - s * fp[3]
        ry = qy - s * fp[4]
        rz = qz - s * fp[5]
        rho = math.sqrt(rx * rx + ry * ry + rz * rz)
        rc = fp[6]
        hl = fp[7]
        if rho > 0.0:
            ux = rx / rho
            uy = ry / rho
            uz = rz / rho
        else:
            ux, uy, uz = 0.0, 0.0, 0.0
        if abs(s) < hl and rho < rc:
            side = rc - rho
            cap = hl - abs(s)
            if side <= cap:
                if rho == 0.0:
                    return 0  # degenerate: on the axis of an infinite cylinder
                out[0, 0] = ux
                out[0, 1] = uy
                out[0, 2] = uz
                out[0, 3] = r + side
            else:
                sg = 1.0 if s >= 0.0 else -1.0
                out[0, 0] = sg * fp[3]
                out[0, 1] = sg * fp[4]
                out[0, 2] = sg * fp[5]
                out[0, 3] = r + cap
            return 1
        sc = min(max(s, -hl), hl)
        rcl = min(rho, rc)
        dx = qx - (sc * fp[3] + rcl * ux)
        dy = qy - (sc * fp[4] + rcl * uy)
        dz = qz - (sc * fp[5] + rcl * uz)
        dd = dx * dx + dy * dy + dz * dz
        if dd >= r * r:
            return 0
        d = math.sqrt(dd)
        out[0, 0] = dx / d
        out[0, 1] = dy / d
        out[0, 2] = dz / d
        out[0, 3] = r - d
        return 1
    if wt == W_PROFILE:
        nint = ip[0]
        x0 = data[0]
        x1 = data[nint]
        if px < x0 or px > x1:
            return 0
        lo = max(px - r, x0)
        hi = min(px + r, x1)
        best = np.inf
        bs = px
        nsamp = 16
        for k in range(nsamp + 1):
            s = lo + (hi - lo) * k / nsamp
            f, _, _ = _spline_eval(data, nint, s)
            dd = (s - px) ** 2 + (f - pz) ** 2
            if dd < best:
                best = dd
                bs = s
        h = (hi - lo) / nsamp
        for _ in range(30):
            f, f1, f2 = _spline_eval(data, nint, bs)
            g = (bs - px) + (f - pz) * f1
            gp = 1.0 + f1 * f1 + (f - pz) * f2
            if gp <= 0.0:
                break
            step = -g / gp
            step = min(max(step, -h), h)
            ns = min(max(bs + step, lo), hi)
            if abs(ns - bs) < 1e-15 * (1.0 + abs(bs)):
                bs = ns
                break
            bs = ns
        f, f1, _ = _spline_eval(data, nint, bs)
        fp0, _, _ = _spline_eval(data, nint, px)
        dx = px - bs
        dz = pz - f
        d = math.sqrt(dx * dx + dz * dz)
        above = pz >= fp0
        if above and d >= r:
            return 0
        if d > 1e-14 * (1.0 + r):
            nx = dx / d
            nz = dz / d
        else:
            inv = 1.0 / math.sqrt(1.0 + f1 * f1)
            nx = -f1 * inv
            nz = inv
        if not above:
            nx = -nx
            nz = -nz
            d = -d
        out[0, 0] = nx
        out[0, 1] = 0.0
        out[0, 2] = nz
        out[0, 3] = r - d
        return 1
    if wt == W_HEIGHTFIELD:
        return heightfield_contacts(ip, fp, data, px, py, pz, r, out)
    return 0
