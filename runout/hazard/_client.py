"""The dask client an ensemble runs on, and the worker-side task.

``client=None`` runs in this process; ``"local"`` starts a :class:`distributed.LocalCluster`
of process workers with one thread each and one Numba thread each (the workqueue
threading layer aborts when two threads enter parallel kernels); an address connects to
that scheduler; a :class:`distributed.Client` is used as it is.
"""

from __future__ import annotations

import contextlib
import os
import time
import traceback
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["open_client", "run_scenario"]

WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Environment of the workers of a local cluster: one thread for Numba and BLAS."""


@contextlib.contextmanager
def open_client(client: Any = "local", workers: int | None = None) -> Iterator[Any]:
    """A :class:`distributed.Client` for ``client`` (``"local"``, an address or a client).

    Parameters
    ----------
    client : {"local"} or str or distributed.Client
        ``"local"``: a new :class:`~distributed.LocalCluster` of ``workers`` process
        workers, one thread each, closed on exit; a scheduler address: a client to it
        (closed on exit, the cluster left running); a client: used and left open.
    workers : int, optional
        Number of local workers (default: the CPU count, at most 4).

    Yields
    ------
    distributed.Client
    """
    from distributed import Client, LocalCluster

    if isinstance(client, Client):
        yield client
        return
    if client == "local":
        n = workers or min(4, os.cpu_count() or 1)
        with (
            LocalCluster(
                n_workers=n,
                processes=True,
                threads_per_worker=1,
                dashboard_address=None,
                env=dict(WORKER_ENV),
            ) as cluster,
            Client(cluster) as c,
        ):
            yield c
        return
    if not isinstance(client, str):
        raise TypeError(f"client: None, 'local', an address or a Client, got {client!r}")
    with Client(client) as c:
        yield c


def run_scenario(
    name: str, source: Any, overrides: list[str], directory: str, base_dir: str | None
) -> dict[str, Any]:
    """Run one scenario into ``directory/<name>.nc``; the record for the manifest.

    The result goes to a temporary name first and is renamed when the run is
    complete, so a file of that name is never half-written. Exceptions are caught and
    returned as ``status = "failed"`` with the error.

    Parameters
    ----------
    name : str
        The scenario's name (its hash).
    source : str or dict
        The scene (file, shipped example or dict of tables).
    overrides : list of str
        ``section.key=value`` settings of this scenario.
    directory : str
        The ensemble's folder (visible to every worker).
    base_dir : str, optional
        For a scene dict: the folder its relative paths are relative to.

    Returns
    -------
    dict
        ``scenario``, ``status`` (``complete`` or ``failed``), ``wall_time``, ``error``,
        ``worker`` and the run summary (``summary_*``) when complete.
    """
    from runout.scene.runner import prepare, run_prepared

    started = time.perf_counter()
    folder = Path(directory)
    final = folder / f"{name}.nc"
    partial = folder / f".partial-{name}-{uuid.uuid4().hex[:8]}.nc"
    record: dict[str, Any] = {"scenario": name, "worker": f"{os.uname().nodename}:{os.getpid()}"}
    try:
        scene = _resolve(source, overrides, base_dir)
        prepared = prepare(scene, output=partial)
        summary = run_prepared(prepared, progress=False)
        os.replace(partial, final)
        record.update(status="complete", error="", **summary.as_attrs())
    except Exception as exc:
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}".strip())
        record["traceback"] = traceback.format_exc(limit=5)
    finally:
        with contextlib.suppress(FileNotFoundError):
            partial.unlink()
    record["wall_time"] = time.perf_counter() - started
    return record


def _resolve(source: Any, overrides: list[str], base_dir: str | None):
    from runout.scene.runner import resolve_scene
    from runout.scene.schema import parse_scene

    if isinstance(source, dict) and base_dir is not None:
        return parse_scene(source, base_dir=base_dir, overrides=overrides)
    return resolve_scene(source, overrides)
