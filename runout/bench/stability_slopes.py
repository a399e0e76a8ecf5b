"""Stability map of the depth-averaged solver over (bed slope, rheology).

A release of ``RELEASE_THICKNESS`` = 2 m (bed-normal) and ``RELEASE_LENGTH`` = 20 m
(along the bed), 5 m below the closed upper end of a one-cell-wide strip (a landlab
raster of three rows, the outer two closed), runs down an inclined plane at 10° … 80°
or a bed with slope breaks, out through the open lower end. Every rheology the solver
offers is run with the solver's defaults (CFL number, order, wet and arrival
thresholds, stop at rest) to ``T_END`` = 30 s or until everything is at rest.

Parameters of the rheologies (typical of debris flows, bulk density 2000 kg/m³):
Coulomb δ = 25°; Voellmy μ = 0.15, ξ = 500 m/s²; Bagnold α = 20 Pa·s² (grains of a few
centimetres at a solid concentration near 0.55); Johnson τ_y = 1 kPa, α = 20 Pa·s²;
Newtonian μ = 500 Pa·s; Bingham τ_y = 1 kPa, μ_B = 100 Pa·s; Chen c = 500 Pa, φ = 20°,
μ₁ = 50, μ₂ = 10 Pa·s^η, η = 1.5; quadratic (O'Brien & Julien) τ_y = 500 Pa,
μ = 50 Pa·s, ζ = 10 Pa·s²; and the frictionless limit.

A run is *detected-unstable* if it raised :class:`runout.depthavg.InstabilityError` (the
solver raises it for non-finite thickness or momentum, or when the mechanical energy
exceeds what the release can supply). It is *silently-wrong* if it finished but broke
one of these checks:

mass
    ``|in domain + outflow − released| ≤ 1e-9`` of the released volume (the solver's
    ledger :meth:`~runout.depthavg.DepthAveragedFlow.mass_balance`, as in the other
    bench cases).
positivity, finiteness
    no negative thickness; thickness and velocities finite.
free fall
    no cell's peak speed above ``1.05 √(2 g (z_r + 2 h₀ cos θ_r − z_low))``: free fall
    from twice the release's height above its highest bed point ``z_r`` (slope ``θ_r``;
    the upper face of its highest cell) to the cell's lower face ``z_low`` (a cell's
    material may lie anywhere in it), ``c₀ = √(g h₀ cos θ_r)``. Free fall from the
    release's top, ``z_r + h₀ cos θ_r`` (the ``free_fall_bound`` column), is no bound of
    the shallow-water equations: pressure gives a dam break's edges ``(2 c₀)²`` more,
    and on a frictionless plane both edges keep ``u² = 4 g h₀ cos θ + 2 g Δz`` (Δz below
    the edge's start), exactly the bound here for the rear edge; a rheology's resistance
    only lowers it.
reach
    no cell whose lower face lies at or above ``z_r + 2 h₀ cos θ_r`` (to 1 µm; where the
    bound above is 0: the highest point a frictionless release's rear edge climbs to)
    ever holds the arrival threshold's thickness (1 cm) — the cells the peak maps cover.
plane bound (planes only)
    the largest speed on the bed at time t (sampled every 0.1 s where the thickness is
    at least the arrival threshold) is at most ``1.05 (g sin θ t + 2 √(g h₀ cos θ))``:
    along a characteristic ``d(u + 2c)/dt = g sin θ − (resistance) ≤ g sin θ``,
    starting from ``2 c₀``, the bound of a frictionless layer on the plane.
at rest (yield criteria)
    where the rheology's stopping depth on every slope of the bed exceeds the release
    thickness (Coulomb δ > θ, Chen with tan θ < sin φ), no uniform layer can flow: the
    release must come to rest (the run ends at rest before ``T_END`` and its largest
    speed is then below the solver's rest speed).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from runout.constants import GRAVITY

__all__ = [
    "BEDS",
    "RHEOLOGIES",
    "SlopeBed",
    "slope_rheologies",
    "slope_stability_map",
]

RELEASE_THICKNESS, RELEASE_LENGTH, RELEASE_GAP = 2.0, 20.0, 5.0
T_END = 30.0
SPEED_TOLERANCE = 0.05  # relative, of the free-fall and the plane bounds
SAMPLE_INTERVAL = 0.1  # s, of the plane bound


@dataclass(frozen=True)
class SlopeBed:
    """A bed of straight segments, from the top down.

    Attributes
    ----------
    name : str
        The label in the table (the angle of a plane, e.g. ``"45°"``, or a break's name).
    segments : tuple of (float, float)
        ``(angle in degrees, length along the bed in m)`` of each segment, downslope.
    spacing : float
        Cell length along the steepest segment (m); the map spacing is
        ``spacing · cos θ_max``.
    """

    name: str
    segments: tuple[tuple[float, float], ...]
    spacing: float = 1.0

    @property
    def is_plane(self) -> bool:
        """One segment only."""
        return len(self.segments) == 1

    @property
    def dx(self) -> float:
        """Map spacing (m)."""
        return self.spacing * math.cos(math.radians(max(a for a, _ in self.segments)))

    def elevation(self, x: np.ndarray) -> np.ndarray:
        """Bed elevation (m) at map positions ``x`` (m), 0 at the top, extended flat
        upslope of the top and along the last slope below the end."""
        x = np.asarray(x, dtype=float)
        z = np.zeros_like(x)
        x0 = 0.0
        for k, (angle, length) in enumerate(self.segments):
            t = math.tan(math.radians(angle))
            run = length * math.cos(math.radians(angle))
            last = k == len(self.segments) - 1
            span = np.clip(x - x0, 0.0, None if last else run)
            z -= t * span
            x0 += run
        return z

    def slope(self, x: np.ndarray) -> np.ndarray:
        """Slope angle (degrees) of the segment at map positions ``x``."""
        x = np.asarray(x, dtype=float)
        out = np.full_like(x, self.segments[0][0])
        x0 = 0.0
        for angle, length in self.segments:
            out = np.where(x >= x0, angle, out)
            x0 += length * math.cos(math.radians(angle))
        return out

    @property
    def map_length(self) -> float:
        """Horizontal extent (m)."""
        return sum(length * math.cos(math.radians(a)) for a, length in self.segments)


def _plane(angle: float) -> SlopeBed:
    return SlopeBed(f"{angle:g}°", ((angle, 150.0),))


#: the beds of the full map: planes, then slope breaks
BEDS: tuple[SlopeBed, ...] = (
    *(_plane(a) for a in (10.0, 30.0, 45.0, 60.0, 70.0, 80.0)),
    SlopeBed("30°→75°→10°", ((30.0, 50.0), (75.0, 40.0), (10.0, 100.0)), spacing=2.0),
    SlopeBed("60°→flat", ((60.0, 60.0), (0.0, 100.0))),
)
_QUICK_BEDS = ("10°", "45°", "80°", "30°→75°→10°", "60°→flat")


def slope_rheologies() -> dict[str, Any]:
    """The rheologies of the map, by class name, with the parameters of the docstring."""
    from runout.rheology import (
        Bagnold,
        Bingham,
        Chen,
        Coulomb,
        Frictionless,
        Johnson,
        Newtonian,
        Quadratic,
        Voellmy,
    )

    return {
        "Frictionless": Frictionless(),
        "Coulomb": Coulomb(friction_angle=25.0),
        "Voellmy": Voellmy(friction_coefficient=0.15, turbulence_coefficient=500.0),
        "Bagnold": Bagnold(coefficient=20.0),
        "Johnson": Johnson(yield_stress=1000.0, coefficient=20.0),
        "Newtonian": Newtonian(viscosity=500.0),
        "Bingham": Bingham(yield_stress=1000.0, viscosity=100.0),
        "Chen": Chen(
            cohesion=500.0,
            friction_angle=20.0,
            consistency=50.0,
            normal_consistency=10.0,
            exponent=1.5,
        ),
        "Quadratic": Quadratic(yield_stress=500.0, viscosity=50.0, dispersive_coefficient=10.0),
    }


#: rheology names, in the order of the map's rows
RHEOLOGIES = ("Frictionless", "Coulomb", "Voellmy", "Bagnold", "Johnson", "Newtonian",
              "Bingham", "Chen", "Quadratic")  # fmt: skip


def _strip(bed: SlopeBed):
    """The landlab raster of ``bed``: three rows, closed sides and top, open lower end."""
    from landlab import RasterModelGrid

    dx = bed.dx
    n = math.ceil(bed.map_length / dx)
    grid = RasterModelGrid((3, n + 2), xy_spacing=dx, xy_of_lower_left=(-0.5 * dx, 0.0))
    grid.add_field("topographic__elevation", bed.elevation(grid.x_of_node), at="node")
    h = grid.add_zeros("flow__thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    # the release, by the along-bed distance on its (first) segment
    cos0 = math.cos(math.radians(bed.segments[0][0]))
    s = grid.x_of_node / cos0
    core = grid.status_at_node == grid.BC_NODE_IS_CORE
    inside = core & (s > RELEASE_GAP) & (s < RELEASE_GAP + RELEASE_LENGTH)
    h[inside] = RELEASE_THICKNESS
    return grid, inside


def classify_slope_run(name: str, rheology, bed: SlopeBed) -> dict[str, Any]:
    """Run one (rheology, bed) pair with the solver's defaults and class it.

    Parameters
    ----------
    name : str
        The rheology's label.
    rheology : runout.rheology.Rheology
        The basal resistance.
    bed : SlopeBed
        The bed.

    Returns
    -------
    dict
        ``rheology, bed, status, note, peak_speed`` (m/s, the largest ``flow__speed_max``),
        ``free_fall_bound`` (m/s, free fall from the release's top at the cell where the
        peak speed exceeds it most, among the cells below that top), ``free_fall_ratio``
        (that largest ratio: informative, not a check),
        ``speed_ratio`` (the largest peak speed over the checked bound, tolerances
        included: above 1 is a violation), ``rise_above_reach`` (m, how far above the
        reachable height material of the arrival thickness got; 0 if not),
        ``plane_ratio`` (the largest sampled speed over the plane bound; NaN on a break),
        ``mass_error`` (relative), ``time_reached`` (s), ``steps``, ``wall_time`` (s).
    """
    from runout.bench.cases import _flow_checks
    from runout.depthavg import DepthAveragedFlow, InstabilityError

    grid, inside = _strip(bed)
    z = grid.at_node["topographic__elevation"]
    # the release's highest bed point: the upper face of its highest cell
    rear = int(np.argmax(np.where(inside, z, -np.inf)))
    z_r = float(bed.elevation(np.array([grid.x_of_node[rear] - 0.5 * grid.dx]))[0])
    cos_r = math.cos(math.radians(float(bed.slope(grid.x_of_node[rear]))))
    c0 = math.sqrt(GRAVITY * RELEASE_THICKNESS * cos_r)
    z_top = z_r + RELEASE_THICKNESS * cos_r  # the release's top (free fall: informative)
    z_head = z_r + 2.0 * RELEASE_THICKNESS * cos_r  # with the dam break's (2 c0)²
    row: dict[str, Any] = {"method": "depthavg", "rheology": name, "bed": bed.name,
                           "plane": bed.is_plane, "peak_speed": math.nan,
                           "free_fall_bound": math.nan, "free_fall_ratio": math.nan,
                           "speed_ratio": math.nan, "rise_above_reach": math.nan,
                           "plane_ratio": math.nan, "mass_error": math.nan,
                           "time_reached": math.nan, "steps": 0}  # fmt: skip
    start = time.perf_counter()
    flow = DepthAveragedFlow(grid, rheology)
    v0 = flow.total_volume()
    samples: list[tuple[float, float]] = []
    arrival = flow.arrival_threshold

    def sample(f) -> None:
        wet = grid.at_node["flow__thickness"] >= arrival
        speed = grid.at_node["flow__speed"][wet]
        samples.append((f.time, float(speed.max()) if speed.size else 0.0))

    try:
        flow.run_until(T_END, output_interval=SAMPLE_INTERVAL, callback=sample)
    except InstabilityError as exc:
        row["wall_time"] = time.perf_counter() - start
        row["time_reached"] = exc.time
        row["steps"] = exc.step
        return row | {"status": "detected-unstable", "note": str(exc).split(". ")[0]}
    row["wall_time"] = time.perf_counter() - start
    row["time_reached"], row["steps"] = flow.time, flow.steps
    state = {"flow": flow, "grid": grid}
    bad = _flow_checks(state, v0)
    row["mass_error"] = abs(flow.mass_balance()["imbalance"]) / v0
    fields = ("flow__thickness", "flow__velocity_x", "flow__velocity_y", "flow__speed_max")
    if not all(np.all(np.isfinite(grid.at_node[f][grid.core_nodes])) for f in fields):
        bad.append("non-finite thickness or velocity")
    # free fall from twice the release's height (the shallow-water bound, see above)
    peak = grid.at_node["flow__speed_max"]
    core = grid.core_nodes
    # a cell's material may lie anywhere in it: the bound at its lower (downslope) face
    z_low = bed.elevation(grid.x_of_node[core] + 0.5 * grid.dx)
    bound = np.sqrt(2.0 * GRAVITY * np.clip(z_head - z_low, 0.0, None))
    allowed = (1.0 + SPEED_TOLERANCE) * bound
    reached = grid.at_node["flow__thickness_max"][core] >= arrival
    # at or above the reachable height (to 1 µm: a cell face can sit on it exactly)
    above = reached & (z_low > z_head - 1e-6)
    below = ~above & (allowed > 0.0)
    ratio = np.divide(peak[core], allowed, out=np.zeros_like(bound), where=below)
    k = int(np.argmax(ratio))
    free_fall = np.sqrt(2.0 * GRAVITY * np.clip(z_top - z_low, 0.0, None))
    ff_ratio = np.divide(peak[core], free_fall, out=np.zeros_like(bound), where=free_fall > 0.0)
    row.update(peak_speed=float(peak[core].max()), speed_ratio=float(ratio[k]),
               free_fall_bound=float(free_fall[int(np.argmax(ff_ratio))]),
               free_fall_ratio=float(ff_ratio.max()))  # fmt: skip
    if not ratio[k] <= 1.0:
        bad.append(
            f"peak speed {peak[core][k]:.3g} m/s at x = {grid.x_of_node[core][k]:.4g} m is "
            f"{ratio[k]:.3g} × the bound {allowed[k]:.3g} m/s (1.05 × free fall from "
            f"z_r + 2 h0 cos θ)"
        )
    rise = float(max(np.max(z_low[above] - z_head), 0.0)) if above.any() else 0.0
    row["rise_above_reach"] = rise
    if above.any():
        j = int(np.argmax(np.where(above, z_low, -np.inf)))
        bad.append(
            f"{grid.at_node['flow__thickness_max'][core][j]:.3g} m of material at "
            f"x = {grid.x_of_node[core][j]:.4g} m, its lower face {rise:.3g} m above the "
            f"highest point the release can reach (z_r + 2 h0 cos θ)"
        )
    if bed.is_plane:
        theta = math.radians(bed.segments[0][0])
        t, u = np.array(samples).T
        plane = GRAVITY * math.sin(theta) * t + 2.0 * c0
        j = int(np.argmax(u / plane))
        row["plane_ratio"] = float(u[j] / plane[j])
        if not row["plane_ratio"] <= 1.0 + SPEED_TOLERANCE:
            bad.append(
                f"speed {u[j]:.3g} m/s at t = {t[j]:.3g} s is {row['plane_ratio']:.3g} × the "
                f"plane's bound g sinθ t + 2c₀ = {plane[j]:.3g} m/s"
            )
    stops = all(
        float(rheology.stopping_depth(angle)) > RELEASE_THICKNESS for angle, _ in bed.segments
    )
    if stops:
        moving = float(np.max(grid.at_node["flow__speed"][core]))
        if not (flow.time < T_END and moving <= flow.rest_speed):
            bad.append(
                f"the yield criterion holds on the whole bed but the release still moves "
                f"at {moving:.3g} m/s at t = {flow.time:.3g} s"
            )
    status = "silently-wrong" if bad else "stable"
    return row | {"status": status, "note": "; ".join(bad)}


def slope_stability_map(
    rheologies: tuple[str, ...] | None = None,
    beds: tuple[str, ...] | None = None,
    quick: bool = True,
) -> list[dict[str, Any]]:
    """Classes of a release over (bed, rheology) with the solver's defaults.

    Parameters
    ----------
    rheologies : tuple of str, optional
        Names (keys of :func:`slope_rheologies`); default all of :data:`RHEOLOGIES`.
    beds : tuple of str, optional
        Names of :data:`BEDS`; default all (quick: 10°, 45°, 80° and both breaks).
    quick : bool
        The coarse bed set when ``beds`` is not given.

    Returns
    -------
    list of dict
        One row per run (see :func:`classify_slope_run`).
    """
    models = slope_rheologies()
    names = RHEOLOGIES if rheologies is None else rheologies
    if beds is None:
        beds = _QUICK_BEDS if quick else tuple(b.name for b in BEDS)
    by_name = {b.name: b for b in BEDS}
    return [classify_slope_run(r, models[r], by_name[b]) for r in names for b in beds]


def draw_slope_map(rows: list[dict[str, Any]], path) -> list:
    """A grid of markers (bed × rheology) coloured by class; PNG and SVG."""
    from runout.bench.chart import _figure, _save
    from runout.bench.stability import _COLOURS, _MARKERS

    beds = list(dict.fromkeys(r["bed"] for r in rows))
    rheos = list(dict.fromkeys(r["rheology"] for r in rows))
    fig, (ax,) = _figure(1, width=8.0, height=4.8)
    fig.subplots_adjust(left=0.13, right=0.8, bottom=0.22)
    for status in _COLOURS:
        sel = [r for r in rows if r["status"] == status]
        if sel:
            x = [beds.index(r["bed"]) for r in sel]
            y = [rheos.index(r["rheology"]) for r in sel]
            ax.scatter(x, y, s=90, marker=_MARKERS[status], c=_COLOURS[status], label=status)
    ax.set_xticks(range(len(beds)))
    ax.set_xticklabels(beds, rotation=30, ha="right", fontsize=7)
    ax.set_yticks(range(len(rheos)))
    ax.set_yticklabels(rheos, fontsize=7)
    ax.set_xlim(-0.6, len(beds) - 0.4)
    ax.set_ylim(-0.6, len(rheos) - 0.4)
    ax.set_xlabel("bed (plane angle, or slope breaks)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.grid(True, alpha=0.3)
    fig.suptitle("depth-averaged release, solver defaults: stability over (bed, rheology)")
    return _save(fig, path)
