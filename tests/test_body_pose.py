"""The optimised body pose (gait/body_pose.py, gait/body_pose_optimizer.py): its pure
parts with known answers, the program on a bare 8 cm step, and a walk that uses it."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from footdrake.gait.body_pose import (
    BodyPoseConfig,
    body_pose_error,
    inward_halfplanes,
    terrain_following_target,
)
from footdrake.gait.crawl import (
    CrawlConfig,
    body_pose_for_step,
    stance_triangle,
    support_margin,
    triangle_incenter,
)
from footdrake.robot.model import JOINT_LIMITS, JOINT_NAMES, LEGS, urdf_path
from footdrake.terrain.heightmap import HeightMap

STEP_X = 0.10
STEP_H = 0.08


def step_map(x_edge=STEP_X, height=STEP_H, res=0.005) -> HeightMap:
    """A perceived map of one step: ground below x_edge, ``height`` from it on."""
    xs = np.arange(-0.5, 0.8, res) + 0.5 * res
    ys = np.arange(-0.4, 0.4, res) + 0.5 * res
    H = np.where(xs[None, :] >= x_edge, height, 0.0) * np.ones((len(ys), 1))
    return HeightMap(np.array([-0.5, -0.4]), res, H)


def flat_map(height=0.0) -> HeightMap:
    return HeightMap(np.array([-1.0, -1.0]), 0.01, np.full((200, 200), height))


def test_terrain_following_target_on_flat_ground_is_level_at_body_height():
    z, rpy = terrain_following_target(flat_map(0.03), np.array([0.1, 0.2]), 0.4, 0.105,
                                      0.06, 0.35)
    assert z == pytest.approx(0.135, abs=1e-9), "flat: z* = ground + body height"
    np.testing.assert_allclose(rpy, [0.0, 0.0, 0.4], atol=1e-9,
                               err_msg="flat: level, at the given heading")


def test_terrain_following_target_rises_and_pitches_nose_up_before_a_step():
    # Front hips (x = +0.12) 4 cm short of the edge: the lookahead (6 cm) already sees it.
    z, rpy = terrain_following_target(step_map(), np.array([STEP_X - 0.16, 0.0]), 0.0,
                                      0.105, 0.06, 0.35)
    assert z > 0.105 + 0.01, f"the body rises before the step ({z:.3f} m)"
    assert rpy[1] < -0.05, f"pitch nose up (negative) before a step up, got {rpy[1]:.3f}"
    # Bounded tilt.
    _, rpy = terrain_following_target(step_map(height=0.5), np.array([STEP_X - 0.12, 0.0]),
                                      0.0, 0.105, 0.06, 0.2)
    assert abs(rpy[1]) <= 0.2 + 1e-12, "pitch bounded by max_tilt"


def test_inward_halfplanes_hold_exactly_inside_by_the_margin():
    tri = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]])
    for t in (tri, tri[::-1]):  # either orientation
        A, lb = inward_halfplanes(t, 0.02)
        rng = np.random.default_rng(0)
        p = rng.uniform(-0.1, 0.4, (500, 2))
        inside = (p @ A.T >= lb).all(1)
        margin = support_margin(p, np.broadcast_to(t, (500, 3, 2)))
        np.testing.assert_array_equal(inside, margin >= 0.02,
                                      err_msg="A p >= lb iff 2 cm inside the triangle")
    # A thin triangle: the margin is capped at 80 % of the inradius, so the incentre fits.
    thin = np.array([[0.0, 0.0], [0.3, 0.0], [0.15, 0.02]])
    A, lb = inward_halfplanes(thin, 0.05)
    center, r = triangle_incenter(thin)
    assert (A @ center >= lb).all() and (A @ center - lb).min() == pytest.approx(0.2 * r), \
        "the incentre satisfies the capped margin with 20 % of the inradius to spare"


def test_config_rejects_out_of_range_values():
    with pytest.raises(ValueError, match="com_margin"):
        BodyPoseConfig(com_margin=-0.01)


@pytest.fixture(scope="module")
def optimizer():
    from footdrake.gait.body_pose_optimizer import BodyPoseOptimizer

    return BodyPoseOptimizer(BodyPoseConfig(enabled=True))


def _plant_and_context():
    """A fresh plant of the model (floating base) and its context."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(urdf_path()))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    return plant, ctx


@pytest.mark.parametrize("leg", [2, 3])
def test_body_pose_on_an_8cm_step(optimizer, leg):
    """Front feet on top of an 8 cm step, hind feet on the ground, a hind leg about to
    swing: the feet stay on their footholds, the centre of mass inside the stance triangle
    by the margin, the joints within Table 1 less the margin, and every knee, shank and
    the body's bottom clear of the step (the true one: here the map is exact)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    cfg, crawl = optimizer.config, CrawlConfig()
    hm = step_map()
    p_WF = np.array([[0.20, 0.10, STEP_H], [0.17, -0.10, STEP_H], [-0.06, 0.10, 0.0],
                     [-0.09, -0.10, 0.0]])
    target = p_WF[leg] + np.array([0.09, 0.0, 0.0])
    p_g, rpy_g = body_pose_for_step(p_WF, leg, 0.0, crawl)
    pose = optimizer.solve(p_WF, leg, target, hm, p_g, rpy_g, crawl.body_height,
                           crawl.max_body_tilt)
    assert pose.success and pose.clear, f"{LEGS[leg]}: the program is feasible here"
    err = body_pose_error(pose, p_WF)
    assert err.max() < 1e-3, f"feet off their footholds by {err.max() * 1e3:.2f} mm"
    lim = JOINT_LIMITS.reshape(12, 2)
    slack = 1e-6
    assert (pose.q_joints >= lim[:, 0] + cfg.limits_margin - slack).all() and \
        (pose.q_joints <= lim[:, 1] - cfg.limits_margin + slack).all(), "joint limits"
    assert abs(pose.rpy_WB[2]) < 1e-6, "the heading is kept"
    # Centre of mass and clearance, from a plant of our own at the pose.
    plant, ctx = _plant_and_context()
    body = plant.GetBodyByName("body")
    plant.SetFreeBodyPose(ctx, body, RigidTransform(RollPitchYaw(pose.rpy_WB), pose.p_WB))
    for name, angle in zip(JOINT_NAMES, pose.q_joints, strict=True):
        plant.GetJointByName(name).set_angle(ctx, float(angle))
    com = plant.CalcCenterOfMassPositionInWorld(ctx)
    margin = float(support_margin(com[:2], stance_triangle(p_WF, leg)))
    assert margin >= cfg.com_margin - 1e-4, f"COM {margin * 100:.1f} cm inside the triangle"
    W = plant.world_frame()
    for part, p_F in (("thigh", [0, 0, -0.065]), ("shank", [0, 0, -0.0325])):
        for other in LEGS:
            frame = plant.GetBodyByName(f"{other}_{part}").body_frame()
            p = plant.CalcPointsPositions(ctx, frame, np.array(p_F, float).reshape(3, 1),
                                          W)[:, 0]
            ground = STEP_H if p[0] >= STEP_X - 0.015 else 0.0
            assert p[2] >= ground + 0.009, \
                f"{other} {part} point {np.round(p, 3)} in the step (ground {ground})"
    assert pose.p_WB[2] > p_g[2] - 0.02, "the body does not sink toward the step"


def test_walk_with_the_optimised_body_pose_on_flat_ground():
    """A few steps on flat ground with body_pose enabled: no fall, no collision, and the
    robot advances about as fast as the crawl's nominal speed."""
    from footdrake.sim.config import SimConfig
    from footdrake.sim.walk import WalkConfig, simulate_walk

    out = simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=0, max_sim_time=4.0,
                                   sim=SimConfig(body_pose=BodyPoseConfig(enabled=True))))
    r = out.record
    assert r["falls"] == 0 and r["collisions"] == 0, r
    speed = r["distance_m"] / (4.0 - SimConfig().settle_time)
    assert speed > 0.05, f"advances at {speed:.3f} m/s on flat ground"


@pytest.mark.integration
def test_walk_up_a_4cm_mesa_and_down_again_without_a_fall(tmp_path):
    """The 4 cm mesa of the training family (seed 1: one box across the whole width, 46 cm
    long), nominal footholds, with the optimised body pose: in walk seeds 0 and 1 the robot
    climbs onto it, walks it and steps down, and reaches the goal without a fall.  (At 6 cm
    it does not: docs/limitations.md.  Single walks are chaotic, so the test keeps to a
    height the robot crosses in every seed tried, 3 of 3 on this machine.)"""
    from footdrake.sim.config import SimConfig
    from footdrake.sim.walk import WalkConfig, simulate_walk
    from footdrake.terrain.families import generate_family_terrain
    from footdrake.terrain.io import save_terrain

    terrain = generate_family_terrain("mesa", 0.04, 1)
    (box,) = terrain.boxes
    assert box.top == pytest.approx(0.04) and box.size[1] >= 1.0, "one step across the width"
    path = tmp_path / "mesa.json"
    save_terrain(terrain, path)
    for seed in (0, 1):
        r = simulate_walk(WalkConfig(terrain=str(path), policy="nominal", seed=seed,
                                     sim=SimConfig(body_pose=BodyPoseConfig(enabled=True)))).record
        assert r["reached_goal"] and r["falls"] == 0, f"up and down the 4 cm mesa: {r}"
