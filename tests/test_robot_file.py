"""The robot file as the source of the legs' joint directions, and $FOOTDRAKE_URDF."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from footdrake.errors import InputError
from footdrake.robot.model import (
    AXIS_SIGN,
    JOINT_NAMES,
    KNEE_SIGN,
    LEGS,
    ROBOT_ENV,
    bundled_urdf_path,
    joint_directions,
    legs_inverse_kinematics,
    p_BH,
    urdf_path,
)
from footdrake.robot.variants import hind_knees_back

ROOT = Path(__file__).resolve().parents[1]


def test_the_bundled_robots_knees_point_toward_the_body_centre():
    if os.environ.get(ROBOT_ENV):
        pytest.skip(f"{ROBOT_ENV} names another robot")
    axis, knee = joint_directions(bundled_urdf_path().read_text())
    np.testing.assert_array_equal(axis, [1, 1, 1, 1], err_msg="every pitch axis is +y")
    np.testing.assert_array_equal(knee, [-1, -1, 1, 1],
                                  err_msg="front knees bend back, hind knees forward")
    np.testing.assert_array_equal(AXIS_SIGN, axis)
    np.testing.assert_array_equal(KNEE_SIGN, knee)


def test_the_knees_back_variant_turns_only_the_hind_pitch_axes():
    text = bundled_urdf_path().read_text()
    variant = hind_knees_back(text)
    axis, knee = joint_directions(variant)
    np.testing.assert_array_equal(axis, [1, 1, -1, -1])
    np.testing.assert_array_equal(knee, [-1, -1, -1, -1], err_msg="every knee bends back")
    changed = [(a, b) for a, b in zip(text.splitlines(), variant.splitlines(), strict=True)
               if a != b]
    assert len(changed) == 4 and all('axis xyz="0 -1 0"' in b and b.replace(
        "0 -1 0", "0 1 0") == a for a, b in changed), \
        f"only the four hind pitch and knee axes may change, not {changed}"
    with pytest.raises(ValueError, match="LH_hip_pitch"):
        hind_knees_back(variant)  # already turned


@pytest.mark.parametrize("edit, field, message", [
    (('<joint name="LH_knee"', 'axis xyz="0 1 0"', 'axis xyz="1 0 0"'), "LH_knee", "must be"),
    (('<joint name="RH_knee"', 'axis xyz="0 1 0"', 'axis xyz="0 -1 0"'), "RH_knee",
     "turn the way"),
    (('<joint name="LF_hip_pitch"', 'axis xyz="0 1 0"', 'axis xyz="0 one 0"'),
     "LF_hip_pitch", "not three numbers"),
])
def test_a_robot_file_without_the_closed_form_legs_joints_is_refused(edit, field, message):
    text = bundled_urdf_path().read_text()
    anchor, old, new = edit
    start = text.index(anchor)
    end = text.index("</joint>", start)
    bad = text[:start] + text[start:end].replace(old, new) + text[end:]
    with pytest.raises(InputError) as err:
        joint_directions(bad, "bad.urdf")
    assert (err.value.source, err.value.field) == ("bad.urdf", field)
    assert message in err.value.message, err.value.message
    with pytest.raises(InputError) as err:
        joint_directions("<robot", "broken.urdf")
    assert err.value.field == "xml"


def test_each_knee_bends_to_the_side_its_sign_says():
    """Drake's kinematics of the robot file in use, at the closed-form IK of a standing
    pose: each knee lies behind the hip-foot line where KNEE_SIGN is -1, ahead where +1."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(urdf_path()))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    p_BF = p_BH + [[0.02, 0, -0.10], [0.02, 0, -0.10], [-0.02, 0, -0.10], [-0.02, 0, -0.10]]
    q, ok = legs_inverse_kinematics(p_BF)
    assert ok.all(), "a standing pose 10 cm under the hips is within reach"
    for name, angle in zip(JOINT_NAMES, q.ravel(), strict=True):
        plant.GetJointByName(name).set_angle(context, angle)
    for i, leg in enumerate(LEGS):
        p_knee = plant.GetBodyByName(f"{leg}_shank").EvalPoseInWorld(context).translation()
        p_foot = plant.GetFrameByName(f"{leg}_foot").CalcPoseInWorld(context).translation()
        np.testing.assert_allclose(p_foot, p_BF[i], atol=1e-9,
                                   err_msg=f"{leg}: Drake's foot is not at the IK's target")
        side = p_knee[0] - 0.5 * (p_BH[i, 0] + p_foot[0])
        assert np.sign(side) == KNEE_SIGN[i] and abs(side) > 0.01, \
            f"{leg}'s knee is {side * 100:+.1f} cm from the hip-foot line, sign {KNEE_SIGN[i]}"


@pytest.mark.integration
def test_the_knees_back_robot_walks_through_footdrake_urdf(tmp_path):
    """Every command follows $FOOTDRAKE_URDF: the closed-form legs match Drake's on the
    knees-back robot, and it walks flat ground under the nominal policy."""
    robot = tmp_path / "knees_back.urdf"
    made = subprocess.run([sys.executable, str(ROOT / "examples" / "knees_back_robot.py"),
                           "--out", str(robot)], capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    env = dict(os.environ, **{ROBOT_ENV: str(robot)})
    checks = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         str(ROOT / "tests" / "test_model.py"), str(ROOT / "tests" / "test_robot_file.py"),
         "-k", "mirror or inverts or limits or bends_to_the_side"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert checks.returncode == 0, checks.stdout[-3000:] + checks.stderr[-2000:]
    out = tmp_path / "walk.json"
    walk = subprocess.run([sys.executable, "-m", "footdrake", "walk", "--terrain", "flat",
                           "--policy", "nominal", "--max-sim-time", "4", "--json", str(out)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert walk.returncode == 0, walk.stderr
    record = json.loads(out.read_text())
    assert record["falls"] == 0 and record["distance_m"] > 0.1, \
        f"the knees-back robot should walk flat ground: {record}"


def test_a_bad_robot_file_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(hind_knees_back(bundled_urdf_path().read_text()).replace(
        '<joint name="LH_knee" type="revolute">', '<joint name="LH_kneecap" type="revolute">'))
    for path, words in ((tmp_path / "none.urdf", "No such file"), (bad, "LH_knee: missing")):
        env = dict(os.environ, **{ROBOT_ENV: str(path)})
        r = subprocess.run([sys.executable, "-m", "footdrake", "walk", "--terrain", "flat"],
                           capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert str(path) in r.stderr and words in r.stderr, r.stderr
