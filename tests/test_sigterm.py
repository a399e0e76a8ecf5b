"""SIGTERM during a run closes the result file like Ctrl-C does.

A scheduler or ``kill`` ends a run with SIGTERM. The run must not leave a file whose
``status`` still says ``running``: it is closed as ``interrupted: ...`` with every
snapshot written until then, from the CLI and from :func:`runout.run` alike.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

ROOT = Path(__file__).resolve().parents[1]
# a run that would go on for a long time: no end at rest, a far end time
LONG = [
    "terrain.coarsen=4",
    "run.end_time=100000",
    "run.output_interval=0.5",
    "run.stop_at_rest=false",
]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


class _Reader(threading.Thread):
    """Collect a pipe's text as it comes (tqdm's bar rewrites its line with \\r)."""

    def __init__(self, pipe):
        super().__init__(daemon=True)
        self.pipe, self.text = pipe, ""

    def run(self):
        for chunk in iter(lambda: self.pipe.read(1), ""):
            self.text += chunk


def _wait_for(predicate, proc, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc.poll() is not None:
            pytest.fail(f"the run ended by itself (exit {proc.returncode})")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the run did not get going in time")


def _check_file(path: Path, snapshots_seen: int) -> None:
    with xr.open_dataset(path) as ds:
        status = ds.attrs["status"]
        assert status.startswith("interrupted: "), status
        assert "SIGTERM" in status
        times = ds["time"].values
        assert times.size >= snapshots_seen >= 3
        assert np.allclose(np.diff(times), 0.5)  # every snapshot so far, in order
        last = ds["flow__thickness"].isel(time=times.size - 1).values
        assert np.isfinite(last).any() and np.nanmax(last) > 0.0
        assert float(ds["flow__thickness_max"].max()) > 0.0
        assert "date_finished" in ds.attrs


def test_cli_run_closes_its_file_on_sigterm(tmp_path):
    out = tmp_path / "long.nc"
    args = [a for o in LONG for a in ("--set", o)]
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "runout",
            "run",
            "inclined_plane",
            "-o",
            str(out),
            "--progress",
            *args,
        ],
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    err = _Reader(proc.stderr)
    err.start()

    def simulated() -> float:  # what the progress bar shows
        found = re.findall(r"(\d+\.\d)(?:/\d+)? s simulated", err.text)
        return max(map(float, found), default=0.0)

    _wait_for(lambda: simulated() >= 2.0, proc)  # snapshots at 0, 0.5, ..., 2 s at least
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    err.join(timeout=10)
    assert proc.returncode == 143, err.text[-2000:]
    assert f"terminated (SIGTERM); {out} holds the snapshots written so far" in err.text
    assert "Traceback" not in err.text
    _check_file(out, snapshots_seen=5)


DRIVER = textwrap.dedent(
    """
    import sys
    import runout

    def report(flow):
        print(f"snapshot {flow.time:.3f}", flush=True)

    try:
        runout.run("inclined_plane", sys.argv[1], overrides=sys.argv[2:], callback=report)
    except runout.scene.errors.Terminated as exc:
        print(f"stopped: {type(exc).__name__}: {exc}", flush=True)
        sys.exit(143)
    """
)


def _signal_driver(tmp_path, out, overrides, ready, timeout=60.0):
    """Run DRIVER on ``overrides``, wait for ``ready(stdout so far)``, send one SIGTERM.

    The run must then end within ``timeout`` s with exit code 143, having said it was
    stopped by SIGTERM. Returns its stdout as it was when the signal went.
    """
    (tmp_path / "driver.py").write_text(DRIVER)
    with open(tmp_path / "stderr.txt", "w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, str(tmp_path / "driver.py"), str(out), *overrides],
            cwd=tmp_path,
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=stderr,
            text=True,
        )
        reader = _Reader(proc.stdout)
        reader.start()
        _wait_for(lambda: ready(reader.text), proc)
        seen = reader.text
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"one SIGTERM did not end the run within {timeout:g} s")
        reader.join(timeout=10)
    assert proc.returncode == 143, (tmp_path / "stderr.txt").read_text()[-2000:]
    assert "stopped: Terminated: terminated by SIGTERM" in reader.text
    return seen


def test_api_run_closes_its_file_on_sigterm(tmp_path):
    out = tmp_path / "long.nc"
    seen = _signal_driver(tmp_path, out, LONG, lambda text: text.count("snapshot ") >= 4)
    _check_file(out, snapshots_seen=seen.count("snapshot "))


def test_sigterm_between_far_apart_ticks_ends_the_run_at_once(tmp_path):
    """A run whose next output tick is far off still stops within a batch of steps."""
    out = tmp_path / "sparse.nc"
    sparse = [*LONG[:1], "run.end_time=1e9", "run.output_interval=5e8", *LONG[3:]]

    def stepping(text: str) -> bool:  # the first snapshot is written: the run steps
        if "snapshot 0.000" not in text:
            return False
        time.sleep(1.0)
        return True

    _signal_driver(tmp_path, out, sparse, stepping, timeout=30.0)
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"].startswith("interrupted: ")
        assert ds.sizes["time"] == 1  # the first snapshot, kept


def test_a_callers_sigterm_handler_is_left_alone():
    """Only the default action is replaced, and it is back once the run is over."""
    from runout.scene.errors import Terminated
    from runout.scene.runner import _Sigterm

    def mine(signum, frame):  # pragma: no cover - never called
        pass

    previous = signal.signal(signal.SIGTERM, mine)
    try:
        with _Sigterm():
            assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert signal.getsignal(signal.SIGTERM) is previous
    if previous is signal.SIG_DFL:  # as in a plain interpreter
        with _Sigterm() as guard:
            assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
            os.kill(os.getpid(), signal.SIGTERM)  # noted, not raised yet
            time.sleep(0.01)
            assert guard.pending
            with pytest.raises(Terminated, match="terminated by SIGTERM"):
                guard.check()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
