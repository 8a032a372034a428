"""The lift-off gate (gait/liftoff.py): pure parts, the planner's update on a bare
context, and a short walk."""

import numpy as np
import pytest

from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.liftoff import (
    LiftoffConfig,
    center_of_mass,
    liftoff_ready,
    recentred_swing,
)
from footdrake.gait.plan import StepPlan, contact_allowed, swing_fraction
from footdrake.robot.model import LEGS

LF = LEGS.index("LF")
# A 20 cm square of feet: LF, RF, LH, RH.
SQUARE = np.array([[0.1, 0.1, 0.0], [0.1, -0.1, 0.0], [-0.1, 0.1, 0.0], [-0.1, -0.1, 0.0]])


def test_center_of_mass_is_the_mass_weighted_mean():
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    np.testing.assert_allclose(center_of_mass(p, [2.0, 1.0, 1.0]), [0.25, 0.5, 0.0])


def test_lift_off_needs_the_com_the_margin_inside_the_other_feet():
    # LF lifts: the triangle RF, LH, RH, right-angled with 20 cm legs; its incentre is
    # (0.2 + 0.2 - 0.283) / 2 = 5.86 cm from each edge.
    incentre = np.array([-0.0414, -0.0414, 0.1])
    assert liftoff_ready(incentre, SQUARE, LF, 0.058)
    assert not liftoff_ready(incentre, SQUARE, LF, 0.059), "beyond the inradius"
    # The square's centre lies on the diagonal RF-LH: on the edge, margin 0.
    centre = np.array([0.0, 0.0, 0.1])
    assert liftoff_ready(centre, SQUARE, LF, -1e-9) and not liftoff_ready(centre, SQUARE, LF, 0.01)
    assert not liftoff_ready([0.05, 0.05, 0.1], SQUARE, LF, 0.0), "over the lifting foot"


def test_a_recentred_swing_moves_the_body_then_lifts_one_period_later():
    crawl = CrawlConfig()
    z = np.zeros(3)
    # LF lifts over the triangle RF, LH, RH; the body holds its swing pose at the square's
    # centre, on the triangle's edge.
    plan = StepPlan(3, LF, 1.0, crawl.step_duration, SQUARE, np.array([0.2, 0.1, 0.0]),
                    np.array([0.0, 0.0, 0.1]), z, np.array([0.0, 0.0, 0.1]), z, 0.03)
    lift = plan.t_start + crawl.shift_duration
    p_WCom = np.array([0.0, 0.0, 0.09])
    later = recentred_swing(plan, lift, crawl.step_duration, p_WCom, SQUARE, 0.01)
    assert later.t_start == lift and later.t_end == pytest.approx(plan.t_end + crawl.step_duration)
    np.testing.assert_array_equal(later.p_WB_start, plan.p_WB_step)
    # The body moves by what brings the centre of mass 2 cm (twice the margin) inside,
    # along the edge's inward normal (-1, -1) / sqrt(2), its height kept.
    np.testing.assert_allclose(later.p_WB_step - plan.p_WB_step,
                               [-0.02 / np.sqrt(2), -0.02 / np.sqrt(2), 0.0], atol=1e-12)
    assert liftoff_ready(p_WCom + later.p_WB_step - plan.p_WB_step, SQUARE, LF, 0.0199)
    assert swing_fraction(plan, lift + 0.01, crawl) > 0
    assert swing_fraction(later, lift + 0.01, crawl) == -1.0, "the foot stays down"
    assert contact_allowed(later, lift + 0.1, crawl).all()
    assert swing_fraction(later, lift + crawl.step_duration + 0.01, crawl) == pytest.approx(
        swing_fraction(plan, lift + 0.01, crawl)), "the same swing, one period later"


def test_the_config_refuses_a_negative_number_of_waits():
    from footdrake.errors import ConfigRangeError

    with pytest.raises(ConfigRangeError, match="max_waits"):
        LiftoffConfig(max_waits=-1)


def _planner_on_a_bare_context(p_WB_offset):
    """A FootholdPlanner with the gate on, its body_poses fixed to the robot standing on
    flat ground with the body moved by ``p_WB_offset`` over fixed feet, and its plan
    swinging LF from t = 0; the context at that swing's lift-off instant."""
    from pydrake.multibody.plant import MultibodyPlant

    from footdrake.planning.planner_system import FootholdPlanner
    from footdrake.planning.policy import NominalPolicy
    from footdrake.planning.step_planner import PlannerState, PlanningProblem
    from footdrake.robot.kinematics import feet_in_body
    from footdrake.robot.model import legs_inverse_kinematics
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import AddQuadruped, StandingPose, set_robot_pose, standing_pose
    from footdrake.terrain.heightmap import HeightMap
    from footdrake.terrain.terrain import Terrain

    sim = SimConfig(liftoff=LiftoffConfig(enabled=True, margin=0.01, max_waits=1))
    plant = MultibodyPlant(0.002)
    model = AddQuadruped(plant, sim.plant)
    plant.Finalize()
    stand = standing_pose(Terrain("flat", (0.0, 0.0), (1.0, 0.0)), np.zeros(2),
                          0.0, sim)
    p_WB = stand.p_WB + p_WB_offset
    q, ok = legs_inverse_kinematics(feet_in_body(stand.p_WF, p_WB, stand.rpy_WB))
    assert ok.all()
    plant_context = plant.CreateDefaultContext()
    set_robot_pose(plant, plant_context, model,
                   StandingPose(p_WB, stand.rpy_WB, stand.p_WF, q.reshape(12)))
    crawl = sim.crawl
    z = np.zeros(3)
    plan = StepPlan(1, LF, 0.0, crawl.step_duration, stand.p_WF, stand.p_WF[LF] + [0.1, 0, 0],
                    p_WB, z, p_WB, z, 0.03)
    hm = HeightMap(np.array([-1.0, -1.0]), 0.01, np.zeros((300, 300)))
    planner = FootholdPlanner(plant, model, NominalPolicy(),
                              PlanningProblem(hm, np.array([1.0, 0.0]), crawl, sim.candidates),
                              PlannerState(plan), crawl.step_duration, 0.0, sim.liftoff)
    context = planner.CreateDefaultContext()
    planner.body_poses_input.FixValue(
        context, plant.get_body_poses_output_port().Eval(plant_context))
    context.SetTime(crawl.shift_duration)
    return planner, context, plan, plant.CalcCenterOfMassPositionInWorld(plant_context)


@pytest.mark.parametrize("offset, waits", [([0.0, 0.0, 0.0], 1), ([-0.04, -0.03, 0.0], 0)])
def test_the_planner_holds_the_foot_only_while_the_com_is_outside(offset, waits):
    planner, context, plan, p_WCom = _planner_on_a_bare_context(np.array(offset))
    com = planner.measured_com(context)
    np.testing.assert_allclose(com, p_WCom, atol=1e-12,
                               err_msg="the planner's centre of mass is not the plant's")
    planner.UpdateLiftoff(context, context.get_mutable_state())
    ps = planner.get_planner_state(context)
    assert ps.liftoff_waits == waits, f"COM at {com}: {ps.liftoff_waits} waits, not {waits}"
    # Each wait ends the step one step period later (the planner's, here the plan's own
    # duration), and moves the body.
    assert ps.plan.t_end == pytest.approx(plan.t_end * (1 + waits)), ps.plan.t_end
    assert (ps.plan.p_WB_step[:2] != plan.p_WB_step[:2]).any() == bool(waits)
    # At most max_waits (1): the next lift-off instant lets the foot go.
    context.SetTime(context.get_time() + plan.duration)
    planner.UpdateLiftoff(context, context.get_mutable_state())
    assert planner.get_planner_state(context).liftoff_waits == waits


def test_a_walk_with_the_gate_stays_up_on_flat_ground():
    from footdrake.sim.config import SimConfig
    from footdrake.sim.walk import WalkConfig, simulate_walk

    r = simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=0, max_sim_time=4.0,
                                 sim=SimConfig(liftoff=LiftoffConfig(enabled=True)))).record
    assert r["falls"] == 0 and r["collisions"] == 0, r
    assert r["distance_m"] > 0.1, f"walks on: {r['distance_m']} m in 4 s"
