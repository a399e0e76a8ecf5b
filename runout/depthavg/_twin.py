"""Compile a kernel twice: parallel (``prange`` over threads) and serial.

A parallel region costs a thread-pool dispatch (tens of microseconds, far more on a
loaded machine), which dominates a step when few cells are wet. The driver picks the
serial twin below a size threshold. The twin is a copy of the function under its own
``__qualname__`` so that Numba's on-disk cache keeps the two compilations apart.
"""

from __future__ import annotations

import types

from numba import njit


def parallel_and_serial(func):
    """Return ``(parallel, serial)`` Numba dispatchers of the same Python kernel."""
    twin = types.FunctionType(
        func.__code__,
        func.__globals__,
        func.__name__ + "_serial",
        func.__defaults__,
        func.__closure__,
    )
    twin.__qualname__ = func.__qualname__ + "_serial"
    twin.__doc__ = func.__doc__
    twin.__module__ = func.__module__
    return (
        njit(cache=True, parallel=True, error_model="numpy")(func),
        njit(cache=True, error_model="numpy")(twin),
    )
