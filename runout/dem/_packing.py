"""Materials and walls of :class:`~runout.dem.simulation.Simulation`, packed into the
arrays the kernels read (pair and wall contact parameters, wall types and data, history
slots, wall force buffers).
"""

from __future__ import annotations

import numpy as np

from runout.dem._critical import step_coefficient
from runout.dem.materials import (
    LAW_HERTZ,
    NPARAM,
    HertzMindlin,
    LinearSpringDashpot,
    Material,
    pair_parameters,
    wall_parameters,
)
from runout.dem.walls import NFPAR, NIPAR, Wall

__all__ = ["Packing"]


class Packing:
    """Materials and walls, packed for the kernels.

    A part of :class:`~runout.dem.simulation.Simulation` (a mixin).
    """

    def _material_index(self, m: Material) -> int:
        if not isinstance(m, LinearSpringDashpot | HertzMindlin):
            raise TypeError(f"material must be LinearSpringDashpot or HertzMindlin, got {m!r}")
        for k, old in enumerate(self._materials):
            if old == m:
                return k
        if self._materials and self._materials[0].law != m.law:
            raise ValueError(
                "all particle materials of a simulation must use the same contact law "
                f"({type(self._materials[0]).__name__} already in use, got {type(m).__name__})"
            )
        self._materials.append(m)
        self._pack_materials()
        return len(self._materials) - 1

    def _pack_materials(self):
        nm = max(len(self._materials), 1)
        pp = np.zeros((nm, nm, NPARAM))
        for a, ma in enumerate(self._materials):
            for b, mb in enumerate(self._materials):
                pp[a, b] = pair_parameters(ma, mb)
        self._pp = self._resolve_hertz(pp)
        self._pack_wall_params()

    def _pack_wall_params(self):
        nm = max(len(self._materials), 1)
        nw = len(self._walls)
        wpp = np.zeros((nm, nw, NPARAM))
        for a, ma in enumerate(self._materials):
            for w, mw in enumerate(self._wall_mats):
                wpp[a, w] = wall_parameters(mw, ma)
        if not self._materials:
            for w, mw in enumerate(self._wall_mats):
                wpp[0, w] = wall_parameters(mw, mw)
        self._wpp = self._resolve_hertz(wpp)

    def _resolve_hertz(self, table: np.ndarray) -> np.ndarray:
        """Slot 14 of the Hertz rows with the resolution limit of
        ``hertz_steps_per_contact`` (:func:`runout.dem._critical.step_coefficient`)."""
        flat = table.reshape(-1, NPARAM)
        for p in flat:
            if p[0] == LAW_HERTZ:
                p[14] = step_coefficient(False, p[1], p[2], p[3], self._hertz_steps)
        return table

    def _pack_walls(self):
        nw = len(self._walls)
        self._wtype = np.zeros(nw, dtype=np.int64)
        self._wip = np.zeros((nw, NIPAR), dtype=np.int64)
        self._wfp = np.zeros((nw, NFPAR))
        self._woff = np.zeros(nw, dtype=np.int64)
        self._wlen = np.zeros(nw, dtype=np.int64)
        self._wslot = np.zeros(nw, dtype=np.int64)
        self._wnslot = np.zeros(nw, dtype=np.int64)
        datas = []
        off = 0
        soff = 0
        for k, (wt, ip, fp, data, ns) in enumerate(self._wall_packs):
            self._wtype[k] = wt
            self._wip[k] = ip
            self._wfp[k] = fp
            self._woff[k] = off
            self._wlen[k] = data.size
            self._wslot[k] = soff
            self._wnslot[k] = ns
            datas.append(data)
            off += data.size
            soff += ns
        self._wdata = np.concatenate(datas) if datas else np.zeros(0)
        self._nslots = soff
        self._p.set_slots(soff)
        self._wimp = (
            np.zeros((nw, 3))
            if not hasattr(self, "_wimp")
            else np.vstack([self._wimp, np.zeros((nw - self._wimp.shape[0], 3))])
        )
        self._winst = np.zeros((nw, 3))
        # the largest |force| on every wall since wall_force_peaks() (column 0) and since the
        # last record (column 1) reset them
        old = getattr(self, "_wpeak", np.zeros((0, 2)))
        self._wpeak = np.vstack([old, np.zeros((nw - old.shape[0], 2))])
        self._wimp_last = self._wimp.copy()
        self._t_last_record = self.time if hasattr(self, "time") else 0.0

    def add_wall(self, wall: Wall, material: Material) -> int:
        """Add a wall or obstacle with its contact material; returns its index.

        The force the particles exert on each wall is recorded (see :meth:`results`).
        """
        if not isinstance(wall, Wall):
            raise TypeError(f"wall must be a runout.dem wall, got {wall!r}")
        if not isinstance(material, LinearSpringDashpot | HertzMindlin):
            raise TypeError(
                f"material must be LinearSpringDashpot or HertzMindlin, got {material!r}"
            )
        pack = wall.pack(self.dim)
        self._walls.append(wall)
        self._wall_mats.append(material)
        self._wall_packs.append(pack)
        self._pack_walls()
        self._pack_wall_params()
        self._e0 = None
        return len(self._walls) - 1
