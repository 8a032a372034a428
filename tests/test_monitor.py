"""Collision and fall detection: the pure debouncer, then the ContactMonitor in a diagram."""

import numpy as np
import pytest

from footdrake.monitor.events import CHANNELS, MonitorConfig, MonitorState, update_monitor

CFG = MonitorConfig()
SHANK = CHANNELS.index("LF_shank")
FOOT = CHANNELS.index("LF_foot")


def _run(force_of_t, allowed=True, t_end=0.2, roll=0.0):
    s = MonitorState.initial()
    for t in np.arange(0.0, t_end, CFG.period):
        f = np.zeros(len(CHANNELS))
        f[:] = 0.0
        for ch, val in force_of_t(t).items():
            f[ch] = val
        s = update_monitor(s, t, f, np.full(4, allowed), roll, 0.0, CFG)
    return s


def test_one_touch_is_one_collision_however_long():
    s = _run(lambda t: {SHANK: 5.0 if 0.05 <= t < 0.15 else 0.0})
    assert s.collisions == 1, "a 100 ms shank contact is one event"


def test_chatter_within_hysteresis_is_still_one_event():
    # Once touching, force dipping to 0.5 N (between the off and on thresholds) does not
    # end the contact.
    def force(t):
        if 0.05 <= t < 0.08:
            return {SHANK: 5.0}
        if 0.08 <= t < 0.15:
            return {SHANK: 5.0 if round(t / CFG.period) % 2 else 0.5}
        return {}

    s = _run(force)
    assert s.collisions == 1


def test_blip_shorter_than_debounce_is_ignored():
    s = _run(lambda t: {SHANK: 5.0 if 0.05 <= t < 0.054 else 0.0})
    assert s.collisions == 0, "a single-sample blip must not count"


def test_two_separate_touches_are_two_events():
    s = _run(lambda t: {SHANK: 5.0 if (0.02 <= t < 0.06 or 0.12 <= t < 0.16) else 0.0})
    assert s.collisions == 2


def test_feet_count_only_when_contact_is_not_allowed():
    assert _run(lambda t: {FOOT: 5.0 if t >= 0.05 else 0.0}, allowed=True).collisions == 0
    assert _run(lambda t: {FOOT: 5.0 if t >= 0.05 else 0.0}, allowed=False).collisions == 1


def test_tilt_beyond_threshold_is_one_fall():
    s = _run(lambda t: {}, roll=np.radians(40))
    assert s.falls == 1 and s.fallen, "40 degrees of roll is a fall, counted once"
    s = _run(lambda t: {}, roll=np.radians(30))
    assert s.falls == 0


def test_body_contact_is_a_collision_and_a_fall():
    s = _run(lambda t: {CHANNELS.index("body"): 10.0 if t >= 0.05 else 0.0})
    assert (s.collisions, s.falls) == (1, 1)


def test_roll_pitch_from_quaternion_matches_drake():
    from pydrake.math import RollPitchYaw

    from footdrake.monitor.events import roll_pitch_from_quaternion

    rng = np.random.default_rng(0)
    for _ in range(100):
        rpy = rng.uniform([-1.2, -1.2, -3.0], [1.2, 1.2, 3.0])
        q = RollPitchYaw(rpy).ToQuaternion()
        got = roll_pitch_from_quaternion(q.w(), q.x(), q.y(), q.z())
        np.testing.assert_allclose(got, rpy[:2], atol=1e-9,
                                   err_msg="roll/pitch differ from Drake's RollPitchYaw")


def test_recovered_state_keeps_counts():
    s = _run(lambda t: {}, roll=np.radians(40)).recovered()
    assert s.falls == 1 and not s.fallen


# --- The ContactMonitor system in a real plant -------------------------------------------


def _standing_diagram(terrain, pose_override=None, duration=0.5):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from footdrake.monitor.contact_monitor import ContactMonitor
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import AddQuadruped, AddWalkPlant, set_robot_pose, standing_pose
    from footdrake.terrain.scene import AddTerrain

    cfg = SimConfig()
    b = DiagramBuilder()
    plant, sg = AddWalkPlant(b, cfg.plant)
    ids = AddTerrain(plant, terrain)
    model = AddQuadruped(plant, cfg.plant)
    plant.Finalize()
    pose = standing_pose(terrain, np.zeros(2), 0.0, cfg)
    if pose_override is not None:
        pose = pose_override(pose)
    hold = b.AddSystem(ConstantVectorSource(np.concatenate([pose.q_joints, np.zeros(12)])))
    b.Connect(hold.get_output_port(), plant.get_desired_state_input_port(model))
    monitor = b.AddSystem(ContactMonitor(plant, sg, model, ids))
    allowed = b.AddSystem(ConstantVectorSource(np.ones(4)))
    b.Connect(plant.get_contact_results_output_port(), monitor.contact_results_input)
    b.Connect(plant.get_state_output_port(), monitor.plant_state_input)
    b.Connect(allowed.get_output_port(), monitor.contact_allowed_input)
    diagram = b.Build()
    sim = Simulator(diagram)
    set_robot_pose(plant, plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), model,
                   pose)
    sim.AdvanceTo(duration)
    return monitor.get_monitor_state(monitor.GetMyContextFromRoot(sim.get_context()))


def test_standing_on_flat_ground_is_no_event():
    from footdrake.terrain.terrain import Terrain

    s = _standing_diagram(Terrain("flat", (0, 0), (1, 0)))
    assert (s.collisions, s.falls) == (0, 0), "feet on the ground are allowed contacts"


def _lf_shank_capsule_centre():
    """World position of the LF shank capsule's centre in the standing pose."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from footdrake.robot.model import urdf_path
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import set_robot_pose, standing_pose
    from footdrake.terrain.terrain import Terrain

    plant = MultibodyPlant(0.0)
    (model,) = Parser(plant).AddModels(str(urdf_path()))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    pose = standing_pose(Terrain("flat", (0, 0), (1, 0)), np.zeros(2), 0.0, SimConfig())
    set_robot_pose(plant, ctx, model, pose)
    X = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName("LF_shank"))
    return X.multiply([0.0, 0.0, -0.0245])


def test_shank_against_a_step_edge_is_one_collision():
    from footdrake.terrain.terrain import Box, Terrain

    # A static block beside the LF shank (outside, +y), overlapping the 6 mm capsule by
    # 2 mm, spanning z 3 mm above the foot sphere's top: the shank touches, the foot not.
    c = _lf_shank_capsule_centre()
    z_lo, z_hi = 0.023, c[2] + 0.015
    block = Box((c[0], c[1] + 0.004 + 0.02, 0.5 * (z_lo + z_hi)), (0.03, 0.04, z_hi - z_lo))
    s = _standing_diagram(Terrain("bar", (0, 0), (1, 0), (block,)))
    assert s.collisions_by_channel[SHANK] == 1, f"expected one LF shank event, got {s}"
    assert s.collisions == 1 and s.falls == 0


def test_tipped_over_robot_is_one_fall():
    from dataclasses import replace

    from footdrake.terrain.terrain import Terrain

    def tipped(pose):
        return replace(pose, p_WB=pose.p_WB + [0, 0, 0.05], rpy_WB=np.array([1.0, 0.0, 0.0]))

    s = _standing_diagram(Terrain("flat", (0, 0), (1, 0)), tipped, duration=1.0)
    assert s.falls == 1, "a robot starting at 57 degrees of roll falls exactly once"


@pytest.mark.parametrize("channel", ["body", "LF_thigh", "RH_shank", "LH_foot"])
def test_channels_cover_every_robot_collision_geometry(channel):
    assert channel in CHANNELS


def test_contact_flags_are_read_only_when_a_foot_contact_starts():
    # The ContactMonitor passes the gait's contact flags as a callable: the debouncer must
    # call it when (and only when) a foot's contact is confirmed, and use its answer.
    from footdrake.monitor.events import update_monitor_vector

    calls = []

    def flags():
        calls.append(1)
        return np.full(4, False)  # a swing foot: its touchdown is a collision

    x = MonitorState.initial().to_vector()
    f = np.zeros(len(CHANNELS))
    for t in np.arange(0.0, 0.05, CFG.period):
        x = update_monitor_vector(x, t, f, flags, False, CFG)
    assert not calls, "flags were read though no contact started"
    f[FOOT] = 5.0
    for t in np.arange(0.05, 0.1, CFG.period):
        x = update_monitor_vector(x, t, f, flags, False, CFG)
    assert len(calls) == 1, f"flags read {len(calls)} times for one touchdown"
    assert MonitorState.from_vector(np.asarray(x)).collisions == 1, \
        "a touchdown where contact is not allowed is a collision"
