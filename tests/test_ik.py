"""Drake InverseKinematics (FootIKSolver) against the closed-form leg solution."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from footdrake.control.ik_system import FootIK, FootIKSolver
from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.knots import knot_targets
from footdrake.gait.plan import StepPlan, gait_targets
from footdrake.planning.step_planner import standing_plan
from footdrake.robot.kinematics import feet_in_body, nearest_leg_angles, rpy_to_matrix
from footdrake.robot.model import (
    FOOT_FRAMES,
    FOOT_RADIUS,
    JOINT_LIMITS,
    JOINT_NAMES,
    SHANK_LENGTH,
    THIGH_LENGTH,
    leg_forward_kinematics,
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


def test_feasible_guess_is_returned_without_a_solve_and_equals_the_solver():
    # Where the closed-form angles meet every constraint they are the program's optimum
    # (zero cost): solve() returns them without calling the solver, and the solver,
    # called anyway, returns the same angles.
    solver = FootIKSolver()
    p_WB = np.array([0.0, 0.0, 0.105])
    rng = np.random.default_rng(3)
    for _ in range(5):
        rpy = rng.uniform(-0.05, 0.05, 3)
        p_WF = np.c_[p_BH[:, :2] + rng.uniform(-0.02, 0.02, (4, 2)), np.zeros(4)]
        guesses = solver.feasible_guesses
        q, ok = solver.solve(p_WB, rpy, p_WF)
        assert ok and solver.feasible_guesses == guesses + 1, \
            "a feasible guess still called the solver"
        q_solved, ok_solved = solver.solve(p_WB, rpy, p_WF, always_solve=True)
        assert ok_solved and solver.feasible_guesses == guesses + 1
        assert np.abs(q - q_solved).max() < 1e-9, \
            f"the solver moved a feasible guess by {np.abs(q - q_solved).max():.2e} rad"
    assert solver.feasible_guesses == 5
    # A foot past a joint limit's reach makes the guess infeasible: the solver runs.
    far = np.c_[p_BH[:, :2], np.zeros(4)]
    far[0] = [0.4, 0.3, 0.0]
    assert not solver.solve(p_WB, np.zeros(3), far)[1]
    assert solver.feasible_guesses == 5, "an infeasible guess skipped the solver"
    assert len(solver.solve_times) == 11, "every solve() is timed"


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


def _standing_feet(p_WB):
    """Feet under the hips, on the ground below a body at p_WB (no rotation)."""
    return np.c_[p_BH[:, :2] + p_WB[:2], np.zeros(4)]


def test_nearest_leg_angles_are_exact_in_reach_and_best_effort_beyond_it():
    p_WB = np.array([0.0, 0.0, 0.105])
    p_WF = _standing_feet(p_WB)
    p_WF[0] += [0.02, 0.01, 0.0]
    p_BF = feet_in_body(p_WF, p_WB, np.zeros(3))
    q_cf, ok = legs_inverse_kinematics(p_BF)
    assert ok.all(), "the test stance should be reachable"
    assert np.array_equal(nearest_leg_angles(p_BF), q_cf), \
        "in reach, the fallback must be the closed-form solution itself"
    # LF's target 25 cm below its hip, straight down: beyond the 13 cm leg.  The leg
    # stretches toward it; the other three keep their exact solutions.
    far = p_BF.copy()
    far[0] = p_BH[0] + [0.0, 0.0, -0.25]
    q = nearest_leg_angles(far)
    assert np.array_equal(q[1:], q_cf[1:]), "the legs in reach must not move"
    foot = leg_forward_kinematics(q[0], 0)
    assert np.linalg.norm(foot) == pytest.approx(THIGH_LENGTH + SHANK_LENGTH, abs=1e-9), \
        "a leg reaching for a target beyond its length should be fully stretched"
    assert np.linalg.norm(foot - [0.0, 0.0, -0.25]) == pytest.approx(0.25 - 0.13, abs=1e-9), \
        "the stretched leg should point straight at the target"
    # A target far out sideways asks for more hip roll than Table 1 allows: clamped.
    side = p_BF.copy()
    side[0] = p_BH[0] + [0.0, 0.09, -0.06]
    q = nearest_leg_angles(side)
    assert not legs_inverse_kinematics(side)[1][0], "this target should be past a limit"
    assert (q >= JOINT_LIMITS[..., 0]).all() and (q <= JOINT_LIMITS[..., 1]).all(), \
        "the fallback's angles must stay inside Table 1's limits"
    assert q[0, 0] == JOINT_LIMITS[0, 0, 1], "LF's hip roll should sit at its limit"


@pytest.mark.parametrize("fallback", FootIK.FALLBACKS)
def test_foot_ik_where_ik_fails_moves_by_its_fallback(fallback):
    # FootIK on a bare context with fixed inputs: the body standing, LF's target 30 cm
    # out of reach, the command at the closed-form solution of the standing stance.
    ik = FootIK(period=0.04, plant_time_step=0.002, fallback=fallback)
    context = ik.CreateDefaultContext()
    p_WB = np.array([0.0, 0.0, 0.105])
    feet = _standing_feet(p_WB)
    q_now = legs_inverse_kinematics(feet_in_body(feet, p_WB, np.zeros(3)))[0].reshape(12)
    targets = feet.copy()
    targets[0] = [0.4, 0.3, 0.0]
    targets[3] += [0.02, 0.0, 0.0]  # RH moves 2 cm forward, well within reach
    # A standing plan holds the targets at every knot.
    ik.knot_targets_input.FixValue(context, knot_targets(
        standing_plan(targets, p_WB, np.zeros(3), 0.0, 1.0), CrawlConfig(), 0.04, 0.04))
    ik.joint_positions_input.FixValue(context, q_now)
    v = ik.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector()
    assert ik.failures == 1, "an unreachable foot is an IK failure and must be counted"
    q_at_knot = q_now + v * (0.04 - 0.002)
    if fallback == "hold":
        assert np.abs(v).max() == 0.0, "'hold' keeps every joint still where IK fails"
        return
    expected = nearest_leg_angles(feet_in_body(targets, p_WB, np.zeros(3))).reshape(12)
    assert np.abs(q_at_knot - expected).max() < 1e-12, \
        "'nearest' must carry the command to nearest_leg_angles by the next knot"
    rh = leg_forward_kinematics(q_at_knot[9:].reshape(3), 3) + p_BH[3] + p_WB
    assert np.abs(rh - FOOT_RADIUS * np.array([0, 0, 1]) - targets[3]).max() < 1e-9, \
        "a leg in reach must still follow its target where another leg's IK fails"
    lf_before = leg_forward_kinematics(q_now[:3], 0) + p_BH[0]
    lf_after = leg_forward_kinematics(q_at_knot[:3], 0) + p_BH[0]
    target_B = targets[0] + [0, 0, FOOT_RADIUS] - p_WB
    assert np.linalg.norm(lf_after - target_B) < np.linalg.norm(lf_before - target_B) - 0.01, \
        "the unreachable foot should move toward its target, not stay put"


def test_foot_ik_rejects_an_unknown_fallback():
    with pytest.raises(ValueError, match="IK fallback"):
        FootIK(fallback="freeze")


def test_foot_ik_solves_a_plans_knots_once_and_as_each_knot_alone_would():
    # A swing plan: FootIK's updates at its knots, in turn, against FootIKSolver on each
    # knot's targets alone (the per-knot IK the batch replaces).
    p_WB = np.array([0.0, 0.0, 0.105])
    feet = _standing_feet(p_WB)
    crawl = CrawlConfig()
    target = feet[0] + [0.06, 0.0, 0.02]
    plan = StepPlan(1, 0, 0.2, crawl.step_duration, feet, target, p_WB, np.zeros(3),
                    p_WB + [0.01, -0.01, 0.0], np.zeros(3), 0.05)
    table = knot_targets(plan, crawl, 0.04, 0.04)
    ik = FootIK(period=0.04, plant_time_step=0.002)
    context = ik.CreateDefaultContext()
    ik.knot_targets_input.FixValue(context, table)
    q_now = legs_inverse_kinematics(feet_in_body(feet, p_WB, np.zeros(3)))[0].reshape(12)
    ik.joint_positions_input.FixValue(context, q_now)
    alone = FootIKSolver()
    knots = [k * 0.04 for k in range(5, 17)]  # 0.2 s to 0.64 s: the whole step
    for t in knots:
        context.SetTime(t)
        v = ik.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector()
        g = gait_targets(plan, t + 0.04, crawl)
        q_alone, ok = alone.solve(g.p_WB, g.rpy_WB, g.p_WF)
        assert ok, f"the test plan's targets should be reachable (t = {t})"
        assert np.abs(q_now + v * (0.04 - 0.002) - q_alone).max() < 1e-12, \
            f"the knot at t = {t} must carry the command to its own IK solution"
    assert len(ik.solver.solve_times) == len(table.targets), \
        "every knot of the plan is solved once, in one batch, however many updates read it"
    # A knot time off the table's grid is solved on the spot.
    context.SetTime(0.43)
    ik.EvalUniquePeriodicDiscreteUpdate(context)
    assert len(ik.solver.solve_times) == len(table.targets) + 1


def test_knot_targets_match_the_plan_at_every_knot_bit_for_bit():
    crawl = CrawlConfig()
    feet = _standing_feet(np.zeros(3))
    plan = StepPlan(3, 2, 1.0, crawl.step_duration, feet, feet[2] + [0.05, 0.01, 0.03],
                    np.array([0.0, 0.0, 0.1]), np.zeros(3), np.array([0.02, 0.0, 0.1]),
                    np.array([0.0, 0.05, 0.0]), 0.06)
    table = knot_targets(plan, crawl, 0.04, 0.04)
    k_first, k_last = table.k_first, table.k_first + len(table.targets) - 1
    assert k_first * 0.04 < plan.t_start and k_last * 0.04 > plan.t_end, \
        "the table must cover every knot from the plan's start to its end"
    for k in range(k_first - 3, k_last + 4):
        t = 0.0 + k * 0.04  # how Drake times a periodic event with no offset
        want = gait_targets(plan, t + 0.04, crawl)
        got = table.at(t)
        assert (table.index(t) is not None) == (k_first <= k <= k_last)
        for name in ("p_WB", "rpy_WB", "p_WF", "contact_allowed"):
            assert np.array_equal(getattr(got, name), getattr(want, name)), \
                f"{name} at knot {k} differs from the plan's own targets"
    assert table.index(1.02) is None, "a time between knots is not a knot"
