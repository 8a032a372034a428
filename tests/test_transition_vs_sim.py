"""The transition model F(s, a) against the simulator (issue: predicted body position after
a step within a few cm of the simulated one)."""

import numpy as np
from pydrake.systems.analysis import Simulator

from footdrake.planning.policy import NominalPolicy
from footdrake.sim.config import SimConfig
from footdrake.sim.diagram import MakeWalkDiagram, set_walk_pose, standing_pose
from footdrake.sim.walk import body_xy
from footdrake.terrain.builtin import get_builtin


def test_predicted_body_position_matches_the_simulation():
    cfg = SimConfig()
    terrain = get_builtin("train_stairs_1")  # steps, so height and tilt matter too
    xy0 = np.array([0.3, 0.0])  # close to the first step
    pose = standing_pose(terrain, xy0, 0.0, cfg)
    walk = MakeWalkDiagram(cfg, terrain, NominalPolicy(), cfg.perception.perceive(terrain, 0),
                           np.array(terrain.goal), pose)
    sim = Simulator(walk.diagram)
    ctx = sim.get_mutable_context()
    set_walk_pose(walk, ctx, pose)
    planner_ctx = walk.planner.GetMyContextFromRoot(ctx)
    crawl = cfg.crawl
    errors = []
    t = cfg.settle_time + 1e-3
    for _ in range(10):
        sim.AdvanceTo(t)
        plan = walk.planner.get_planner_state(planner_ctx).plan
        # F(s, a) puts the body at plan.p_WB_step for this swing (the previous step's
        # prediction of where the body goes); read it at the end of the shift.
        sim.AdvanceTo(plan.t_start + crawl.shift_duration)
        measured = body_xy(walk, ctx)
        errors.append(np.linalg.norm(measured - plan.p_WB_step))
        t = plan.t_end + 1e-3
    errors = np.array(errors)
    assert errors.max() < 0.03, f"body off its predicted position by up to {errors.max():.3f} m"
    assert np.median(errors) < 0.015, f"median prediction error {np.median(errors):.3f} m"

