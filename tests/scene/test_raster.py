"""Reading rasters: a file is parsed once per process, each caller gets a copy."""

from __future__ import annotations

import os

import numpy as np

from runout.scene.raster import Raster, read_raster, write_esri_ascii


def test_a_raster_is_parsed_once_and_every_caller_gets_a_copy(tmp_path, monkeypatch):
    from runout.scene import raster as module

    path = tmp_path / "dem.asc"
    write_esri_ascii(path, Raster(np.arange(12.0).reshape(3, 4), 5.0, (0.0, 0.0)))
    calls = []
    original = module._read_file
    monkeypatch.setattr(module, "_read_file", lambda p: calls.append(p) or original(p))
    a = read_raster(path)
    b = read_raster(path)
    assert len(calls) == 1  # parsed once
    a.values[0, 0] = -99.0
    assert b.values[0, 0] == 0.0 and read_raster(path).values[0, 0] == 0.0  # copies
    write_esri_ascii(path, Raster(np.ones((3, 4)), 5.0, (0.0, 0.0)))  # the file changes
    os.utime(path, ns=(1, 1))  # (a new modification time even on a coarse clock)
    assert read_raster(path).values[0, 0] == 1.0 and len(calls) == 2
