"""A DEM zone: where, which grains, which structures.

A :class:`Zone` is given by the user in map coordinates (a polygon) or as node ids; it
is checked against the grid it is placed on by :meth:`Zone.place`, which returns the
zone's :class:`ZoneCells` (its nodes, its margin, the window of terrain the DEM sees).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from runout.constants import GRAVITY
from runout.dem.materials import LinearSpringDashpot, Material
from runout.dem.walls import Box, Cylinder, Plane, Wall

__all__ = [
    "EQUAL_SPHERES_PACKING",
    "RANDOM_CLOSE_PACKING",
    "Zone",
    "ZoneCells",
    "basal_friction",
    "carved_elevation",
    "default_grain_material",
]

RANDOM_CLOSE_PACKING = 0.74
"""The largest solid fraction accepted for a mixture of sizes (the densest packing of
equal spheres; mixtures pack denser than one size can at random)."""

EQUAL_SPHERES_PACKING = 0.64
"""The largest solid fraction accepted for grains of one size: their random close
packing. Above it the grains could not hold the bulk volume they carry: a pile of them
would stand higher than the continuum's material it replaces."""


def phi_ok(phi: float) -> bool:
    """Whether a solid fraction is a finite number in (0, RANDOM_CLOSE_PACKING]."""
    return math.isfinite(phi) and 0.0 < phi <= RANDOM_CLOSE_PACKING


def basal_friction(rheology) -> float | None:
    """The Coulomb friction coefficient of a rheology (``tan δ`` or Voellmy's ``μ``), or
    None for one without (Newtonian, Bingham, Bagnold …)."""
    mu = getattr(rheology, "friction_coefficient", None)
    if mu is not None:
        return float(mu)
    angle = getattr(rheology, "friction_angle", None)
    if angle is not None and float(angle) > 0.0:
        return math.tan(math.radians(float(angle)))
    return None


def default_grain_material(
    diameter: float,
    bulk_density: float,
    friction: float = 0.5,
    rolling_friction: float | None = None,
    impact_speed: float = 0.0,
    grain_density: float | None = None,
) -> LinearSpringDashpot:
    """A linear spring–dashpot for grains of ``diameter`` in a mixture of ``bulk_density``.

    The stiffness makes the static overlap under a column ten grains deep 0.5 % of a
    diameter: ``k_n = F / δ`` with ``F = ρ g (10 d) d²`` and ``δ = 0.005 d``, i.e.
    ``k_n = 2000 ρ g d²``; and, given an ``impact_speed`` v (m/s) and the grains'
    ``grain_density``, at least so stiff that a grain arriving at v on a wall overlaps it
    by no more than a tenth of its radius, ``k_n ≥ m (v / 0.1 r)²`` (a stream arriving at
    8 m/s pressed grains with the static stiffness alone past the DEM's overlap limit);
    restitution 0.3 (ζ ≈ 0.36), contact friction ``friction``
    (a zone in a run takes the continuum rheology's Coulomb coefficient, see
    :func:`basal_friction`, so that the grains are not stopped by a friction the
    continuum does not have) and rolling friction ``rolling_friction`` (default: the
    contact friction). Spheres without rolling resistance roll on the bed: a layer of
    them resists less than its contact friction, and not as a Coulomb material (its
    ``μ_eff`` varies by 45 % with slope and thickness in the calibration of
    :func:`runout.coupling.calibrate_friction`); with rolling friction equal to the
    contact friction the layer slides as a block at ``μ_eff`` ≈ the contact friction.
    Calibrate the continuum to the grains where the two must agree closely.
    """
    kn = 2000.0 * bulk_density * GRAVITY * diameter**2
    if impact_speed > 0.0:
        rho = bulk_density if grain_density is None else grain_density
        mass = rho * math.pi / 6.0 * diameter**3
        kn = max(kn, mass * (impact_speed / (0.05 * diameter)) ** 2)
    rolling = friction if rolling_friction is None else rolling_friction
    return LinearSpringDashpot.from_restitution(
        kn,
        0.3,
        friction=friction,
        rolling_friction=rolling,
        tangential_damping_ratio=0.3,
    )


@dataclass
class ZoneCells:
    """A zone placed on a grid.

    Attributes
    ----------
    nodes : ndarray of int
        The zone's core nodes (sorted).
    inside : ndarray of bool
        At-node: in the zone.
    margin : ndarray of int
        Core nodes outside the zone within ``margin_cells`` of it (Chebyshev distance):
        material there wakes a dormant zone.
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)`` of the zone's nodes and its margin: the window of
        terrain the DEM sees.
    """

    nodes: NDArray[np.int64]
    inside: NDArray[np.bool_]
    margin: NDArray[np.int64]
    bounds: tuple[float, float, float, float]


@dataclass
class Zone:
    """A region of the map where the material is simulated as DEM grains.

    Parameters
    ----------
    polygon : sequence of (x, y), optional
        The zone's outline in map coordinates (m); nodes inside it belong to the zone.
    nodes : sequence of int, optional
        Or the zone's node ids (core nodes). Give exactly one of ``polygon`` and
        ``nodes``.
    grain_diameter : float or sequence of (diameter, fraction)
        Grain diameter (m), or a mixture: diameters with the fractions of the solid
        volume they make up (summing to one).
    solid_fraction : float
        Solid fraction φ that converts the continuum's bulk volume into the grains' solid
        volume: a grain of solid volume ``V_s`` carries the bulk volume ``V_s / φ``. In
        (0, 0.64] for one grain size (the random close packing of equal spheres), (0,
        0.74] for a mixture.
    grain_density : float
        Density of the grains' solid (kg/m³).
    material : runout.dem.LinearSpringDashpot or runout.dem.HertzMindlin, optional
        The grains' contact law, also used for the terrain and the structures; default
        :func:`default_grain_material` for the mean diameter, with the contact friction
        of the continuum's rheology (:func:`basal_friction`; 0.5 for one without).
    structures : sequence of runout.dem.Box, Cylinder or Plane
        Walls inside the zone (check dams, piers, walls), in 3-D map coordinates.
    margin_cells : int
        Width (cells) of the ring around the zone that wakes it when material arrives.
    carve_margin : float
        The DEM's terrain is the grid's with the structures carved out: under each
        structure's footprint, widened by this much (m) on every side, the terrain is
        replaced by the straight line between the footprint's edges across its shorter
        side (so that a check dam which is part of the DEM file does not stand twice).
    name : str
        A name for messages and results.
    """

    polygon: Sequence[Sequence[float]] | None = None
    nodes: Sequence[int] | None = None
    grain_diameter: float | Sequence[Sequence[float]] = 0.5
    solid_fraction: float = 0.6
    grain_density: float = 2650.0
    material: Material | None = None
    structures: Sequence[Wall] = field(default_factory=tuple)
    margin_cells: int = 2
    carve_margin: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        what = f"zone {self.name!r}" if self.name else "zone"
        if (self.polygon is None) == (self.nodes is None):
            raise ValueError(f"{what}: give exactly one of polygon and nodes")
        if self.polygon is not None:
            poly = np.asarray(self.polygon, dtype=float)
            if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
                raise ValueError(
                    f"{what}: polygon must be at least three (x, y) vertices, got shape "
                    f"{poly.shape}"
                )
            if not np.all(np.isfinite(poly)):
                raise ValueError(f"{what}: polygon vertices must be finite")
        sizes, fractions = self.grain_sizes()
        if (
            sizes.size == 1
            and phi_ok(self.solid_fraction)
            and self.solid_fraction > EQUAL_SPHERES_PACKING
        ):
            raise ValueError(
                f"{what}: solid_fraction {self.solid_fraction:g} is above what grains of one "
                f"size pack at random ({EQUAL_SPHERES_PACKING}): give a mixture of sizes or a "
                "lower solid fraction"
            )
        if not (np.all(np.isfinite(sizes)) and np.all(sizes > 0.0)):
            raise ValueError(f"{what}: grain diameters must be positive, got {sizes.tolist()}")
        if not (np.all(fractions > 0.0) and abs(fractions.sum() - 1.0) < 1e-9):
            raise ValueError(
                f"{what}: the fractions of the grain sizes must be positive and sum to 1, got "
                f"{fractions.tolist()}"
            )
        phi = self.solid_fraction
        if not phi_ok(phi):
            raise ValueError(
                f"{what}: solid_fraction must be in (0, {RANDOM_CLOSE_PACKING}] (the densest "
                f"packing of spheres), got {phi!r}"
            )
        if not (math.isfinite(self.grain_density) and self.grain_density > 0.0):
            raise ValueError(f"{what}: grain_density must be positive, got {self.grain_density!r}")
        if int(self.margin_cells) != self.margin_cells or self.margin_cells < 1:
            raise ValueError(
                f"{what}: margin_cells must be an integer >= 1, got {self.margin_cells!r}"
            )
        if not (math.isfinite(self.carve_margin) and self.carve_margin >= 0.0):
            raise ValueError(f"{what}: carve_margin must be >= 0 m, got {self.carve_margin!r}")
        for k, s in enumerate(self.structures):
            if not isinstance(s, (Box, Cylinder, Plane)):
                raise TypeError(
                    f"{what}: structure {k} must be a runout.dem Box, Cylinder or Plane, got "
                    f"{type(s).__name__}"
                )

    # -- grains ------------------------------------------------------------------------
    def grain_sizes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Diameters (m) and the solid-volume fraction of each."""
        d = self.grain_diameter
        if np.ndim(d) == 0:
            return np.array([float(d)]), np.array([1.0])
        table = np.asarray(d, dtype=float)
        if table.ndim != 2 or table.shape[1] != 2:
            raise ValueError(
                "grain_diameter must be a diameter or a sequence of (diameter, fraction) pairs"
            )
        return table[:, 0].copy(), table[:, 1].copy()

    def bulk_density(self, fluid_density: float = 0.0) -> float:
        """``φ ρ_grain + (1 − φ) ρ_fluid`` (kg/m³)."""
        phi = self.solid_fraction
        return phi * self.grain_density + (1.0 - phi) * fluid_density

    # -- placing on a grid -----------------------------------------------------------
    def place(self, grid) -> ZoneCells:
        """Check the zone against ``grid`` and find its nodes, margin and window.

        Raises
        ------
        ValueError
            If the zone holds no core node, its grains are larger than a cell, or a
            structure lies outside it.
        """
        what = f"zone {self.name!r}" if self.name else "zone"
        n = grid.number_of_nodes
        core = np.asarray(grid.status_at_node) == grid.BC_NODE_IS_CORE
        if self.polygon is not None:
            from runout.scene.release import nodes_in_polygon

            inside = nodes_in_polygon(grid, self.polygon) & core
            if not inside.any():
                p = np.asarray(self.polygon, dtype=float)
                raise ValueError(
                    f"{what}: the polygon (x {p[:, 0].min():g} … {p[:, 0].max():g}, y "
                    f"{p[:, 1].min():g} … {p[:, 1].max():g}) holds no core node of the grid "
                    f"(x {grid.x_of_node.min():g} … {grid.x_of_node.max():g}, y "
                    f"{grid.y_of_node.min():g} … {grid.y_of_node.max():g})"
                )
        else:
            ids = np.asarray(self.nodes)
            if ids.ndim != 1 or ids.size == 0 or not np.issubdtype(ids.dtype, np.integer):
                raise ValueError(f"{what}: nodes must be a non-empty 1-D sequence of node ids")
            if np.any((ids < 0) | (ids >= n)):
                raise ValueError(f"{what}: node ids must be in [0, {n})")
            if not np.all(core[ids]):
                bad = ids[~core[ids]]
                raise ValueError(f"{what}: nodes must be core nodes; {bad[:5].tolist()} are not")
            inside = np.zeros(n, dtype=bool)
            inside[ids] = True
        sizes, _ = self.grain_sizes()
        cell = min(float(grid.dx), float(grid.dy))
        if sizes.max() > cell:
            raise ValueError(
                f"{what}: grains of diameter {sizes.max():g} m are larger than a cell "
                f"({cell:g} m): a zone needs several grains per cell"
            )
        nr, nc = grid.shape
        m = int(self.margin_cells)
        square = np.ones((2 * m + 1, 2 * m + 1), dtype=bool)  # Chebyshev distance ≤ m
        grown = ndimage.binary_dilation(inside.reshape(nr, nc), structure=square).ravel()
        margin = np.flatnonzero(grown & ~inside & core)
        nodes = np.flatnonzero(inside)
        window = np.flatnonzero(grown)
        x, y = np.asarray(grid.x_of_node), np.asarray(grid.y_of_node)
        bounds = (
            float(x[window].min()),
            float(y[window].min()),
            float(x[window].max()),
            float(y[window].max()),
        )
        hx, hy = 0.5 * grid.dx, 0.5 * grid.dy
        zx0, zx1 = x[nodes].min() - hx, x[nodes].max() + hx
        zy0, zy1 = y[nodes].min() - hy, y[nodes].max() + hy
        for k, s in enumerate(self.structures):
            cx, cy = _structure_xy(s)
            if not (zx0 <= cx <= zx1 and zy0 <= cy <= zy1):
                raise ValueError(
                    f"{what}: structure {k} ({type(s).__name__} at x = {cx:g}, y = {cy:g}) lies "
                    f"outside the zone (x {zx0:g} … {zx1:g}, y {zy0:g} … {zy1:g})"
                )
        return ZoneCells(nodes=nodes, inside=inside, margin=margin, bounds=bounds)


def _structure_xy(s: Wall) -> tuple[float, float]:
    """The map position of a structure (its centre or point)."""
    at = s.point if isinstance(s, Plane) else s.center
    a = np.asarray(at, dtype=float).ravel()
    if a.size != 3:
        raise ValueError(f"structures of a zone are 3-D walls; got a position of {a.size} numbers")
    return float(a[0]), float(a[1])


def footprint(s: Wall) -> tuple[float, float, float, float] | None:
    """``(cx, cy, hx, hy)`` of a structure's map footprint (axis-aligned), None for a plane."""
    if isinstance(s, Box):
        c = np.asarray(s.center, dtype=float)
        he = np.asarray(s.half_extents, dtype=float)
        if s.axes is not None:  # a rotated box: the bounding square of its footprint
            axes = np.asarray(s.axes, dtype=float)
            ext = np.abs(axes[:, :2]).T @ he
            return float(c[0]), float(c[1]), float(ext[0]), float(ext[1])
        return float(c[0]), float(c[1]), float(he[0]), float(he[1])
    if isinstance(s, Cylinder):
        c = np.asarray(s.center, dtype=float)
        return float(c[0]), float(c[1]), float(s.radius), float(s.radius)
    return None


def carved_elevation(grid, structures: Sequence[Wall], margin: float) -> NDArray[np.float64]:
    """The grid's elevation with the structures' footprints carved out (see :class:`Zone`).

    Under a footprint widened by ``margin``, each node's elevation becomes the linear
    interpolation between the first nodes beyond the footprint across its shorter side.
    """
    nr, nc = grid.shape
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=float).reshape(nr, nc).copy()
    xs = np.asarray(grid.x_of_node, dtype=float).reshape(nr, nc)[0]
    ys = np.asarray(grid.y_of_node, dtype=float).reshape(nr, nc)[:, 0]
    for s in structures:
        fp = footprint(s)
        if fp is None:
            continue
        cx, cy, hx, hy = fp
        hx, hy = hx + margin, hy + margin
        ci = np.flatnonzero(np.abs(xs - cx) <= hx)
        ri = np.flatnonzero(np.abs(ys - cy) <= hy)
        if ci.size == 0 or ri.size == 0:
            continue
        if hx <= hy:  # across x
            a, b = max(ci[0] - 1, 0), min(ci[-1] + 1, nc - 1)
            w = (xs[ci] - xs[a]) / max(xs[b] - xs[a], 1e-12)
            for r in ri:
                z[r, ci] = z[r, a] + w * (z[r, b] - z[r, a])
        else:  # across y
            a, b = max(ri[0] - 1, 0), min(ri[-1] + 1, nr - 1)
            w = (ys[ri] - ys[a]) / max(ys[b] - ys[a], 1e-12)
            for c in ci:
                z[ri, c] = z[a, c] + w * (z[b, c] - z[a, c])
    return z.ravel()
