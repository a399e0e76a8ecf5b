"""The solver's defaults are the same in the component, the scene and its parser."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from runout.constants import SOLVER_DEFAULTS, SolverDefaults
from runout.depthavg import DepthAveragedFlow
from runout.scene.schema import RunConfig, parse_scene

NAMES = [n for n in vars(SolverDefaults) if not n.startswith("_")]


def _minimal_scene():
    return parse_scene(
        {
            "terrain": {"synthetic": "flume", "spacing": 1.0},
            "release": {"polygons": [[[1, -1], [5, -1], [5, 1], [1, 1]]], "volume": 10.0},
            "rheology": {"model": "Coulomb", "friction_angle": 30.0},
        }
    )


def test_every_default_is_named():
    assert set(NAMES) == {
        "cfl", "order", "wet_threshold", "arrival_threshold", "entrainment_coefficient",
        "rest_speed", "stop_energy_fraction", "curvature", "seal_deposits", "limiter_theta",
    }  # fmt: skip


@pytest.mark.parametrize("name", NAMES)
def test_component_keyword_default(name):
    parameter = inspect.signature(DepthAveragedFlow.__init__).parameters[name]
    assert parameter.default == getattr(SOLVER_DEFAULTS, name)


@pytest.mark.parametrize("name", [n for n in NAMES if n != "limiter_theta"])
def test_scene_defaults(name):
    fields = {f.name: f.default for f in dataclasses.fields(RunConfig)}
    assert fields[name] == getattr(SOLVER_DEFAULTS, name)
    assert getattr(_minimal_scene().run, name) == getattr(SOLVER_DEFAULTS, name)


def test_parsed_run_table_equals_the_dataclass_defaults():
    run = _minimal_scene().run
    default = RunConfig()
    for f in dataclasses.fields(RunConfig):
        if f.name != "boundaries":
            assert getattr(run, f.name) == getattr(default, f.name), f.name
