"""The progress bar: no time-remaining estimate for runs that end at rest."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from runout.scene.runner import _Progress


class _Flow:
    """What the bar reads from a solver."""

    def __init__(self, time: float):
        self.time = time
        self.grid = SimpleNamespace(at_node={"flow__speed": np.array([0.0, 2.5])})

    def moving_volume(self) -> float:
        return 120.0


def _render(progress: _Progress, time: float) -> str:
    progress.update(_Flow(time), 42)
    text = str(progress.bar)
    progress.close()
    return text


def test_a_run_that_ends_at_rest_shows_end_time_as_an_upper_bound(capsys):
    text = _render(_Progress(300.0, True), 60.0)
    assert "60.0 s simulated, at most 300 s (ends when at rest)" in text
    assert "<" not in text and "?" not in text  # no estimate of the time remaining
    assert "42 steps, max 2.5 m/s, 120 m³ moving" in text


def test_a_run_to_end_time_shows_the_estimate(capsys):
    text = _render(_Progress(300.0, True, stop_at_rest=False), 60.0)
    assert "60.0/300 s simulated [" in text and "<" in text
    assert "at most" not in text
