"""Births next to a structure: a grain is never born inside a check dam or a pier."""

from __future__ import annotations

import numpy as np

from runout.coupling._insertion import drop_slots


def test_columns_over_a_structure_drop_onto_its_top():
    """A flat bed at z = 0 and a wall across the cell (x 0.9–1.1, 1 m high): the grains
    of columns within a radius of the wall's footprint sit on its top, the others on the
    bed; none overlaps the wall."""
    z = np.zeros((3, 3))
    bed = (z, 0.0, 0.0, 1.0, 1.0)
    r = 0.05
    wall = (1.0, 1.0, 0.1, 1.0, 1.0)  # cx, cy, hx, hy, z_top
    args = ((1.0, 1.0), (1.0, 1.0), 0.11, r, r * 1.02, bed, None, 0.2)
    # enough grains to fill the columns beside the wall above its top
    free = drop_slots(900, *args, np.random.default_rng(1))
    held = drop_slots(900, *args, np.random.default_rng(1), obstacles=[wall])
    assert free.shape[0] == 900 and held.shape[0] > 700
    near = np.abs(held[:, 0] - 1.0) < 0.1 + r
    assert near.any() and np.all(held[near, 2] >= 1.0 + r)  # on the wall's top
    # without the wall those columns began at the bed, inside it
    free_near = np.abs(free[:, 0] - 1.0) < 0.1 + r
    assert np.any(free[free_near, 2] < 1.0)
