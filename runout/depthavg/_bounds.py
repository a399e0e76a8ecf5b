"""Named slots of the active set's ``bounds`` vector (int64, length :data:`SIZE`).

The active set is ``lo[j]:hi[j]`` per row plus this vector: the rows holding active
cells, the limits the active set may not leave, the number of active cells, and the
window of cells touched since the grid fields were last written.
"""

from __future__ import annotations

import numpy as np

ROW_FIRST = 0
"""First row with active cells."""
ROW_END = 1
"""One past the last row with active cells."""
JMIN, JMAX, IMIN, IMAX = 2, 3, 4, 5
"""The rows ``JMIN <= j < JMAX`` and columns ``IMIN <= i < IMAX`` the set may hold."""
CELLS = 6
"""Number of active cells."""
WIN_J0, WIN_J1, WIN_I0, WIN_I1 = 7, 8, 9, 10
"""Window of rows ``WIN_J0 <= j < WIN_J1`` and columns ``WIN_I0 <= i < WIN_I1``
touched since the fields were last written."""
SIZE = 11


def new_bounds(ny: int, nx: int, pad: int) -> np.ndarray:
    """The vector before the first scan on an ``(ny, nx)`` internal raster with ``pad``
    ghost rows and columns (all rows, no cells counted); the first write covers the
    whole map."""
    b = np.zeros(SIZE, dtype=np.int64)
    b[ROW_FIRST], b[ROW_END] = 0, ny
    b[JMIN], b[JMAX], b[IMIN], b[IMAX] = pad, ny - pad, pad, nx - pad
    b[WIN_J0], b[WIN_J1], b[WIN_I0], b[WIN_I1] = 0, ny, 0, nx
    return b
