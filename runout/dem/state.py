"""Per-particle state of a :class:`~runout.dem.Simulation`, kept in one container.

Every array with one row per particle lives in a :class:`ParticleState` and is listed once,
in :data:`FIELDS`: particles are appended, taken (removed) and permuted (renumbered in cell
order by the engine's spatial sort) there and nowhere else. Rows are in the engine's
internal order; ``order[i]`` is the particle id of internal row ``i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runout.dem.engine import NPE
from runout.dem.walls import MAX_WALL_CONTACTS

__all__ = ["FIELDS", "KERNEL_FIELDS", "Field", "ParticleState"]

SLOTS = -1  # placeholder in a field's trailing shape: the number of wall-history slots


@dataclass(frozen=True)
class Field:
    """One per-particle array: its name, dtype and the shape of one row.

    ``kernel`` marks the fields passed to :func:`runout.dem.engine.advance` as the leading
    positional arguments, in the order of :data:`FIELDS`.
    """

    name: str
    dtype: type
    shape: tuple[int, ...] = ()
    kernel: bool = False


FIELDS: tuple[Field, ...] = (
    # the state the integrator reads and writes (the leading arguments of engine.advance)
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
    Field("xb", np.float64, (3,), kernel=True),  # position at the last neighbour-list build
    Field("ufl", np.float64, (3,), kernel=True),  # fluid velocity at the particle
    Field("fext", np.float64, (3,), kernel=True),  # external force (N)
    Field("pe", np.float64, (NPE,), kernel=True),  # energy shares at the last step (PE_*)
    Field("order", np.int64, (), kernel=True),  # particle id
    # wall-contact histories (tangential spring, rolling angle, normal) per slot
    Field("wht", np.float64, (SLOTS, 3)),
    Field("whr", np.float64, (SLOTS, 3)),
    Field("whn", np.float64, (SLOTS, 3)),
    Field("scratch", np.float64, (MAX_WALL_CONTACTS, 4)),  # wall contacts of one step
    # outputs of the last step
    Field("wcount", np.int64, ()),  # number of wall contacts
    Field("wfn", np.float64, ()),  # their Σ|F_n|
    Field("bad", np.int64, ()),  # blow-up code
    # added since the last step while the energy ledger runs: its entry is still to be booked
    Field("fresh", np.bool_, ()),
)
KERNEL_FIELDS: tuple[str, ...] = tuple(f.name for f in FIELDS if f.kernel)


class ParticleState:
    """All per-particle arrays (rows in the engine's internal order).

    Parameters
    ----------
    n_slots : int
        Wall-contact history slots per particle (the sum over the walls).

    Notes
    -----
    The arrays are attributes named as in :data:`FIELDS` (``state.x``, ``state.order``,
    ...). :meth:`append`, :meth:`take` and :meth:`permute` replace them with new arrays, so
    a caller must not keep a reference across these calls.
    """

    def __init__(self, n_slots: int = 0):
        self.n_slots = int(n_slots)
        for f in FIELDS:
            setattr(self, f.name, np.zeros((0, *self._shape(f)), dtype=f.dtype))

    def _shape(self, f: Field) -> tuple[int, ...]:
        return tuple(self.n_slots if s == SLOTS else s for s in f.shape)

    @property
    def n(self) -> int:
        """Number of particles."""
        return self.x.shape[0]

    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays :func:`runout.dem.engine.advance` takes first, in its order."""
        return tuple(getattr(self, name) for name in KERNEL_FIELDS)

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
        for f in FIELDS:
            shape = (n_new, *self._shape(f))
            if f.name in values:
                new = np.broadcast_to(np.asarray(values[f.name], dtype=f.dtype), shape)
            else:
                new = np.zeros(shape, dtype=f.dtype)
            setattr(self, f.name, np.concatenate([getattr(self, f.name), new]))

    def take(self, rows: np.ndarray) -> None:
        """Keep the rows ``rows`` (in that order) of every array."""
        rows = np.asarray(rows, dtype=np.int64)
        for f in FIELDS:
            setattr(self, f.name, np.ascontiguousarray(getattr(self, f.name)[rows]))

    def permute(self, perm: np.ndarray) -> None:
        """Renumber: new row ``q`` is old row ``perm[q]`` (``perm`` a permutation)."""
        perm = np.asarray(perm, dtype=np.int64)
        if perm.shape != (self.n,):
            raise ValueError(f"a permutation of {self.n} rows is needed, got {perm.shape}")
        self.take(perm)

    def set_slots(self, n_slots: int) -> None:
        """Widen the wall-history fields to ``n_slots`` slots (new slots empty)."""
        if n_slots < self.n_slots:
            raise ValueError("wall-history slots can only be added")
        for f in FIELDS:
            if SLOTS not in f.shape:
                continue
            old = getattr(self, f.name)
            new = np.zeros((self.n, *[n_slots if s == SLOTS else s for s in f.shape]), f.dtype)
            new[:, : self.n_slots] = old
            setattr(self, f.name, new)
        self.n_slots = int(n_slots)

    def copy(self) -> ParticleState:
        """A deep copy."""
        out = ParticleState.__new__(ParticleState)
        out.n_slots = self.n_slots
        for f in FIELDS:
            setattr(out, f.name, getattr(self, f.name).copy())
        return out
