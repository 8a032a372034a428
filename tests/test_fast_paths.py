"""The decision's fast paths agree with the plain computations they replace: the
per-map template-score layer, the step-edge layers, the per-coordinate height look-ups,
the in-place clipping, the reductions over short axes, the cached joint bounds, and the
planner preparing its policy once per map."""

import numpy as np
import pytest

from footdrake.fastmath import clip_inplace, reduce_last, select
from footdrake.gait.crawl import CRAWL_ORDER, standing_feet_xy
from footdrake.learning.features import _edge_distance_windows, step_edge_distance
from footdrake.learning.model import default_model_path, load_model
from footdrake.learning.policies import RankingPolicy, ValueFunctionPolicy
from footdrake.learning.template_layer import TemplateScoreLayer, template_scores
from footdrake.planning.candidates import make_candidates
from footdrake.planning.transition import initial_state
from footdrake.robot.model import FOOT_RADIUS
from footdrake.terrain.builtin import get_builtin, training_terrain_names
from footdrake.terrain.heightmap import HeightMap


@pytest.fixture(scope="module")
def model():
    return load_model(default_model_path())


@pytest.fixture(scope="module")
def scene(model):
    """A training terrain's perceived map (cut to 1 m so the layers build fast), a state on
    it and its candidates."""
    t = get_builtin(training_terrain_names()[1])
    full = model.perception.perceive(t, 3)
    hm = HeightMap(full.origin, full.resolution, full.heights[:, :100])
    feet_xy = standing_feet_xy(np.asarray(t.start, float) + [0.35, 0.0], 0.1, model.crawl)
    p = np.c_[feet_xy, hm.height_at(feet_xy)]
    state = initial_state(p, 0.1, model.crawl, CRAWL_ORDER[0])
    return hm, state, make_candidates(state, hm, model.crawl, model.candidates), \
        np.asarray(t.goal, float)


def test_template_layer_equals_the_direct_similarities(model, scene):
    hm, _, c, _ = scene
    w = np.random.default_rng(0).normal(size=len(model.templates))
    layer = TemplateScoreLayer.build(model.templates, hm, model.template_config, w, FOOT_RADIUS)
    direct = model.templates.features(hm, c.p_WF, model.template_config) @ w
    got = layer.lookup(c.p_WF)
    assert got is not None, "candidates rest at their cells' support heights: covered"
    np.testing.assert_allclose(got, direct, rtol=0, atol=1e-12, err_msg=(
        "the layer must hold w . k at each candidate's cell"))
    # A foothold off its support height, or off the grid, is not covered: computed directly.
    off = c.p_WF.copy()
    off[0, 2] += 0.003
    assert layer.lookup(off) is None
    outside = c.p_WF.copy()
    outside[0, :2] = hm.origin - 1.0
    assert layer.lookup(outside) is None
    for p in (off, outside):
        np.testing.assert_allclose(
            template_scores(model.templates, hm, p, model.template_config, w, layer),
            model.templates.features(hm, p, model.template_config) @ w, atol=1e-12)
    # A layer of another map is never read, even where the footholds would match it.
    other = HeightMap(hm.origin, hm.resolution, np.flipud(hm.heights).copy())
    np.testing.assert_allclose(
        template_scores(model.templates, other, c.p_WF, model.template_config, w, layer),
        model.templates.features(other, c.p_WF, model.template_config) @ w, atol=1e-12)


@pytest.mark.parametrize("variant", ["proposed", "lee2006", "ranking"])
def test_prepared_policies_score_as_unprepared_ones(model, scene, variant):
    hm, state, c, goal = scene
    make = (lambda: RankingPolicy(model)) if variant == "ranking" else \
        (lambda: ValueFunctionPolicy(model, variant))
    plain, prepared = make(), make()
    prepared.prepare(hm)
    a = plain.scores(state, c, hm, goal)
    b = prepared.scores(state, c, hm, goal)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9, err_msg=(
        f"{variant}: preparing the map must not change a score"))
    assert prepared.choose(state, c, hm, goal) == plain.choose(state, c, hm, goal)


def test_state_batch_keeps_its_shared_quantities(model, scene):
    """The body-frame feet and the feet-to-goal distance that the reachability test, the
    reward and the features share are the plain computations, also after take()."""
    from footdrake.learning.features import feet_goal_distance
    from footdrake.robot.kinematics import points_in_body

    _, _, c, goal = scene
    nxt = c.next_states
    np.testing.assert_array_equal(nxt.p_BF, points_in_body(nxt.p_WF, nxt.p_WB, nxt.R_WB))
    d = nxt.feet_goal_distance(goal)
    np.testing.assert_array_equal(d, feet_goal_distance(nxt.p_WF, goal))
    assert nxt.feet_goal_distance(goal) is d, "computed once per goal"
    other = nxt.feet_goal_distance(goal + 1.0)
    np.testing.assert_array_equal(other, feet_goal_distance(nxt.p_WF, goal + 1.0), err_msg=(
        "another goal gets its own distances"))
    idx = np.arange(0, len(nxt), 3)
    np.testing.assert_array_equal(nxt.take(idx).p_BF, nxt.p_BF[idx])


@pytest.mark.parametrize("variant", ["proposed", "ranking"])
def test_choice_is_the_argmax_over_the_reachable_pool(model, scene, variant):
    """All reachable, some, or none: the choice is the best-scoring candidate of the pool
    (the reachable ones, or all when none is)."""
    from dataclasses import replace

    hm, state, c, goal = scene
    pol = RankingPolicy(model) if variant == "ranking" else ValueFunctionPolicy(model, variant)
    full = pol.scores(state, c, hm, goal)
    rng = np.random.default_rng(4)
    for reachable in (np.ones(len(c), bool), rng.random(len(c)) < 0.4, np.zeros(len(c), bool)):
        cc = replace(c, reachable=reachable)
        pool = reachable.nonzero()[0] if reachable.any() else np.arange(len(c))
        scores = pol.scores(state, cc, hm, goal)
        want = int(pool[scores[pool].argmax()])
        assert pol.choose(state, cc, hm, goal) == want, (
            f"{variant}: {reachable.sum()} reachable, the choice must be the pool's argmax")
    if variant == "ranking":  # the ranking does not read reachability
        np.testing.assert_array_equal(pol.scores(state, replace(c, reachable=reachable), hm,
                                                 goal), full)


def _random_step_map(rng, shape=(14, 17)):
    h = (rng.random(shape) < 0.2) * 0.03 + rng.normal(0.0, 0.002, shape)
    return HeightMap(np.array([0.3, -0.1]), 0.01, h)


def test_step_edge_distance_equals_the_per_point_windows():
    rng = np.random.default_rng(5)
    for trial in range(150):
        hm = _random_step_map(rng)
        n = int(rng.integers(1, 40))
        xy = hm.origin + rng.uniform(-0.12, 0.3, (n, 2))  # some outside the grid
        if trial % 2:  # a tight cluster, as a candidate grid is
            xy = xy[:1] + rng.normal(0.0, 0.01, xy.shape)
        radius = float(rng.choice([0.02, 0.04, 0.06]))
        c = hm.cell_index(xy).astype(np.int64)
        k = int(np.ceil(radius / hm.resolution)) + 1
        ref = np.minimum(_edge_distance_windows(hm, xy, c, k, 0.012), radius)
        np.testing.assert_allclose(step_edge_distance(hm, xy, radius, 0.012), ref, rtol=0,
                                   atol=1e-12, err_msg="the layered edge distance is exact")


def test_heights_at_and_segment_maxima_broadcast():
    rng = np.random.default_rng(2)
    hm = _random_step_map(rng)
    xy = hm.origin + rng.uniform(-0.1, 0.3, (40, 2))
    np.testing.assert_array_equal(hm.heights_at(xy[:, 0], xy[:, 1]), hm.height_at(xy))
    assert hm.height_at(xy[0]) == hm.height_at(xy[:1])[0], "one point, as in a batch"
    a = xy[0]
    np.testing.assert_array_equal(hm.max_along_segments(a, xy, 0.02),
                                  hm.max_along_segments(np.broadcast_to(a, xy.shape), xy, 0.02))


def test_clip_inplace():
    a = np.array([-2.0, 0.5, 3.0])
    out = clip_inplace(a, -1.0, 1.0)
    assert out is a and a.tolist() == [-1.0, 0.5, 1.0], "arrays are clipped in place"
    assert clip_inplace(5.0, 0.0, 1.0) == 1.0 and clip_inplace(np.float64(-3), 0, 1) == 0


@pytest.mark.parametrize("shape", [(135, 2), (135, 3), (135, 4), (135, 6, 3), (4,), (7, 1),
                                   (0, 3), (135, 15)])
def test_reduce_last_is_numpys_reduction_bit_for_bit(shape):
    rng = np.random.default_rng(2)
    a = rng.normal(size=shape) * rng.uniform(0, 1e3, size=shape)
    for ufunc in (np.minimum, np.maximum) + ((np.add,) if shape[-1] < 8 else ()):
        assert np.array_equal(reduce_last(ufunc, a), ufunc.reduce(a, axis=-1)), (
            f"{ufunc.__name__} over the last axis of {shape} differs from numpy's reduce")
    b = a > -0.3
    assert np.array_equal(reduce_last(np.logical_and, b), b.all(-1)), "and differs from .all"
    # The sum is numpy's own only below 8 terms (numpy sums pairwise beyond): in order.
    if shape[-1] >= 2:
        seq = a[..., 0] + a[..., 1]
        for j in range(2, shape[-1]):
            seq = seq + a[..., j]
        assert np.array_equal(reduce_last(np.add, a), seq), "the sum is not taken in order"


def test_joint_bounds_are_table1_less_the_margin_per_leg():
    from footdrake.robot.model import JOINT_LIMITS, limit_bounds, within_limits

    legs = np.array([0, 0, 0, 1, 2, 3])
    bounds = limit_bounds(legs, 0.05)
    for j, (lo, hi) in enumerate(bounds):
        np.testing.assert_array_equal(lo, JOINT_LIMITS[legs, j, 0] + 0.05)
        np.testing.assert_array_equal(hi, JOINT_LIMITS[legs, j, 1] - 0.05)
    assert limit_bounds(legs, 0.05) is bounds, "the bounds are made once per legs and margin"
    many = np.zeros((40, 9), int)  # the oracle's search: one leg per node and candidate
    assert limit_bounds(many, 0.0) is not limit_bounds(many, 0.0), "large leg arrays are kept"
    assert not bounds[0][0].flags.writeable, "kept bounds can be written"
    # Same bytes, another shape or another margin: other bounds.
    assert limit_bounds(legs.reshape(2, 3), 0.05)[0][0].shape == (2, 3)
    assert limit_bounds(legs, 0.0)[0][0][0] == JOINT_LIMITS[0, 0, 0]
    assert limit_bounds(2, 0.0)[1] == tuple(JOINT_LIMITS[2, 1])
    np.testing.assert_array_equal(limit_bounds([0, 2], 0.0)[2][0], JOINT_LIMITS[[0, 2], 2, 0])
    # Angles at the bounds pass, a hair beyond fails, joint by joint.
    lo = np.array([b[0] for b in bounds])  # (3, 6)
    ok = within_limits(lo, bounds, np.ones(6, bool))
    assert ok.all(), "angles at the lower bounds count as inside"
    for j in range(3):
        q = lo.copy()
        q[j] -= 1e-9
        assert not within_limits(q, bounds, np.ones(6, bool)).any(), f"joint {j} below its bound"


def test_rotation_matrices_are_drakes_roll_pitch_yaw():
    from pydrake.math import RollPitchYaw

    from footdrake.robot.kinematics import rpy_to_matrix

    rng = np.random.default_rng(3)
    rpy = rng.uniform(-1.5, 1.5, size=(20, 3))
    R = rpy_to_matrix(rpy)
    for r, Ri in zip(rpy, R, strict=True):
        np.testing.assert_allclose(Ri, RollPitchYaw(r).ToRotationMatrix().matrix(), atol=1e-15,
                                   err_msg="a batch rotation is not Drake's RollPitchYaw")
        np.testing.assert_allclose(rpy_to_matrix(r), Ri, atol=1e-15,
                                   err_msg="one pose and a batch give other rotations")


def test_select_is_np_where_over_leading_axes():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(6, 3, 3)), rng.normal(size=(3, 3))
    mask = rng.random(6) < 0.5
    np.testing.assert_array_equal(select(mask, a, b), np.where(mask[:, None, None], a, b))
    m2 = rng.random((2, 3)) < 0.5
    a2, b2 = rng.normal(size=(2, 3, 2)), rng.normal(size=(2, 3, 2))
    np.testing.assert_array_equal(select(m2, a2, b2), np.where(m2[..., None], a2, b2))


def test_planner_prepares_its_policy_once_for_its_map():
    from pydrake.multibody.plant import MultibodyPlant

    from footdrake.planning.planner_system import FootholdPlanner
    from footdrake.planning.step_planner import PlannerState, PlanningProblem, standing_plan
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import AddQuadruped

    class Recording:
        name = "recording"

        def __init__(self):
            self.maps = []

        def prepare(self, height_map):
            self.maps.append(height_map)

        def choose(self, state, candidates, height_map, goal_xy):
            return candidates.nominal_index

    sim = SimConfig()
    plant = MultibodyPlant(0.001)
    model_instance = AddQuadruped(plant, sim.plant)
    plant.Finalize()
    hm = HeightMap(np.zeros(2), 0.01, np.zeros((10, 10)))
    policy = Recording()
    feet = np.zeros((4, 3))
    FootholdPlanner(plant, model_instance, policy,
                    PlanningProblem(hm, np.ones(2), sim.crawl, sim.candidates),
                    PlannerState(standing_plan(feet, np.zeros(3), np.zeros(3), 0.0, 1.0)), 0.44)
    assert policy.maps == [hm], "prepare is called once, with the problem's map"
