"""A tiny scene for the hazard tests: the inclined plane at 8 m cells for 20 s."""

from __future__ import annotations

import pytest

SCENE = "inclined_plane"
SMALL = ("terrain.spacing=8.0", "run.end_time=20.0", "run.output_interval=5.0")
"""Overrides that make the shipped inclined plane a 13 x 45-node, 20-s run (~0.1 s)."""


@pytest.fixture(scope="session")
def warm():
    """The solver's kernels compiled (or loaded from Numba's cache) in this process."""
    from runout.hazard import warm_cache

    return warm_cache()
