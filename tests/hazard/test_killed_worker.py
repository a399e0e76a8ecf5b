"""A worker killed in the middle of a scenario: dask runs the scenario again elsewhere,
the half-written file is never taken as done, and the ensemble completes."""

from __future__ import annotations

import os
import signal
import threading
import time

import distributed  # a dependency of the test extra (runout[hazard])
import xarray as xr

from runout.hazard import Ensemble, read_manifest
from tests.hazard.conftest import SCENE

# about 4 s a scenario: long enough to be caught running
SLOW = ("terrain.spacing=2.0", "run.end_time=60.0", "run.stop_at_rest=false")


def test_a_killed_worker_loses_nothing(tmp_path, warm):
    ens = Ensemble(SCENE, sweep={"rheology.friction_angle": [18.0, 22.0]}, overrides=SLOW)
    with (
        distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
            env={"NUMBA_NUM_THREADS": "1"},
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        pids = list(client.run(os.getpid).values())
        killed: list[int] = []

        def kill_one_when_running():
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline:
                if len(list(tmp_path.glob(".partial-*.nc"))) == 2:  # both workers running
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
                    return
                time.sleep(0.05)

        watcher = threading.Thread(target=kill_one_when_running)
        watcher.start()
        records = ens.run(client, directory=tmp_path, progress=False)
        watcher.join()
    assert killed, "the scenarios ended before a worker could be killed"
    assert [r["status"] for r in records] == ["complete", "complete"]
    assert {r["status"] for r in read_manifest(tmp_path)} == {"complete"}
    for s in ens:
        with xr.open_dataset(tmp_path / f"{s.name}.nc") as ds:
            assert ds.attrs["status"] == "complete"
            assert float(ds["flow__speed_max"].max()) > 0.0
    # the killed attempt's partial file is left behind under its temporary name only
    assert all(p.name.startswith(".partial-") for p in tmp_path.glob("*.nc") if
               p.stem not in {s.name for s in ens})  # fmt: skip
    # a second run finds every scenario done and computes nothing
    again = ens.run(None, directory=tmp_path, progress=False)
    assert [r["status"] for r in again] == ["complete", "complete"]
