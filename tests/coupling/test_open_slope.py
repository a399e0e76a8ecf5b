"""A zone on an obstacle-free slope, the continuum calibrated to its grains: the coupled
run's runout and deposit beyond the zone are the continuum-only run's (issue 14).

The scene: 30° on 2 m cells onto a flat, 480 m³ released 2 m deep, a zone over the
whole width of the open slope at x 50–70 m, 0.8 m grains (the benchmark
``benchmarks/coupling_open_slope.py`` uses 0.4 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from runout.coupling import CoupledFlow, Zone, calibrate_friction, default_grain_material
from runout.depthavg._layout import PAD

from .scenes import DRY_BULK, box, coulomb_flow, open_slope

GRAIN = 0.8
CONTACT = 0.35  # the grains' contact and rolling friction
ZONE = (50.5, 70.0)
RUNOUT_THRESHOLD = 0.01  # m of peak thickness
T_END = 40.0


def _material(rolling: float = CONTACT):
    return default_grain_material(GRAIN, DRY_BULK, CONTACT, rolling)


def _runout(grid) -> float:
    """The farthest x (m) of a node whose peak thickness exceeds the threshold."""
    hmax = grid.at_node["flow__thickness_max"]
    return float(grid.x_of_node[hmax > RUNOUT_THRESHOLD].max())


def _volume_beyond(flow, x0: float) -> float:
    """Bulk volume (m³) of the deposit at nodes beyond x0 (bed-normal thickness over the
    bed area)."""
    grid = flow.grid
    nc = grid.shape[1]
    nodes = np.flatnonzero(grid.x_of_node > x0)
    cth = flow._geometry.cth[nodes // nc + PAD, nodes % nc + PAD]
    h = grid.at_node["deposit__thickness"][nodes]
    return float((h / cth).sum() * grid.dx * grid.dy)


@pytest.fixture(scope="module")
def calibration():
    return calibrate_friction(
        GRAIN, DRY_BULK, slopes=(25.0, 35.0), thicknesses=(0.3, 1.0), material=_material()
    )


def test_sliding_layer_with_rolling_friction_is_coulomb(calibration):
    """Contact and rolling friction 0.35: μ_eff 0.35 at 25° and 35°, 0.3 m and 1 m."""
    assert calibration.coulomb
    assert all(layer.sliding for layer in calibration.layers)
    assert calibration.spread < 0.02
    assert calibration.friction == pytest.approx(CONTACT, abs=0.01)


def test_sliding_layer_without_rolling_friction_is_not_coulomb():
    """Spheres free to roll resist less than their contact friction, and by slope."""
    cal = calibrate_friction(
        GRAIN, DRY_BULK, slopes=(25.0, 35.0), thicknesses=(0.3,), material=_material(0.0)
    )
    assert not cal.coulomb and cal.spread > 0.1
    assert cal.friction < 0.8 * CONTACT


def test_open_slope_runout_and_deposit_match_the_continuum(calibration):
    angle = math.degrees(math.atan(calibration.friction))
    ref = coulomb_flow(open_slope(), friction_angle=angle)
    ref.run_until(T_END)
    flow = coulomb_flow(open_slope(), friction_angle=angle)
    zone = Zone(polygon=box(*ZONE), grain_diameter=GRAIN, material=_material())
    coupled = CoupledFlow(flow, [zone])
    coupled.run_until(T_END)
    run = coupled.zones[0]
    led = run.ledger
    # the flow went through the zone as grains, and both runs came to rest
    assert led.born > 500 and led.removed == led.born
    assert ref.time < T_END and coupled.time < T_END
    assert coupled.time == pytest.approx(ref.time, rel=0.05)
    # runout and the volume deposited beyond the zone within 5 %
    r_ref, r_cpl = _runout(ref.grid), _runout(flow.grid)
    v_ref, v_cpl = _volume_beyond(ref, ZONE[1]), _volume_beyond(flow, ZONE[1])
    assert v_ref > 400.0 and r_ref > 120.0
    assert abs(r_cpl - r_ref) <= 0.05 * r_ref
    assert abs(v_cpl - v_ref) <= 0.05 * v_ref
    # no material stranded in the zone: the cells' remainders were passed on
    assert led.passed_on > 0.0
    assert run.pending_volume() <= 1e-3 * led.captured
    # the hand-off conserves the volume and discards little energy
    assert abs(coupled.mass_balance()["imbalance"]) <= 1e-10 * led.captured
    assert led.discarded_energy <= 0.01 * led.born_energy_grains
