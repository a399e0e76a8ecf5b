"""Every part of runout describes a field as runout.fields does."""

from __future__ import annotations

import pytest

from runout.depthavg import DepthAveragedFlow
from runout.fields import EXPORTABLE_FIELDS, FIELDS, PEAK_FIELDS, SNAPSHOT_FIELDS
from runout.flowmodel import PEAK_FIELDS as MODEL_PEAKS
from runout.scene import schema
from runout.scene.export import EXPORTABLE
from runout.scene.results import FIELD_ATTRS


@pytest.mark.parametrize("name", sorted(DepthAveragedFlow._info))
def test_solver_info_matches(name):
    info = DepthAveragedFlow._info[name]
    assert info["doc"] == FIELDS[name].doc
    assert info["units"] == FIELDS[name].landlab_units


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_result_attributes_match(name):
    assert FIELD_ATTRS[name]["units"] == FIELDS[name].units
    assert FIELD_ATTRS[name]["long_name"] == FIELDS[name].long_name


def test_field_groups():
    assert schema.PEAK_FIELDS == PEAK_FIELDS == MODEL_PEAKS
    assert schema.SNAPSHOT_FIELDS == SNAPSHOT_FIELDS
    assert EXPORTABLE == EXPORTABLE_FIELDS
    assert set(PEAK_FIELDS) == {
        "flow__thickness_max", "flow__speed_max", "flow__pressure_max",
        "flow__arrival_time", "deposit__thickness",
    }  # fmt: skip
    assert FIELDS["flow__speed_max"].landlab_units == "m/s"
