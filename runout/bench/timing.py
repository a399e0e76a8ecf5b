"""Best-of-n wall-clock timing."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Timing:
    """Wall times of repeated runs (s) and the result of the fastest."""

    best: float
    all: tuple[float, ...]
    result: Any


def best_of(run: Callable[[], Any], repeat: int = 3) -> Timing:
    """Run ``run()`` ``repeat`` times and keep the fastest wall time.

    The fastest run is the one least disturbed by other work on the machine; the
    spread is kept so that a report can show how noisy the measurement was.
    """
    if repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {repeat}")
    times, results = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        results.append(run())
        times.append(time.perf_counter() - start)
    k = min(range(repeat), key=times.__getitem__)
    return Timing(best=times[k], all=tuple(times), result=results[k])
