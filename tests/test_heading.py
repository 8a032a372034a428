"""Heading around steps too high to climb (planning/heading.py): the blocked layer and the
way to the goal on hand-made maps, the built-in terrains left alone, and the planner's
turn."""

import re

import numpy as np
import pytest

from footdrake.gait.crawl import CrawlConfig, standing_feet_xy
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.heading import (
    AvoidConfig,
    avoiding_heading,
    blocked_cells,
    distance_to_goal,
)
from footdrake.planning.policy import NominalPolicy
from footdrake.planning.step_planner import (
    PlannerState,
    PlanningProblem,
    angle_difference,
    next_step,
    standing_plan,
)
from footdrake.sim.config import SimConfig
from footdrake.terrain.builtin import builtin_names, resolve_terrain
from footdrake.terrain.heightmap import HeightMap
from footdrake.terrain.terrain import Box, Terrain


def _box_ahead(height, y=0.0, width=0.3, length=0.3, x=0.555):
    """Flat ground with one box of ``height`` centred (x, y) ahead of a robot at the
    origin facing the goal at (2, 0)."""
    return Terrain("box", (0, 0), (2, 0), (Box((x, y, height / 2), (length, width, height)),))


def _walled_in_goal():
    """A 6 cm wall all around the goal at (2, 0), 0.3 m from it: no way in."""
    walls = (Box((2.0, 0.3, 0.03), (0.64, 0.04, 0.06)), Box((2.0, -0.3, 0.03), (0.64, 0.04, 0.06)),
             Box((1.7, 0.0, 0.03), (0.04, 0.64, 0.06)), Box((2.3, 0.0, 0.03), (0.04, 0.64, 0.06)))
    return HeightMap.from_terrain(Terrain("walled", (0, 0), (2, 0), walls))


def test_a_step_too_high_blocks_the_cells_on_both_sides_of_its_edge():
    hm = HeightMap.from_terrain(_box_ahead(0.06))
    blocked = blocked_cells(hm, 0.05)
    ix, iy = hm.cell_index(np.array([[0.40, 0.0], [0.41, 0.0], [0.55, 0.0], [0.30, 0.0]])) \
        .astype(int).T
    assert blocked[iy, ix].tolist() == [True, True, False, False], \
        "the cells either side of the box's near edge are blocked, its top and the ground not"
    low = HeightMap.from_terrain(_box_ahead(0.04), noise_std=0.002, seed=3)
    assert not blocked_cells(low, 0.05).any(), "a noisy 4 cm step must not look 5 cm high"
    assert blocked_cells(hm, 0.05) is blocked, "the layer is computed once per map"


def test_the_built_in_terrains_have_no_step_too_high_so_their_walks_are_unchanged():
    # The paper's four and the step-like training families (not the rough set, nor the
    # height-knob families, whose obstacles are high by design).
    sim = SimConfig()
    for name in builtin_names():
        if name.startswith("rough") or re.match(r"^train_[a-z]+_[\d.]+cm_\d+$", name):
            continue
        for seed in range(5):
            hm = sim.perception.perceive(resolve_terrain(name), seed)
            assert not blocked_cells(hm, sim.avoid.step_height).any(), \
                f"{name}, seed {seed}: a blocked cell would change the experiment's walks"


def test_the_way_to_the_goal_goes_around_a_box_or_is_gone_behind_a_wall():
    hm = HeightMap.from_terrain(_box_ahead(0.06))
    cfg = AvoidConfig()
    goal = np.array([2.0, 0.0])
    dist = distance_to_goal(hm, goal, cfg)
    (ix, iy), (gx, gy) = hm.cell_index(np.array([[0.0, 0.0], [2.0, 0.0]])).astype(int)
    assert dist[gy, gx] == 0.0
    straight = 2.0
    assert straight + 0.05 < dist[iy, ix] < straight + 0.5, \
        f"the way from the start must go around the box: {dist[iy, ix]:.3f} m"
    bx, by = hm.cell_index(np.array([[0.55, 0.0]])).astype(int)[0]
    assert np.isinf(dist[by, bx]), "the box's top is cut off by its own edges"
    assert np.isinf(distance_to_goal(_walled_in_goal(), goal, cfg)[iy, ix]), \
        "no way through a wall all around the goal"


def test_the_heading_around_a_box():
    hm = HeightMap.from_terrain(_box_ahead(0.06))
    cfg = AvoidConfig()
    here, goal = np.zeros(2), np.array([2.0, 0.0])
    left = avoiding_heading(hm, goal, here, 0.05, cfg)
    right = avoiding_heading(hm, goal, here, -0.05, cfg)
    assert left is not None and right is not None
    assert left == pytest.approx(-right) and 0.1 < left <= cfg.max_offset, (left, right)
    off_centre = HeightMap.from_terrain(_box_ahead(0.06, y=-0.05))
    assert avoiding_heading(off_centre, goal, here, -0.05, cfg) > 0, \
        "around the box's nearer side, even against the way the robot turns"
    # Nothing to avoid, avoidance off, the box behind, or no way around.
    assert avoiding_heading(HeightMap.from_terrain(Terrain("flat", (0, 0), (2, 0))), goal,
                            here, 0.0, cfg) is None
    assert avoiding_heading(hm, goal, here, 0.0, AvoidConfig(step_height=0.0)) is None
    assert avoiding_heading(hm, goal, here, 0.0, None) is None
    assert avoiding_heading(hm, goal, np.array([1.0, 0.0]), 0.0, cfg) is None
    assert avoiding_heading(_walled_in_goal(), goal, here, 0.0, cfg) is None, \
        "with no way to the goal the robot heads for it, as without avoidance"


def test_the_planner_turns_away_from_a_box_ahead_only_with_avoidance():
    crawl = CrawlConfig()
    feet = np.c_[standing_feet_xy(np.zeros(2), 0.0, crawl), np.zeros(4)]
    ps = PlannerState(standing_plan(feet, np.array([0, 0, crawl.body_height]), np.zeros(3),
                                    0.0, 0.3))
    hm = HeightMap.from_terrain(_box_ahead(0.06, y=-0.05))
    goal = np.array([2.0, 0.0])
    plain = PlanningProblem(hm, goal, crawl, CandidateConfig())
    avoiding = PlanningProblem(hm, goal, crawl, CandidateConfig(), avoid=AvoidConfig())
    yaw_plain = next_step(ps, feet, NominalPolicy(), plain).plan.rpy_step[2]
    yaw_avoid = next_step(ps, feet, NominalPolicy(), avoiding).plan.rpy_step[2]
    assert abs(yaw_plain) < 1e-9, "without avoidance the robot heads for the goal"
    assert angle_difference(yaw_avoid, 0.0) == pytest.approx(plain.max_yaw_rate), \
        "with it the robot turns left, around the box's nearer side, at the crawl's rate"
