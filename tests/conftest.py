"""Test-session set-up: one Numba cache per pytest-xdist worker.

The suite runs on one worker per core (``-n auto`` in pyproject.toml). Workers that
share Numba's on-disk cache compile and write the same kernels at the same time, and
on 2026-12-25 a fresh clone's run ended with a cached ``update_active`` that crashed
every process loading it (SIGSEGV in the subprocess and dask-worker tests, 5 failures;
the same file recompiled alone ran). Each worker therefore keeps its own cache, under
``.pytest_cache/numba/<worker>`` (kept between runs, so later runs start compiled);
the processes a test starts inherit it. A run in one process (``-n 0``) keeps Numba's
default cache beside the sources. A ``NUMBA_CACHE_DIR`` set by the caller wins.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

_WORKER = os.environ.get("PYTEST_XDIST_WORKER")
if _WORKER and "NUMBA_CACHE_DIR" not in os.environ:
    _cache = Path(__file__).resolve().parents[1] / ".pytest_cache" / "numba" / _WORKER
    _cache.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(_cache)
    if "numba" in sys.modules:  # (imported before this file: read the setting again)
        from numba.core.config import reload_config

        reload_config()
