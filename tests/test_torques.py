"""Peak joint torques (sim/torques.py): the summary's known answers and the meter in a walk."""

import numpy as np
import pytest

from footdrake.robot.model import JOINT_NAMES
from footdrake.sim.torques import TorqueMeter, summarize_torques
from footdrake.sim.walk import WalkConfig, simulate_walk


def test_summary_of_known_samples():
    tau = np.zeros((4, 12))
    tau[0, 1] = -4.0       # LF_hip_pitch at the limit, negative
    tau[1, 1] = 3.0
    tau[2, 11] = 4.0       # RH_knee at the limit
    tau[3, 5] = 2.5
    s = summarize_torques(tau, 4.0)
    assert s.samples == 4 and s.limit_nm == 4.0
    assert s.peak_nm[1] == 4.0 and s.peak_nm[11] == 4.0 and s.peak_nm[5] == 2.5, s.peak_nm
    assert s.at_limit_share[1] == 0.25 and s.at_limit_share[11] == 0.25, s.at_limit_share
    assert s.at_limit_share.sum() == 0.5, "only two samples touch the limit"
    assert s.any_at_limit_share == 0.5
    assert s.peak_joint == "LF_hip_pitch" and s.most_at_limit_joint == "LF_hip_pitch"


def test_summary_below_the_limit_and_empty():
    s = summarize_torques(np.full((3, 12), 3.99), 4.0)
    assert s.any_at_limit_share == 0.0 and s.most_at_limit_joint == ""
    empty = summarize_torques(np.zeros((0, 12)), 4.0)
    assert empty.samples == 0 and empty.peak_nm.shape == (len(JOINT_NAMES),)


def test_meter_rejects_a_bad_period():
    with pytest.raises(ValueError, match="period"):
        TorqueMeter(period=0.0)


def test_meter_reads_the_walk_without_changing_it():
    # The meter samples the plant's net actuation every 10 ms of a 2 s walk; the walk is
    # the same walk as without it (records equal apart from wall time).
    config = WalkConfig(terrain="flat", policy="nominal", seed=0, max_sim_time=2.0)
    meter = TorqueMeter()
    with_meter = simulate_walk(config, on_start=meter.attach).record
    without = simulate_walk(config).record
    drop = ("wall_time_s", "realtime_factor")
    assert {k: v for k, v in with_meter.items() if k not in drop} == \
        {k: v for k, v in without.items() if k not in drop}
    s = meter.summary()
    assert meter.limit_nm == 4.0, "the URDF's effort limit"
    assert 195 <= s.samples <= 202, f"about 200 samples in 2 s at 100 Hz, got {s.samples}"
    # Standing and stepping on flat ground needs torque, and never more than the clamp.
    assert 0.2 < s.peak_nm.max() <= 4.0 + 1e-9, s.peak_nm
    assert meter.summary(before_first_fall=True).samples == s.samples, "no fall on flat"
