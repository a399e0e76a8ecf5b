"""The peer DEM trials: decks, log parsing, the ζ mapping, failures; LAMMPS if installed."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from runout.bench.peers import (
    PeerFailure,
    PeerInstability,
    contact_from_trace,
    lammps_damping,
    lammps_linear_impact_deck,
    lammps_linear_impact_trial,
    liggghts_hertz_impact_deck,
    liggghts_restitution,
    parse_log,
)
from runout.bench.run import run_trial
from runout.dem import restitution_from_damping_ratio
from runout.dem.materials import tsuji_alpha

# the end of a LAMMPS 29 Sep 2021 log of lammps_linear_impact_deck(..., steps=3)
LAMMPS_LOG = """\
Per MPI rank memory allocation (min/avg/max) = 3.944 | 3.944 | 3.944 Mbytes
Step Time v_z v_vz
       0 0 0.01 -1
       1 1.0000000000000001e-05 0.0099900200000000005 -0.99595634901003827
       2 2.0000000000000002e-05 0.0099800808730197994 -0.9918297657984072
       3 3.0000000000000004e-05 0.0099701834046840316 -0.98762497615366318
Loop time of 2.2367e-05 on 1 procs for 3 steps with 1 atoms

28.0% CPU use with 1 MPI tasks x 1 OpenMP threads
"""
# LIGGGHTS names variable columns without ``v_`` and appends the finish time
LIGGGHTS_LOG = """\
Step Time z vz
       0 0 0.01 -1
       1 9.9999999999999995e-08 0.0099999000000000008 -0.99967614765798718
Loop time of 5.6625e-05 on 1 procs for 1 steps with 1 atoms, finish time Wed Dec 16 2026
"""


def test_lammps_deck_maps_zeta_to_gamma_n():
    m, k, zeta = 0.01, 1e4, 0.2
    gamma = lammps_damping(zeta, k, m)
    assert gamma == pytest.approx(2 * zeta * math.sqrt(k / m))
    deck = lammps_linear_impact_deck(radius=0.01, density=2500.0, v0=1.0, stiffness=k,
                                     gamma_n=gamma, dt=1e-5, steps=42)  # fmt: skip
    assert f"wall/gran hooke {k!r} NULL {gamma!r} NULL 0.0 0 zplane 0.0 NULL" in deck
    assert f"pair_style      gran/hooke {k!r} NULL {gamma!r}" in deck
    assert "timestep        1e-05" in deck and "run             42" in deck
    assert "thermo          1\n" in deck
    assert "thermo          42\n" in lammps_linear_impact_deck(
        radius=0.01, density=2500.0, v0=1.0, stiffness=k, gamma_n=gamma, dt=1e-5, steps=42,
        trace=False)  # fmt: skip
    # m x'' = −k x − m γ x': e = exp(−γ π / (2 ω_d)), ω_d = ω √(1 − ζ²): the analytic e
    omega = math.sqrt(k / m)
    e = math.exp(-gamma * math.pi / (2 * omega * math.sqrt(1 - zeta**2)))
    assert e == pytest.approx(restitution_from_damping_ratio(zeta), rel=1e-14)


def test_liggghts_deck_and_restitution_mapping():
    assert liggghts_restitution(1.0) == 1.0
    e_l = liggghts_restitution(0.5)
    beta = -math.log(e_l) / math.sqrt(math.log(e_l) ** 2 + math.pi**2)
    assert math.sqrt(5.0) * beta == pytest.approx(tsuji_alpha(0.5), rel=1e-12)
    deck = liggghts_hertz_impact_deck(
        radius=0.01, density=2800.0, v0=1.0, youngs_modulus=4.8e10, poisson_ratio=0.2,
        restitution=e_l, dt=1e-7, steps=7,
    )  # fmt: skip
    assert "pair_style      gran model hertz tangential history limitForce on" in deck
    assert "primitive type 2 zplane 0.0 limitForce on" in deck
    assert "hard_particles  yes" in deck and f"peratomtypepair 2 {e_l!r}" in deck


def test_parse_lammps_and_liggghts_logs():
    log = parse_log(LAMMPS_LOG)
    assert (log.loop_time, log.steps, log.atoms) == (2.2367e-05, 3, 1)
    assert log.columns == ("Step", "Time", "v_z", "v_vz")
    assert log.trace.shape == (4, 4)
    assert log.trace[2, 2] == 0.0099800808730197994
    log = parse_log(LIGGGHTS_LOG)
    assert (log.loop_time, log.steps, log.columns[2]) == (5.6625e-05, 1, "z")
    assert log.trace.shape == (2, 4)


def test_parse_log_errors():
    with pytest.raises(PeerInstability, match="Lost atoms"):
        parse_log("Step Time\nERROR: Lost atoms: original 1 current 0 (src/thermo.cpp:481)\n")
    with pytest.raises(PeerFailure, match="Unknown command"):
        parse_log("ERROR: Unknown command: frobnicate (src/input.cpp:232)\n")
    with pytest.raises(PeerFailure, match="no 'Loop time'"):
        parse_log(LAMMPS_LOG.replace("Loop time", "Loop"))
    with pytest.raises(PeerInstability):
        parse_log(LAMMPS_LOG.replace("-0.9918297657984072", "nan"))


def test_contact_from_trace_interpolates_the_exit():
    t = np.arange(8) * 0.1
    z = np.array([1.0, 0.9, 0.85, 0.9, 0.96, 1.02, 1.08, 1.14])  # radius 1: out at step 5
    steps, tc, v = contact_from_trace(t, z, np.arange(8.0), 1.0)
    assert steps == 7 and v == 7.0
    assert tc == pytest.approx(0.4 + 0.1 * 0.04 / 0.06)
    with pytest.raises(PeerFailure, match="did not end"):
        contact_from_trace(t, 0.5 * z, np.arange(8.0), 1.0)


def test_a_missing_peer_is_a_failed_row_not_a_crash():
    row = run_trial(lammps_linear_impact_trial(0.3, exe="no-such-lmp-here"), repeat=1)
    assert row["status"] == "failed" and "not on PATH" in row["note"]
    assert row["code"] == "LAMMPS" and math.isnan(row["restitution_error"])


@pytest.mark.skipif(shutil.which("lmp") is None, reason="LAMMPS (lmp) is not on PATH")
def test_lammps_linear_impact_restitution_at_dt_over_critical_0_01():
    row = run_trial(lammps_linear_impact_trial(0.01), repeat=1)
    assert row["status"] == "stable", row["note"]
    assert row["dt_over_critical"] == pytest.approx(0.01)
    assert row["restitution_error"] < 0.02
    assert row["contact_time_error"] < 0.02
    assert 0.0 < row["wall_time_best"] < 1.0  # LAMMPS's loop time, not the process's
    assert row["updates"] == row["steps"] > 100
