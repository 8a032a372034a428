"""Drake InverseKinematics (FootIKSolver) against the closed-form leg solution."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from footdrake.control.ik_system import FootIKSolver
from footdrake.robot.kinematics import rpy_to_matrix
from footdrake.robot.model import (
    FOOT_FRAMES,
    FOOT_RADIUS,
    JOINT_NAMES,
    legs_inverse_kinematics,
    p_BH,
    urdf_path,
)


@pytest.fixture(scope="module")
def solver():
    return FootIKSolver()


def _fk_world(q, p_WB, rpy):
    """Foot-sphere centres from a full plant, independently of the solver's model."""
    from pydrake.math import RigidTransform, RollPitchYaw

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(urdf_path()))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    plant.SetFreeBodyPose(ctx, plant.GetBodyByName("body"),
                          RigidTransform(RollPitchYaw(rpy), p_WB))
    for n, a in zip(JOINT_NAMES, q, strict=True):
        plant.GetJointByName(n).set_angle(ctx, a)
    return np.array([plant.GetFrameByName(f).CalcPoseInWorld(ctx).translation()
                     for f in FOOT_FRAMES])


def test_drake_ik_reaches_targets_and_agrees_with_closed_form(solver):
    rng = np.random.default_rng(1)
    tested = 0
    while tested < 10:
        p_WB = np.array([0.3, -0.1, 0.105]) + rng.uniform(-0.01, 0.01, 3)
        rpy = rng.uniform(-0.1, 0.1, 3)
        p_WF = np.c_[(p_BH[:, :2] + rng.uniform(-0.03, 0.03, (4, 2))) @ rpy_to_matrix(
            [0, 0, rpy[2]])[:2, :2].T + p_WB[:2], rng.uniform(0.0, 0.02, 4)]
        R = rpy_to_matrix(rpy)
        q_cf, ok_cf = legs_inverse_kinematics((p_WF + [0, 0, FOOT_RADIUS] - p_WB) @ R, 0.05)
        if not ok_cf.all():
            continue  # only targets the closed form calls reachable
        tested += 1
        q, ok = solver.solve(p_WB, rpy, p_WF)
        assert ok, "IK failed on reachable targets"
        reached = _fk_world(q, p_WB, rpy) - [0, 0, FOOT_RADIUS]
        assert np.abs(reached - p_WF).max() < 1e-3, "Drake IK missed a foot target by > 1 mm"
        assert np.abs(q - q_cf.ravel()).max() < 0.005, "Drake IK disagrees with closed form"


def test_ik_reports_failure_for_unreachable_target(solver):
    p_WB = np.array([0.0, 0.0, 0.105])
    p_WF = np.c_[p_BH[:, :2], np.zeros(4)]
    p_WF[0] = [0.4, 0.3, 0.0]  # 30 cm from the LF hip
    _, ok = solver.solve(p_WB, np.zeros(3), p_WF)
    assert not ok, "a target 30 cm away cannot be reached by a 13 cm leg"


def test_nlopt_and_snopt_agree_and_both_reject_an_unreachable_foot(solver):
    # The default solver (NLopt) and SNOPT return the same angles on reachable targets,
    # and both report failure on a foot 30 cm below its hip (beyond the 13 cm leg).
    snopt = FootIKSolver(solver="snopt")
    rng = np.random.default_rng(2)
    p_WB = np.array([0.0, 0.0, 0.105])
    for _ in range(5):
        rpy = rng.uniform(-0.05, 0.05, 3)
        p_WF = np.c_[p_BH[:, :2] + rng.uniform(-0.02, 0.02, (4, 2)), np.zeros(4)]
        q_n, ok_n = solver.solve(p_WB, rpy, p_WF)
        q_s, ok_s = snopt.solve(p_WB, rpy, p_WF)
        assert ok_n and ok_s, "a solver failed on a reachable stance"
        assert np.abs(q_n - q_s).max() < 1e-4, "NLopt and SNOPT disagree on a reachable target"
    far = np.c_[p_BH[:, :2], np.full(4, -0.2)]
    assert not solver.solve(p_WB, np.zeros(3), far)[1], "NLopt claims an unreachable foot"
    assert not snopt.solve(p_WB, np.zeros(3), far)[1], "SNOPT claims an unreachable foot"
    with pytest.raises(ValueError, match="IK solver"):
        FootIKSolver(solver="ipopt-typo")
