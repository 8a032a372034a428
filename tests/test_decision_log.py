"""The decision log and its drawing in recordings: pure functions with known answers, the
planner's update with the log on and off, and a short recorded walk."""

import numpy as np
import pytest

from footdrake.gait.crawl import CrawlConfig, standing_feet_xy
from footdrake.learning.model import default_model_path, load_model
from footdrake.learning.policies import ValueFunctionPolicy
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.decision_log import Decision, policy_scores
from footdrake.planning.policy import NominalPolicy, PolicyChoiceError
from footdrake.planning.step_planner import (
    PlannerState,
    PlanningProblem,
    next_step,
    standing_plan,
)
from footdrake.sim.recording import (
    UNREACHABLE_RGB,
    UNSCORED_RGB,
    decision_frames,
    decision_path,
    draw_decisions,
    score_colors,
)
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.builtin import resolve_terrain
from footdrake.terrain.heightmap import HeightMap


def test_score_colors_run_from_red_to_green_over_the_reachable_candidates():
    scores = np.array([0.0, 1.0, 2.0, 5.0, np.nan])
    reachable = np.array([True, True, True, False, True])
    rgb = score_colors(scores, reachable)
    assert rgb.dtype == np.uint8 and rgb.shape == (5, 3)
    assert rgb[0].tolist() == [255, 0, 40], "the lowest reachable score is red"
    assert rgb[1].tolist() == [255, 255, 40], "half way is yellow"
    assert rgb[2].tolist() == [0, 255, 40], "the highest reachable score is green"
    assert rgb[3].tolist() == list(UNREACHABLE_RGB), \
        "an unreachable candidate is grey, and its score (the highest) sets no scale"
    assert rgb[4].tolist() == list(UNSCORED_RGB), "a reachable candidate without a score"
    assert score_colors(None, reachable)[0].tolist() == list(UNSCORED_RGB)
    same = score_colors(np.array([3.0, 3.0]), np.array([True, True]))
    assert same.tolist() == [[0, 255, 40]] * 2, "equal scores are all the best"


class _Fixed:
    name = "fixed"

    def __init__(self, values):
        self.values = values

    def scores(self, state, candidates, height_map, goal_xy):
        return self.values

    def choose(self, state, candidates, height_map, goal_xy):
        return 0


def _problem(terrain="terrain1"):
    t = resolve_terrain(terrain)
    cfg = CrawlConfig()
    start = np.asarray(t.start, float)
    feet = np.c_[standing_feet_xy(start, 0.0, cfg), np.zeros(4)]
    hm = HeightMap.from_terrain(t)
    problem = PlanningProblem(hm, np.asarray(t.goal, float), cfg, CandidateConfig())
    body = np.array([start[0], start[1], cfg.body_height])
    return PlannerState(standing_plan(feet, body, np.zeros(3), 0.0, 0.3)), feet, problem


def test_policy_scores_are_none_without_a_scores_method_and_nan_where_ruled_out():
    ps, feet, problem = _problem()
    from footdrake.planning.candidates import make_candidates
    from footdrake.planning.transition import initial_state

    s = initial_state(feet, 0.0, problem.crawl, 2)
    c = make_candidates(s, problem.height_map, problem.crawl)
    n = len(c)

    class NoScores:
        name = "none"

    assert policy_scores(NoScores(), s, c, problem.height_map, problem.goal_xy) is None
    v = np.arange(n, dtype=float)
    v[3] = -np.inf
    got = policy_scores(_Fixed(v), s, c, problem.height_map, problem.goal_xy)
    assert np.isnan(got[3]) and np.array_equal(np.delete(got, 3), np.delete(v, 3)), \
        "a ruled-out (infinite) score must become nan, the others stay"
    with pytest.raises(PolicyChoiceError, match=r"scores\(\) returned 2 values; expected"):
        policy_scores(_Fixed(np.zeros(2)), s, c, problem.height_map, problem.goal_xy)
    with pytest.raises(PolicyChoiceError, match=r"returned str; expected \d+ numbers"):
        policy_scores(_Fixed("best"), s, c, problem.height_map, problem.goal_xy)


@pytest.mark.parametrize("make_policy", [
    NominalPolicy,
    lambda: ValueFunctionPolicy(load_model(default_model_path()), "proposed"),
], ids=["nominal", "proposed"])
def test_the_log_records_the_choice_as_the_argmax_of_its_scores_and_changes_nothing(
        make_policy):
    ps, feet, problem = _problem()
    policy = make_policy()
    plain = next_step(ps, feet, policy, problem)
    log = []
    logged = next_step(ps, feet, policy, problem, decisions=log)
    assert np.array_equal(plain.plan.p_WF_target, logged.plan.p_WF_target) and \
        plain.plan.candidate_index == logged.plan.candidate_index, \
        "keeping the log must not change the decision"
    assert len(log) == 1 and isinstance(log[0], Decision)
    d = log[0]
    assert d.chosen == logged.plan.candidate_index and d.leg == logged.plan.swing_leg
    assert d.t_start == pytest.approx(logged.plan.t_start)
    assert d.t_end == pytest.approx(logged.plan.t_end)
    assert d.scores is not None and d.reachable[d.chosen]
    best = np.nanmax(np.where(d.reachable, d.scores, np.nan))
    assert d.scores[d.chosen] == pytest.approx(best, abs=1e-12), \
        "the chosen candidate must have the highest score among the reachable ones"


def test_each_decision_shows_while_its_step_lasts_until_the_next_one():
    p = np.zeros((1, 3))
    steps = [Decision(0.3, 0.44, 2, p, np.ones(1, bool), 0),
             Decision(0.5, 0.44, 0, p, np.ones(1, bool), 0),   # after a re-placement
             Decision(2.0, 0.44, 3, p, np.ones(1, bool), 0)]
    frames = decision_frames(steps, lambda t: int(round(100 * t)))
    assert frames == [(30, 50), (50, 94), (200, 244)], \
        "a step cut short by the next decision must hide when that one shows"
    assert decision_frames([Decision(0.0, 0.001, 0, p, np.ones(1, bool), 0)],
                           lambda t: int(round(100 * t))) == [(1, 2)], \
        "frame 0 hides every decision, and each shows for at least one frame"


def test_draw_decisions_adds_each_step_to_the_scene():
    from pydrake.geometry import MeshcatAnimation

    from footdrake.sim.recording import new_meshcat

    p = np.c_[np.linspace(0, 0.1, 5), np.zeros(5), np.zeros(5)]
    decisions = [Decision(0.3, 0.44, 2, p, np.ones(5, bool), 1, np.arange(5.0)),
                 Decision(0.74, 0.44, 0, p, np.ones(5, bool), 4, None)]
    meshcat, animation = new_meshcat(), MeshcatAnimation(32.0)
    draw_decisions(meshcat, animation, decisions)
    for i in range(2):
        for part in ("candidates", "chosen"):
            assert meshcat.HasPath(f"{decision_path(i)}/{part}"), f"decision {i} {part}"
    assert not meshcat.HasPath(decision_path(2))


def test_a_recorded_walk_keeps_its_decisions_and_walks_the_same(tmp_path):
    config = WalkConfig(terrain="flat", policy="nominal", seed=1, max_sim_time=1.5)
    plain = simulate_walk(config)
    recorded = simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=1,
                                        max_sim_time=1.5, html=str(tmp_path / "w.html")))
    drop = ("wall_time_s", "realtime_factor")
    assert {k: v for k, v in plain.record.items() if k not in drop} == \
        {k: v for k, v in recorded.record.items() if k not in drop}, \
        "a walk saved as a recording must walk as it does without one"
    assert plain.decisions == [], "without a recording no decision is kept"
    assert len(recorded.decisions) == len(recorded.decision_latencies_s) > 0
    assert all(d.scores is not None for d in recorded.decisions)
    kept = simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=1,
                                    max_sim_time=1.5, keep_decisions=True))
    assert [d.chosen for d in kept.decisions] == [d.chosen for d in recorded.decisions]
