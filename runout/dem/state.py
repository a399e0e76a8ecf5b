"""Per-particle state of a :class:`~runout.dem.Simulation`, kept in one container.

Every array with one row per particle lives in a :class:`ParticleState` and is listed once,
in :data:`FIELDS`: particles are appended, taken (removed) and permuted (renumbered in cell
order by the engine's spatial sort) there and nowhere else. Rows are in the engine's
internal order; ``order[i]`` is the particle id of internal row ``i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runout.dem._layout import NPE, NWA
from runout.dem.walls import MAX_WALL_CONTACTS

__all__ = ["FIELDS", "KERNEL_FIELDS", "Field", "ParticleState"]

SLOTS = -1  # placeholder in a field's trailing shape: the number of wall-history slots


@dataclass(frozen=True)
class Field:
    """One per-particle array: its name, dtype and the shape of one row.

    ``kernel`` marks the fields passed to :func:`runout.dem.engine.advance` in its ``state``
    tuple, in the order of :data:`FIELDS`. ``renumbered=False`` marks
    per-step outputs and scratch that the engine overwrites before it reads them again
    after a renumbering (which happens at the start of a step, inside a kernel call that
    goes on to that step's end): :meth:`ParticleState.permute` skips them.
    """

    name: str
    dtype: type
    shape: tuple[int, ...] = ()
    kernel: bool = False
    renumbered: bool = True


FIELDS: tuple[Field, ...] = (
    # the state the integrator reads and writes (the state tuple of engine.advance)
    Field("x", np.float64, (3,), kernel=True),  # centre (wrapped on periodic axes)
    Field("v", np.float64, (3,), kernel=True),  # velocity at the last half step
    Field("w", np.float64, (3,), kernel=True),  # angular velocity at the last half step
    Field("rad", np.float64, (), kernel=True),
    Field("mass", np.float64, (), kernel=True),
    Field("inertia", np.float64, (), kernel=True),
    Field("vol", np.float64, (), kernel=True),
    Field("density", np.float64, (), kernel=True),
    Field("fixed", np.bool_, (), kernel=True),
    Field("mat", np.int64, (), kernel=True),  # material index
    Field("image", np.int64, (3,), kernel=True),  # periodic crossings
    # position at the last neighbour-list build (set by the build that follows a renumbering)
    Field("xb", np.float64, (3,), kernel=True, renumbered=False),
    Field("ufl", np.float64, (3,), kernel=True),  # fluid velocity at the particle
    Field("fext", np.float64, (3,), kernel=True),  # external force (N)
    # energy shares at the last step of a kernel call (PE_*)
    Field("pe", np.float64, (NPE,), kernel=True, renumbered=False),
    Field("order", np.int64, (), kernel=True),  # particle id
    # wall-contact histories (tangential spring, rolling angle, normal) per slot
    Field("wht", np.float64, (SLOTS, 3)),
    Field("whr", np.float64, (SLOTS, 3)),
    Field("whn", np.float64, (SLOTS, 3)),
    # their energy audit (overlap, normal force, work, reference energy, steps: PS_*)
    Field("wha", np.float64, (SLOTS, NWA)),
    # wall contacts of one step
    Field("scratch", np.float64, (MAX_WALL_CONTACTS, 4), renumbered=False),
    # outputs of the last step
    Field("wcount", np.int64, (), renumbered=False),  # number of wall contacts
    Field("wfn", np.float64, (), renumbered=False),  # their Σ|F_n|
    Field("bad", np.int64, (), renumbered=False),  # blow-up code
    # added since the last step while the energy ledger runs: its entry is still to be booked
    Field("fresh", np.bool_, ()),
)
KERNEL_FIELDS: tuple[str, ...] = tuple(f.name for f in FIELDS if f.kernel)
_RENUMBERED = tuple(f for f in FIELDS if f.renumbered)


class ParticleState:
    """All per-particle arrays (rows in the engine's internal order).

    Parameters
    ----------
    n_slots : int
        Wall-contact history slots per particle (the sum over the walls).

    Notes
    -----
    The arrays are attributes named as in :data:`FIELDS` (``state.x``, ``state.order``,
    ...): views of the first :attr:`n` rows of buffers with room to grow, so that
    :meth:`append` costs O(new rows) (amortised) rather than a copy of everything.
    :meth:`append`, :meth:`take`, :meth:`permute` and :meth:`set_slots` may replace the
    buffers: a caller must not keep a view across these calls.
    """

    GROWTH = 1.5  # capacity factor when a buffer is full

    def __init__(self, n_slots: int = 0):
        self.n_slots = int(n_slots)
        self._n = 0
        self._cap = 0
        self._buf = {f.name: np.zeros((0, *self._shape(f)), dtype=f.dtype) for f in FIELDS}

    def __getattr__(self, name):
        buf = self.__dict__.get("_buf")
        if buf is not None and name in buf:
            return buf[name][: self._n]
        raise AttributeError(name)

    def _shape(self, f: Field) -> tuple[int, ...]:
        return tuple(self.n_slots if s == SLOTS else s for s in f.shape)

    @property
    def n(self) -> int:
        """Number of particles."""
        return self._n

    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """The ``state`` tuple of :func:`runout.dem.engine.advance`: the kernel fields."""
        return tuple(self._buf[name][: self._n] for name in KERNEL_FIELDS)

    def _reserve(self, cap: int) -> None:
        """Buffers of ``cap`` rows holding the current ones (new rows zero)."""
        for f in FIELDS:
            new = np.empty((cap, *self._shape(f)), dtype=f.dtype)  # rows past n: see append
            new[: self._n] = self._buf[f.name][: self._n]
            self._buf[f.name] = new
        self._cap = cap

    def append(self, n_new: int, **values) -> None:
        """Append ``n_new`` particles; fields not given are zero (False for flags).

        Raises
        ------
        ValueError
            On an unknown field or a value of the wrong shape.
        """
        names = {f.name for f in FIELDS}
        unknown = set(values) - names
        if unknown:
            raise ValueError(f"unknown particle fields {sorted(unknown)}")
        n0 = self._n
        if n0 + n_new > self._cap:
            self._reserve(max(n0 + n_new, int(self.GROWTH * self._cap)))
        for f in FIELDS:
            rows = self._buf[f.name][n0 : n0 + n_new]
            if f.name in values:
                rows[...] = np.broadcast_to(
                    np.asarray(values[f.name], dtype=f.dtype), (n_new, *self._shape(f))
                )
            else:
                rows[...] = 0
        self._n = n0 + n_new

    def take(self, rows: np.ndarray, fields=FIELDS) -> None:
        """Keep the rows ``rows`` (in that order) of every array (the capacity stays)."""
        rows = np.asarray(rows, dtype=np.int64)
        m = rows.size
        for f in fields:
            buf = self._buf[f.name]
            new = np.empty_like(buf)  # rows past m are written when appended
            np.take(buf[: self._n], rows, axis=0, out=new[:m])
            self._buf[f.name] = new
        self._n = m

    def permute(self, perm: np.ndarray) -> None:
        """Renumber: new row ``q`` is old row ``perm[q]`` (``perm`` a permutation)."""
        perm = np.asarray(perm, dtype=np.int64)
        if perm.shape != (self.n,):
            raise ValueError(f"a permutation of {self.n} rows is needed, got {perm.shape}")
        self.take(perm, _RENUMBERED)

    def set_slots(self, n_slots: int) -> None:
        """Widen the wall-history fields to ``n_slots`` slots (new slots empty)."""
        if n_slots < self.n_slots:
            raise ValueError("wall-history slots can only be added")
        old_slots = self.n_slots
        self.n_slots = int(n_slots)
        for f in FIELDS:
            if SLOTS not in f.shape:
                continue
            old = self._buf[f.name]
            new = np.zeros((self._cap, *self._shape(f)), dtype=f.dtype)
            new[:, :old_slots] = old
            self._buf[f.name] = new

    def copy(self) -> ParticleState:
        """A deep copy (of the first :attr:`n` rows)."""
        out = ParticleState(self.n_slots)
        out._reserve(self._n)
        for f in FIELDS:
            out._buf[f.name][:] = self._buf[f.name][: self._n]
        out._n = self._n
        return out
