"""Crossing high steps at an angle (planning/crossing.py): the riser's normal and the
crossing heading on hand-made maps, the options that leave it off, and the planner's turn."""

import math
import re

import numpy as np
import pytest

from footdrake.errors import ConfigRangeError
from footdrake.gait.crawl import CrawlConfig, standing_feet_xy
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.crossing import (
    CrossConfig,
    corridor_cells,
    crossing_heading,
    riser_normal,
)
from footdrake.planning.heading import angle_difference, blocked_cells
from footdrake.planning.policy import NominalPolicy
from footdrake.planning.step_planner import (
    PlannerState,
    PlanningProblem,
    next_step,
    standing_plan,
)
from footdrake.sim.config import SimConfig
from footdrake.terrain.builtin import builtin_names, resolve_terrain
from footdrake.terrain.heightmap import HeightMap

ON = CrossConfig(step_height=0.045, angle=0.6)


def _step_map(height, normal_deg=0.0, offset=0.3, noise=0.0, seed=0):
    """A 4 x 4 m map rising by ``height`` where (x, y) . n > ``offset``, n at
    ``normal_deg`` from +x: a straight riser of any direction."""
    res = 0.01
    xs = np.arange(-2.0, 2.0, res)
    X, Y = np.meshgrid(xs, xs)
    n = np.radians(normal_deg)
    H = np.where(X * math.cos(n) + Y * math.sin(n) > offset, height, 0.0)
    H = H + np.random.default_rng(seed).normal(0.0, noise, H.shape)
    return HeightMap(np.array([-2.0, -2.0]), res, H)


@pytest.mark.parametrize("normal_deg", [0.0, 90.0, 45.0, -30.0])
def test_the_risers_normal_is_found_in_any_direction(normal_deg):
    hm = _step_map(0.06, normal_deg, noise=0.002)
    n = riser_normal(hm, blocked_cells(hm, 0.045))
    expected = np.radians(normal_deg)
    got = math.atan2(n[1], n[0])
    # Up the riser, to within 2 degrees over a noisy map.
    assert abs(angle_difference(got, expected)) < np.radians(2.0), \
        f"normal {math.degrees(got):.1f} deg for a riser facing {normal_deg} deg"


def test_the_corridor_runs_along_the_direction_from_behind_to_ahead():
    hm = _step_map(0.0)
    cells = corridor_cells(hm, np.zeros(2), 0.0, ON)
    inside = hm.cell_index(np.array([[0.34, 0.0], [-0.19, 0.14], [0.0, -0.14]])).astype(int)
    outside = hm.cell_index(np.array([[0.37, 0.0], [-0.22, 0.0], [0.0, 0.17]])).astype(int)
    assert cells[inside[:, 1], inside[:, 0]].all(), "points inside the corridor"
    assert not cells[outside[:, 1], outside[:, 0]].any(), "points past its ends and sides"


def test_a_riser_ahead_is_met_at_the_angle_on_the_side_the_robot_turns_to():
    hm = _step_map(0.06, noise=0.002)
    goal, here = np.array([1.5, 0.0]), np.zeros(2)
    assert crossing_heading(hm, goal, here, 0.0, ON) == pytest.approx(0.6, abs=0.03), \
        "head on, the goal straight across: the positive side"
    assert crossing_heading(hm, goal, here, -0.3, ON) == pytest.approx(-0.6, abs=0.03), \
        "turned right already: it keeps to the right"
    assert crossing_heading(hm, np.array([1.5, -0.3]), here, 0.05, ON) == \
        pytest.approx(-0.6, abs=0.03), "within side_hold of the normal: the goal's side"


def test_no_crossing_heading_where_none_is_needed():
    hm = _step_map(0.06)
    goal, here = np.array([1.5, 0.0]), np.zeros(2)
    assert crossing_heading(hm, goal, here, 0.0, CrossConfig()) is None, "off by default"
    assert crossing_heading(hm, goal, here, 0.0, None) is None
    assert crossing_heading(_step_map(0.04, noise=0.002), goal, here, 0.0, ON) is None, \
        "a riser lower than step_height is met head on"
    assert crossing_heading(_step_map(0.06, offset=0.6), goal, here, 0.0, ON) is None, \
        "a riser beyond `ahead` does not turn the robot yet"
    assert crossing_heading(hm, np.array([1.5, 1.5]), here, 0.0, ON) is None, \
        "a goal 45 degrees off the normal is already crossed at an angle"
    assert crossing_heading(hm, goal, np.array([0.6, 0.0]), 0.0, ON) is None, \
        "a riser more than `behind` behind the feet no longer holds the crossing"


def test_a_step_down_ahead_does_not_end_the_climb_of_the_step_up_behind():
    # A mesa whose 0.45 m top puts its step down in the corridor while the hind feet
    # (about 0.12 m behind the centroid) still climb the step up: only the riser that
    # rises toward the goal counts, so the crossing holds.
    res = 0.01
    xs = np.arange(-2.0, 2.0, res)
    X, _ = np.meshgrid(xs, xs)
    H = np.where((X > 0.0) & (X < 0.45), 0.06, 0.0)
    H = H + np.random.default_rng(0).normal(0.0, 0.002, H.shape)
    hm = HeightMap(np.array([-2.0, -2.0]), res, H)
    goal = np.array([1.6, 0.0])
    for x in (-0.3, 0.0, 0.1, 0.15, 0.2):
        assert crossing_heading(hm, goal, np.array([x, 0.0]), 0.6, ON) == \
            pytest.approx(0.6, abs=0.03), f"feet's centroid at x = {x} m: still climbing"
    assert crossing_heading(hm, goal, np.array([0.3, 0.0]), 0.6, ON) is None, \
        "past the step up, the step down ahead is met head on"


def test_bad_settings_name_the_field():
    with pytest.raises(ConfigRangeError, match="angle"):
        CrossConfig(angle=2.0)
    with pytest.raises(ConfigRangeError, match="half_width"):
        CrossConfig(half_width=0.0)


def test_the_planner_turns_toward_the_crossing_heading_only_when_asked():
    crawl = CrawlConfig()
    feet = np.c_[standing_feet_xy(np.zeros(2), 0.0, crawl), np.zeros(4)]
    ps = PlannerState(standing_plan(feet, np.array([0, 0, crawl.body_height]), np.zeros(3),
                                    0.0, 0.3))
    hm = _step_map(0.06)
    goal = np.array([1.5, 0.0])
    plain = PlanningProblem(hm, goal, crawl, CandidateConfig())
    crossing = PlanningProblem(hm, goal, crawl, CandidateConfig(), cross=ON)
    yaw_plain = next_step(ps, feet, NominalPolicy(), plain).plan.rpy_step[2]
    yaw_cross = next_step(ps, feet, NominalPolicy(), crossing).plan.rpy_step[2]
    assert abs(yaw_plain) < 1e-9, "without crossing the robot heads for the goal"
    assert angle_difference(yaw_cross, 0.0) == pytest.approx(plain.max_yaw_rate), \
        "with it the robot turns toward the crossing heading at the crawl's rate"
    walk = PlanningProblem.for_walk(SimConfig(cross=ON), hm, goal)
    assert walk.cross is not None and walk.cross.step_height == 0.045, \
        "SimConfig.cross reaches the planning problem"


def test_a_step_down_is_met_head_on():
    down = _step_map(-0.06, noise=0.002)  # the map falls by 6 cm past x = 0.3
    assert crossing_heading(down, np.array([1.5, 0.0]), np.zeros(2), 0.0, ON) is None
    n = riser_normal(down, blocked_cells(down, 0.045))
    assert n[0] == pytest.approx(-1.0, abs=0.01), "the normal points up the riser"


def test_the_built_in_terrains_have_no_riser_to_cross_so_their_walks_are_unchanged():
    # The paper's four and the step-like training families (not the rough set, nor the
    # height-knob families, whose obstacles are high by design), at the setting measured
    # in docs/robot-and-diagram.md.
    sim = SimConfig()
    for name in builtin_names():
        if name.startswith("rough") or re.match(r"^train_[a-z]+_[\d.]+cm_\d+$", name):
            continue
        for seed in [*range(10), *range(20, 25)]:  # the protocol's and the training runs'
            hm = sim.perception.perceive(resolve_terrain(name), seed)
            assert not blocked_cells(hm, ON.step_height).any(), \
                f"{name}, seed {seed}: a riser to cross would change the experiment's walks"
