"""The continuum's thrust on a zone's pile, applied to the grains at the inlet.

The continuum sees a zone's grains as terrain: its bed in the zone is raised by the
pile's thickness (:meth:`ZoneRun.raise_bed`), so material standing or flowing against
the pile meets a step in its bed. The solver's bed-step source (hydrostatic
reconstruction) gives a continuum cell of pressure depth ``W = h cosθ`` and surface
``η = z + W`` beside a step whose top is ``z_s = max(z, z_pile)`` the reaction

    F = ρ g (W² − W_f²) / 2  per unit length of the face,  W_f = max(η − z_s, 0),

the hydrostatic pressure integrated over the part of the step below its surface (the
part above the step, ``W_f``, flows on and is captured). The pile must feel the opposite
force, or a continuum deposit standing against it (the reflected bore of a stream
stopped by a wall, once it has left the zone) pushes on nothing: without it a slower
stream's deposit against a DEM wall passed 0.74 of the momentum balance's force to the
wall. This module computes ``F`` at every face between a wet core cell outside the zone
and a zone cell, along the face's normal into the zone, and spreads each zone cell's
sum over its grains that lie below the continuum's surface there, in proportion to
their mass (as the basal drag spreads the basal stress: :mod:`._drag`). It is set as
the grains' external force over the DEM's run to the continuum's time (held constant:
the continuum's state does not change within it) and so enters the DEM's
``external_work``. A zone cell with no grain below that surface (its pile is pending
material only) passes nothing; the force dropped is reported
(:attr:`InletThrust.dropped`).

The earth-pressure coefficient is the continuum's, 1 (hydrostatic), as in the
momentum balance of :func:`runout.coupling.analytic.reflected_jump` with ``K = 1``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from runout.constants import GRAVITY
from runout.depthavg._layout import PAD

__all__ = ["InletThrust"]


class InletThrust:
    """Thrust of the continuum on the grains at a zone's boundary.

    Parameters
    ----------
    nodes : ndarray of int
        The zone's nodes.
    index : ndarray of int
        Zone cell of every grid node (-1 outside the zone).
    grid : landlab.RasterModelGrid
        The continuum's grid.
    bulk_density : float
        The continuum's (and the grains' bulk) density (kg/m³).
    """

    def __init__(self, nodes: NDArray, index: NDArray, grid, bulk_density: float):
        nr, nc = grid.shape
        status = np.asarray(grid.status_at_node)
        core = status == grid.BC_NODE_IS_CORE
        outside, cell, normal, length = [], [], [], []
        r, c = nodes // nc, nodes % nc
        # the neighbour's row and column offsets, the normal into the zone, the face length
        sides = (
            (0, -1, (1.0, 0.0), grid.dy),
            (0, 1, (-1.0, 0.0), grid.dy),
            (-1, 0, (0.0, 1.0), grid.dx),
            (1, 0, (0.0, -1.0), grid.dx),
        )
        for dr, dc, n, w in sides:
            rr, cc = r + dr, c + dc
            on = (rr >= 0) & (rr < nr) & (cc >= 0) & (cc < nc)
            nb = np.where(on, rr * nc + cc, 0)
            face = on & core[nb] & (index[nb] < 0)
            outside.append(nb[face])
            cell.append(np.flatnonzero(face))
            normal.append(np.tile(n, (int(face.sum()), 1)))
            length.append(np.full(int(face.sum()), float(w)))
        self.outside = np.concatenate(outside).astype(np.int64)
        self.cell = np.concatenate(cell).astype(np.int64)
        self.normal = np.concatenate(normal)  # (0, 2) for a zone with no such face
        self.length = np.concatenate(length)
        self.k = nodes.size
        self.rows_out = self.outside // nc + PAD
        self.cols_out = self.outside % nc + PAD
        self.rows_in = nodes[self.cell] // nc + PAD
        self.cols_in = nodes[self.cell] % nc + PAD
        self.index = index
        self.grid = grid
        self.rho = float(bulk_density)
        self.dropped = 0.0  # N: the largest thrust no grain could take (see the module)
        self.applied = 0.0  # N: the magnitude of the last thrust set

    def face_forces(self, flow) -> tuple[NDArray, NDArray]:
        """Thrust (N, map x and y) of each face and the continuum surface beside it."""
        V = flow._state[0]
        geo = flow._geometry
        v = V[self.rows_out, self.cols_out]
        W = geo.c2[self.rows_out, self.cols_out] * v
        z_out = geo.z[self.rows_out, self.cols_out]
        eta = z_out + W
        step = np.maximum(z_out, geo.z[self.rows_in, self.cols_in])
        wf = np.maximum(eta - step, 0.0)
        p = 0.5 * GRAVITY * self.rho * np.maximum(W * W - wf * wf, 0.0) * self.length
        p = np.where(v > 0.0, p, 0.0)
        return p[:, None] * self.normal, np.where(v > 0.0, eta, -np.inf)

    def grain_forces(self, flow, sim) -> NDArray:
        """External forces (N, 3) on ``sim``'s grains, row-aligned with its particle ids."""
        n = sim.positions.shape[0]
        force = np.zeros((n, 3))
        self.applied = 0.0
        if n == 0 or self.outside.size == 0:
            return force
        f_face, eta_face = self.face_forces(flow)
        if not np.any(f_face):
            return force
        f_cell = np.zeros((self.k, 2))
        np.add.at(f_cell, self.cell, f_face)
        top = np.full(self.k, -np.inf)
        np.maximum.at(top, self.cell, eta_face)
        pos, rad, mass = sim.positions, sim.radii, sim.masses
        col = self.index[self.grid.find_nearest_node((pos[:, 0], pos[:, 1]), mode="clip")]
        inside = col >= 0
        at = np.where(inside, col, 0)
        low = pos[:, 2] - rad
        takes = inside & (low < top[at]) & np.any(f_cell[at] != 0.0, axis=1)
        w = np.where(takes, mass, 0.0)
        total = np.bincount(at, weights=w, minlength=self.k)
        share = np.divide(w, total[at], out=np.zeros(n), where=total[at] > 0.0)
        force[:, :2] = share[:, None] * f_cell[at]
        lost = (total <= 0.0) & np.any(f_cell != 0.0, axis=1)
        self.dropped = max(self.dropped, float(np.hypot(*f_cell[lost].sum(axis=0))))
        self.applied = float(np.hypot(*force[:, :2].sum(axis=0)))
        return force
