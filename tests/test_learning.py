"""The learning side: features, templates, the eq. 6 ranking, the reward, training, the
model file and the learned policies (no simulator needed)."""

import dataclasses
import json
import os
import types

import numpy as np
import pytest
from sklearn.utils.estimator_checks import check_estimator

from footdrake.errors import InputError
from footdrake.experts.dataset import Demonstration, DemoSet
from footdrake.gait.crawl import (
    CRAWL_ORDER,
    CrawlConfig,
    stance_triangle,
    standing_feet_xy,
    support_margin,
)
from footdrake.gait.swing import swing_apex
from footdrake.learning import model as M
from footdrake.learning.features import (
    BODY_CLEARANCE_CAP,
    FOOTHOLD_FEATURE_NAMES,
    LINEAR_FEATURE_NAMES,
    foothold_features,
    linear_features,
    step_edge_distance,
)
from footdrake.learning.policies import RankingPolicy, ValueFunctionPolicy
from footdrake.learning.ranking import L1PairwiseRanker, pairwise_differences, prune_library
from footdrake.learning.templates import (
    TemplateConfig,
    TemplateLibrary,
    build_library,
    extract_patches,
    template_features,
)
from footdrake.planning.candidates import CandidateConfig, make_candidates
from footdrake.planning.reward import (
    RewardWeights,
    leg_reachable,
    reward,
    reward_terms,
    swing_apex_reachable,
)
from footdrake.planning.state import RobotState, StateBatch
from footdrake.planning.transition import initial_state, transition
from footdrake.robot.kinematics import feet_reachable
from footdrake.robot.model import LEGS, SHANK_LENGTH, THIGH_LENGTH, p_BH
from footdrake.terrain.heightmap import HeightMap, PerceptionConfig
from footdrake.terrain.terrain import Box, Terrain

RES = 0.01
IDX = {n: i for i, n in enumerate(FOOTHOLD_FEATURE_NAMES)}
LIN = {n: i for i, n in enumerate(LINEAR_FEATURE_NAMES)}


def grid_map(heights, origin=(-1.0, -1.0)) -> HeightMap:
    h = np.asarray(heights, float)
    return HeightMap(origin=np.asarray(origin, float), resolution=RES, heights=h)


def step_map(x_edge=0.0, height=0.03):
    """Ground z = 0 for x < x_edge, z = height beyond (cells from -1 m to 1 m)."""
    xs = -1.0 + RES * np.arange(201)
    h = np.where(xs[None, :] >= x_edge - 1e-9, height, 0.0) * np.ones((201, 1))
    return grid_map(h)


# ----------------------------------------------------------------------------- synthetic demos

def step_terrain(k: int) -> Terrain:
    boxes = tuple(Box((0.25 + 0.3 * i + 0.03 * k, 0.0, 0.015), (0.12, 1.0, 0.03))
                  for i in range(4))
    return Terrain(f"steps{k}", (0.0, 0.0), (1.6, 0.0), boxes)


def edge_expert(state, c, hm, goal, crawl):
    """The reachable candidate farthest (up to 4 cm) from any step edge, then nearest the
    nominal foothold."""
    e = np.minimum(step_edge_distance(hm, c.p_WF[:, :2], 0.04, 0.012), 0.04)
    nom = np.linalg.norm(c.p_WF[:, :2] - c.p_WF[c.nominal_index, :2], axis=-1)
    return int(np.argmax(np.where(c.reachable, e - 0.2 * nom, -np.inf)))


PLANTED_W = np.zeros(len(LINEAR_FEATURE_NAMES))
PLANTED_W[LIN["stability_margin"]] = 300.0
PLANTED_W[LIN["foot_hip_offset"]] = -1000.0


def planted_expert(state, c, hm, goal, crawl, gamma=0.9):
    """Eq. 4 with a planted linear value function V* = PLANTED_W . phi."""
    r = reward(state, c.p_WF, c.next_states, c.reachable, goal, hm, crawl)
    v = linear_features(c.next_states, goal, hm) @ PLANTED_W
    return int(np.argmax(np.where(c.reachable, r + gamma * v, -np.inf)))


def walk_demos(n_demos=29, seed=0, expert=edge_expert, steps_per_walk=10) -> DemoSet:
    """Demonstrations along expert walks over step terrains (transition model only)."""
    # A coarse 11 x 11 grid (1.2 cm): these synthetic tasks test the learners, and distinct
    # neighbours make "the expert's action ranked first" a sharp question.
    crawl, cc, perc = CrawlConfig(), CandidateConfig(11, 11, 0.012, 0.012), PerceptionConfig()
    demos, k = [], 0
    while len(demos) < n_demos:
        t = step_terrain(k)
        hm_seed = 100 * seed + k
        hm = perc.perceive(t, hm_seed)
        goal = np.array(t.goal, float)
        xy = standing_feet_xy(np.zeros(2), 0.0, crawl)
        s = initial_state(np.concatenate([xy, hm.height_at(xy)[:, None]], -1), 0.0, crawl,
                          CRAWL_ORDER[0])
        for _ in range(steps_per_walk):
            c = make_candidates(s, hm, crawl, cc)
            if c.reachable.sum() < 2:
                break
            ch = expert(s, c, hm, goal, crawl)
            demos.append(Demonstration(t, hm_seed, goal, s, c.p_WF, c.reachable, ch))
            s = c.next_states[ch]
            if len(demos) == n_demos:
                break
        k += 1
    return DemoSet(tuple(demos), crawl, cc, perc)


@pytest.fixture(scope="module")
def demos():
    return walk_demos(29)


@pytest.fixture(scope="module")
def model(demos):
    return M.train(demos, M.TrainConfig())


# ----------------------------------------------------------------------------- features

def _reference_height_at(hm, xy):
    """The plain nearest-cell look-up with a mask (what HeightMap.height_at must equal)."""
    ij = np.rint((xy - hm.origin) / hm.resolution).astype(int)
    ny, nx = hm.heights.shape
    inside = (ij[..., 0] >= 0) & (ij[..., 0] < nx) & (ij[..., 1] >= 0) & (ij[..., 1] < ny)
    return np.where(inside, hm.heights[np.clip(ij[..., 1], 0, ny - 1),
                                       np.clip(ij[..., 0], 0, nx - 1)], 0.0)


def test_heightmap_lookups_equal_the_plain_reference():
    t = Terrain("t", (0, 0), (1, 0), (Box((0.3, 0.1, 0.02), (0.2, 0.1, 0.04)),))
    hm = HeightMap.from_terrain(t, noise_std=0.002, seed=4)
    rng = np.random.default_rng(0)
    xy = rng.uniform(-1.0, 2.0, size=(300, 7, 2))  # many outside the grid
    assert np.array_equal(hm.height_at(xy), _reference_height_at(hm, xy))
    c = rng.uniform(-0.5, 1.5, size=(50, 2))
    offs = (np.arange(7) - 3) * (0.12 / 6)
    OX, OY = np.meshgrid(offs, offs)
    ref = _reference_height_at(hm, c[:, None, None, :] + np.stack([OX, OY], -1))
    assert np.array_equal(hm.patch(c, 0.12, 7), ref)
    b = c + rng.uniform(-0.15, 0.15, size=c.shape)
    # The reward's swing apex is the gait's (gait/swing.py).
    p0 = np.concatenate([c, hm.height_at(c)[:, None]], -1)
    p1 = np.concatenate([b, hm.height_at(b)[:, None]], -1)
    top = np.maximum(hm.max_along_segments(c, b, RewardWeights().swing_half_width),
                     np.maximum(p0[:, 2], p1[:, 2]))
    assert np.array_equal(top + 0.025, swing_apex(hm, p0, p1, 0.025))
    cfg = TemplateConfig()
    P = extract_patches(hm, p0, cfg)
    for s in ("medium", "large"):
        ref = hm.patch(c, cfg.sizes[s], cfg.samples).reshape(50, -1) - p0[:, 2:3]
        assert np.array_equal(P[s], ref), s


def test_foothold_features_on_flat_ground():
    hm = grid_map(np.zeros((201, 201)))
    p = np.array([[0.0, 0.0, 0.0], [0.03, -0.04, 0.0]])
    x = foothold_features(p, np.zeros(3), hm)
    assert x.shape == (2, len(FOOTHOLD_FEATURE_NAMES))
    for name in ("slope", "roughness", "height_rel_mean", "height_rel_max"):
        assert x[:, IDX[name]] == pytest.approx(0.0, abs=1e-12), name
    assert x[:, IDX["edge_distance"]] == pytest.approx(0.06), "no edge: half the large patch"
    assert x[:, IDX["nominal_distance"]] == pytest.approx([0.0, 0.05])


def test_foothold_features_on_a_slope():
    xs = -1.0 + RES * np.arange(201)
    hm = grid_map(0.2 * xs[None, :] * np.ones((201, 1)))  # 20 % grade along x
    p = np.array([[0.1, 0.0, 0.02], [0.3, 0.2, 0.06]])  # on cell centres
    x = foothold_features(p, np.zeros(3), hm)
    assert x[:, IDX["slope"]] == pytest.approx(np.arctan(0.2), abs=1e-9)
    assert x[:, IDX["height_rel_mean"]] == pytest.approx(0.0, abs=1e-9), "symmetric patch"
    assert x[:, IDX["height_rel_max"]] == pytest.approx(-0.2 * 0.06, abs=1e-9)
    assert x[:, IDX["edge_distance"]] == pytest.approx(0.06), "2 mm per cell is no edge"


def test_step_edge_distance_known_answers():
    hm = step_map(x_edge=0.0, height=0.03)  # boundary between cells -0.01 and 0.0: x = -0.005
    xy = np.array([[-0.035, 0.0], [0.02, 0.3], [0.5, 0.0], [-0.005 - 0.011, -0.2]])
    d = step_edge_distance(hm, xy, 0.06, 0.012)
    assert d == pytest.approx([0.03, 0.025, 0.06, 0.011], abs=1e-9)
    # A jump below the threshold is no edge.
    assert step_edge_distance(step_map(0.0, 0.01), xy[:1], 0.06, 0.012) == pytest.approx([0.06])
    # Foothold features: on top of the step, 1.5 cm from its edge; below it, lower than the
    # patch mean and max.
    p = np.array([[0.01, 0.0, 0.03], [-0.03, 0.0, 0.0]])
    x = foothold_features(p, np.zeros(3), hm)
    assert x[:, IDX["edge_distance"]] == pytest.approx([0.015, 0.025], abs=1e-9)
    assert x[1, IDX["height_rel_max"]] == pytest.approx(-0.03)
    assert x[1, IDX["height_rel_mean"]] < -0.005
    assert x[:, IDX["roughness"]].min() > 0.01, "a step inside the medium patch is rough"


def test_step_edge_distance_scattered_points_agree_with_grouped_ones():
    t = Terrain("t", (0, 0), (1, 0), (Box((0.3, 0.0, 0.02), (0.2, 0.3, 0.04)),
                                      Box((0.8, 0.1, 0.01), (0.1, 0.1, 0.02))))
    hm = HeightMap.from_terrain(t, noise_std=0.002, seed=3)
    rng = np.random.default_rng(0)
    near = np.array([0.2, 0.05]) + rng.uniform(-0.06, 0.06, (80, 2))
    far = rng.uniform(-0.3, 1.2, (40, 2))  # spread out: the per-point windows path
    both = step_edge_distance(hm, np.concatenate([near, far]), 0.06, 0.012)
    one_by_one = np.concatenate([step_edge_distance(hm, q[None], 0.06, 0.012)
                                 for q in np.concatenate([near, far])])
    assert both == pytest.approx(one_by_one, abs=1e-12)


def _flat_state(body_xy=(-0.03, -0.03), swing=0):
    feet = np.array([[0.15, 0.1, 0.0], [0.15, -0.1, 0.0], [-0.15, 0.1, 0.0], [-0.15, -0.1, 0.0]])
    return StateBatch(feet[None], np.array([[*body_xy, 0.105]]), np.zeros((1, 3)),
                      np.array([swing]), np.array([3]))


def test_linear_features_known_answers():
    hm = grid_map(np.zeros((201, 201)))
    b = _flat_state()
    goal = np.array([1.0, 0.0])
    phi = linear_features(b, goal, hm)[0]
    assert phi.shape == (len(LINEAR_FEATURE_NAMES),)
    feet_d = np.linalg.norm(b.p_WF[0, :, :2] - goal, axis=-1).mean()
    assert phi[LIN["feet_goal_progress"]] == pytest.approx(-feet_d)
    assert phi[LIN["body_goal_progress"]] == pytest.approx(-np.hypot(1.03, 0.03))
    # Swing LF: triangle RF, LH, RH; nearest edge is RF-LH, 0.015 / sqrt(0.13) away.
    assert phi[LIN["stability_margin"]] == pytest.approx(0.015 / np.sqrt(0.13))
    for name in ("abs_roll", "abs_pitch", "foot_height_range"):
        assert phi[LIN[name]] == 0.0
    assert phi[LIN["body_clearance"]] == pytest.approx(BODY_CLEARANCE_CAP), "8.5 cm, capped"
    # A 6 cm block under the body: bottom face at 8.5 cm, 2.5 cm clearance.
    h = np.zeros((201, 201))
    h[95:106, 95:106] = 0.06
    assert linear_features(b, goal, grid_map(h))[0, LIN["body_clearance"]] == pytest.approx(0.025)
    # Feet exactly under the hips: no horizontal offset, extension (0.105 - 0.01) / 0.13.
    feet = np.concatenate([p_BH[:, :2], np.zeros((4, 1))], -1)
    under = StateBatch(feet[None], np.array([[0.0, 0.0, 0.105]]), np.zeros((1, 3)),
                       np.array([0]), np.array([3]))
    phi = linear_features(under, goal, hm)[0]
    assert phi[LIN["foot_hip_offset"]] == pytest.approx(0.0, abs=1e-15)
    assert phi[LIN["leg_extension"]] == pytest.approx(0.095 / (THIGH_LENGTH + SHANK_LENGTH))


def test_linear_features_orientation_and_heights():
    hm = grid_map(np.zeros((201, 201)))
    b = _flat_state()
    b = StateBatch(b.p_WF.copy(), b.p_WB, np.array([[-0.1, 0.2, 0.3]]), b.swing_leg, b.moved_leg)
    b.p_WF[0, 2, 2] = 0.04
    phi = linear_features(b, np.array([1.0, 0.0]), hm)[0]
    assert phi[LIN["abs_roll"]] == pytest.approx(0.1)
    assert phi[LIN["abs_pitch"]] == pytest.approx(0.2)
    assert phi[LIN["foot_height_range"]] == pytest.approx(0.04)


# ----------------------------------------------------------------------------- templates

def test_extract_patches_shapes_and_relative_heights():
    hm = step_map(x_edge=0.0, height=0.03)
    cfg = TemplateConfig()
    p = np.array([[0.5, 0.0, 0.03], [-0.5, 0.0, 0.0], [-0.02, 0.0, 0.0]])
    P = extract_patches(hm, p, cfg)
    assert set(P) == {"medium", "large"}
    for s in P:
        assert P[s].shape == (3, cfg.samples * cfg.samples), s
        assert P[s][:2] == pytest.approx(0.0), f"{s}: a plateau is flat relative to the foot"
    # 2 cm before the edge: the medium patch (+-3 cm, 1 cm spacing) has its last two
    # columns (x = +0.01, +0.02... cells >= 0) 3 cm up, the rest level with the foothold.
    med = P["medium"][2].reshape(7, 7)
    assert med[:, :5] == pytest.approx(0.0) and med[:, 5:] == pytest.approx(0.03)
    assert med[3, 3] == 0.0, "the centre sample is the foothold itself"


def test_template_similarity():
    T = np.zeros((2, 49))
    T[1] += 0.01  # differs by sigma = 1 cm everywhere
    P = np.zeros((3, 49))
    P[2] += 0.05
    k = template_features(P, T, sigma=0.01)
    assert k.shape == (3, 2)
    assert k[0] == pytest.approx([1.0, np.exp(-1.0)])
    assert k[2, 0] == pytest.approx(np.exp(-25.0))
    assert template_features(P, np.zeros((0, 49))).shape == (3, 0)


def test_library_holds_every_reachable_candidate_of_every_demo(demos):
    hms = [demos.height_map(d) for d in demos.demonstrations]
    lib = build_library(hms, [d.candidates_p_WF for d in demos.demonstrations],
                        [d.reachable for d in demos.demonstrations], TemplateConfig())
    n = sum(int(d.reachable.sum()) for d in demos.demonstrations)
    assert lib.counts() == {"medium": n, "large": n}
    assert len(lib) == 2 * n and len(lib.names()) == 2 * n
    # Every expert choice is in the library (sources name demonstration and candidate).
    src = {tuple(r) for r in lib.sources["medium"].tolist()}
    assert all((i, d.chosen) in src for i, d in enumerate(demos.demonstrations))
    i, j = lib.sources["large"][5]
    d = demos.demonstrations[i]
    ref = extract_patches(hms[i], d.candidates_p_WF[j:j + 1], TemplateConfig())["large"][0]
    assert lib.templates["large"][5] == pytest.approx(ref)
    keep = np.zeros(len(lib), bool)
    keep[[0, n + 3]] = True
    sub, report = prune_library(lib, keep.astype(float))
    assert sub.counts() == {"medium": 1, "large": 1}
    assert report == {"before": {"medium": n, "large": n, "total": 2 * n},
                      "after": {"medium": 1, "large": 1, "total": 2}}
    assert sub.templates["large"][0] == pytest.approx(lib.templates["large"][3])


# ----------------------------------------------------------------------------- eq. 6 ranking

@pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning")
def test_ranker_passes_check_estimator():
    # Runs scikit-learn's whole estimator suite; raises on the first failed check.
    check_estimator(L1PairwiseRanker())


def test_pairwise_differences_reduction():
    F = [np.arange(12.0).reshape(4, 3), np.ones((3, 3))]
    X, y, g = pairwise_differences(F, [2, 0], [np.array([1, 0, 1, 1], bool), np.ones(3, bool)])
    # Demo 0: pairs with candidates 0 and 3 (1 unreachable); demo 1: with 1 and 2.
    assert X.shape == (8, 3) and y.tolist() == [1, 1, 1, 1, 0, 0, 0, 0]
    assert X[0] == pytest.approx(F[0][2] - F[0][0]) and X[1] == pytest.approx(F[0][2] - F[0][3])
    assert X[4:] == pytest.approx(-X[:4])
    assert g.tolist() == [0, 0, 1, 1, 0, 0, 1, 1]
    # train() hands the matrices over one at a time, from a generator: the same data set.
    Xg, yg, gg = pairwise_differences((f for f in F), [2, 0],
                                      [np.array([1, 0, 1, 1], bool), np.ones(3, bool)])
    assert np.array_equal(Xg, X) and np.array_equal(yg, y) and np.array_equal(gg, g), \
        "a generator of feature matrices gave another data set than their list"
    # No demonstration, or none with an alternative: an empty data set, not an error.
    assert pairwise_differences([], [])[0].shape == (0, 0)
    assert pairwise_differences([np.ones((1, 3))], [0])[0].shape == (0, 3)


def test_l1_ranker_finds_the_one_informative_template():
    # 60 demonstrations of 12 candidates with 30 template similarities in [0, 1]; the
    # expert always picks the candidate most similar to template 7, the rest is noise.
    rng = np.random.default_rng(0)
    feats, chosen = [], []
    for _ in range(60):
        F = rng.uniform(0, 1, (12, 30))
        feats.append(F)
        chosen.append(int(np.argmax(F[:, 7])))
    X, y, _ = pairwise_differences(feats, chosen)
    r = L1PairwiseRanker(C=0.02).fit(X, y)
    assert np.flatnonzero(r.support_).tolist() == [7], f"non-zero weights {r.coef_}"
    assert r.coef_[7] > 0
    assert r.score(X, y) > 0.95
    # The learned ranking R(f) = W^T x picks the expert's candidate.
    picks = [int(np.argmax(r.score_footholds(F))) for F in feats]
    assert picks == chosen


# ----------------------------------------------------------------------------- reward

def _start(hm, x0=0.0, crawl=None):
    crawl = crawl or CrawlConfig()
    xy = standing_feet_xy(np.array([x0, 0.0]), 0.0, crawl)
    s = initial_state(np.concatenate([xy, hm.height_at(xy)[:, None]], -1), 0.0, crawl,
                      CRAWL_ORDER[1])
    return s, crawl


def test_reward_on_flat_ground_is_progress_only():
    hm = grid_map(np.zeros((201, 201)))
    s, crawl = _start(hm)
    c = make_candidates(s, hm, crawl)
    goal = np.array([1.5, 0.0])
    reach = np.ones(len(c), bool)
    t = reward_terms(s, c.p_WF, c.next_states, reach, goal, hm, crawl)
    for k in ("swing_collision", "edge_collision", "unreachable"):
        assert t[k].max() == 0.0, k
    d0 = np.linalg.norm(s.p_WF[:, :2] - goal, axis=-1).mean()
    d1 = np.linalg.norm(c.next_states.p_WF[..., :2] - goal, axis=-1).mean(-1)
    assert t["progress"] == pytest.approx(d0 - d1)
    w = RewardWeights()
    r = reward(s, c.p_WF, c.next_states, reach, goal, hm, crawl, w)
    assert r == pytest.approx(w.progress * (d0 - d1) - w.fall * t["fall_risk"])
    # Unreachable candidates cost exactly the unreachable weight.
    reach2 = reach.copy()
    reach2[::2] = False
    r2 = reward(s, c.p_WF, c.next_states, reach2, goal, hm, crawl, w)
    assert (r - r2) == pytest.approx(np.where(reach2, 0.0, w.unreachable))


def test_reward_penalises_step_edges_and_swing_collisions():
    s, crawl = _start(grid_map(np.zeros((201, 201))))
    leg = s.swing_leg
    x_foot = s.p_WF[leg, 0]
    goal = np.array([1.5, 0.0])
    # A 3 cm step 5 cm ahead of the swing foot: footholds within 2 cm of its edge collide.
    hm = step_map(x_edge=x_foot + 0.05, height=0.03)
    xs = x_foot + np.array([0.02, 0.04, 0.06, 0.09])
    p = np.stack([xs, np.full(4, s.p_WF[leg, 1]), hm.height_at(np.stack(
        [xs, np.full(4, s.p_WF[leg, 1])], -1))], -1)
    nxt = transition(s, p, crawl)
    t = reward_terms(s, p, nxt, np.ones(4, bool), goal, hm, crawl)
    # Edge at x_foot + 0.045: distances 2.5, 0.5, 1.5, 4.5 cm.
    assert t["edge_collision"].tolist() == [0.0, 1.0, 1.0, 0.0]
    # A 7 cm bar across the path: the apex (9.5 cm) is beyond the leg's reach from a body
    # 10.5 cm up, so every swing over it collides; a swing ending 3 cm short of it (beyond
    # the 2 cm corridor around the path) does not.
    h = np.zeros((201, 201))
    ix = int(round((x_foot + 0.05 + 1.0) / RES))
    h[:, ix:ix + 2] = 0.07
    bar = grid_map(h)
    xs = x_foot + np.array([0.02, 0.09, 0.11])
    p = np.stack([xs, np.full(3, s.p_WF[leg, 1]), np.zeros(3)], -1)
    t = reward_terms(s, p, transition(s, p, crawl), np.ones(3, bool), goal, bar, crawl)
    assert t["swing_collision"].tolist() == [0.0, 1.0, 1.0]
    # One executed step's test (Landing.apex_reachable) agrees with the reward's term.
    for pk, collides in zip(p, t["swing_collision"], strict=True):
        apex = float(swing_apex(bar, s.p_WF[leg], pk, crawl.step_clearance))
        assert swing_apex_reachable(leg, s.p_WF[leg], pk, apex, s.p_WB, s.rpy_WB) == \
            (not collides), f"the one-step apex test disagrees with the reward at {pk}"


def test_reward_predicts_a_hind_knee_in_the_riser_with_the_leg_check():
    # A hind leg (LH), the body level 10.5 cm up, a 4 cm step ahead.  Its knee points
    # forward, 4-5 cm ahead of the foot: a foothold on the ground 3 cm before the riser
    # puts the knee in it, which only the leg check predicts (the apex test passes, the
    # path never crosses the step); 8 cm before the riser, and on flat ground, the leg
    # check flags nothing.
    crawl = CrawlConfig()
    xy = standing_feet_xy(np.zeros(2), 0.0, crawl)
    s = RobotState(np.concatenate([xy, np.zeros((4, 1))], -1), np.array([0.0, 0.0, 0.105]),
                   np.zeros(3), CRAWL_ORDER[0])
    leg = s.swing_leg
    assert LEGS[leg] == "LH"
    x_foot, y_foot = s.p_WF[leg, :2]
    goal = np.array([1.5, 0.0])
    on = RewardWeights(swing_leg_check=True)
    flagged = {}
    for gap in (0.05, 0.10):
        hm = step_map(x_edge=x_foot + gap, height=0.04)
        p = np.array([[x_foot + 0.02, y_foot, 0.0]])
        nxt = transition(s, p, crawl)
        off = reward_terms(s, p, nxt, np.ones(1, bool), goal, hm, crawl)["swing_collision"]
        assert off.tolist() == [0.0], f"{gap}: the apex test alone predicts no strike"
        flagged[gap] = reward_terms(s, p, nxt, np.ones(1, bool), goal, hm, crawl,
                                    on)["swing_collision"].tolist()
    assert flagged == {0.05: [1.0], 0.10: [0.0]}, flagged
    flat = grid_map(np.zeros((201, 201)))
    c = make_candidates(s, flat, crawl)
    t = reward_terms(s, c.p_WF, c.next_states, c.reachable, goal, flat, crawl, on)
    assert not t["swing_collision"].any(), "flat ground: no knee or shank strike"


def test_reward_fall_risk_from_the_next_support_triangle():
    hm = grid_map(np.zeros((201, 201)))
    s, crawl = _start(hm)
    feet = np.repeat(s.p_WF[None], 3, 0)
    tri = stance_triangle(feet, np.full(3, 0))
    inside = tri.mean(-2)[0]
    body = np.array([[*inside, 0.1], [*(tri[0, 0] + 0.002 * (inside - tri[0, 0])), 0.1],
                     [5.0, 5.0, 0.1]])
    nxt = StateBatch(feet, body, np.zeros((3, 3)), np.zeros(3, int), np.full(3, s.swing_leg))
    m = support_margin(body[:, :2], tri)
    assert m[0] > 0.01 and 0 < m[1] < 0.01 and m[2] < 0
    t = reward_terms(s, feet[:, s.swing_leg], nxt, np.ones(3, bool), np.array([1.0, 0.0]), hm,
                     crawl)
    w = RewardWeights()
    assert t["fall_risk"] == pytest.approx([0.0, (w.fall_margin - m[1]) / w.fall_margin, 1.0])


def test_leg_reachable_agrees_with_feet_reachable():
    hm = grid_map(np.zeros((201, 201)))
    s, _ = _start(hm)
    rng = np.random.default_rng(0)
    for leg in range(4):
        pts = s.p_WB + p_BH[leg] + rng.uniform([-0.1, -0.1, -0.14], [0.1, 0.1, 0.0], (500, 3))
        four = np.broadcast_to(pts[:, None, :], (500, 4, 3))
        ref = feet_reachable(four, s.p_WB, s.rpy_WB, limits_margin=0.0, reach_margin=0.0)[:, leg]
        got = leg_reachable(pts, leg, s.p_WB, s.rpy_WB)
        assert np.array_equal(got, ref), f"leg {leg}"
        assert 50 < ref.sum() < 450, "the sample covers both outcomes"


# ----------------------------------------------------------------------------- training

def test_train_pipeline_reports_and_shapes(demos, model):
    info = model.info
    n_reach = sum(int(d.reachable.sum()) for d in demos.demonstrations)
    lib = info["library"]
    assert lib["before"] == {"medium": n_reach, "large": n_reach, "total": 2 * n_reach}
    assert 0 < lib["after"]["total"] < lib["before"]["total"] / 5, "l1 prunes most templates"
    assert model.templates.counts() == {k: lib["after"][k] for k in ("medium", "large")}
    assert len(model.ranking_weights) == len(model.ranking_names)
    assert list(model.ranking_names) == M.ranking_feature_names(model.templates)
    n_con = sum(min(3, int(d.reachable.sum()) - 1) for d in demos.demonstrations)
    k = len(LINEAR_FEATURE_NAMES)
    assert info["qp"]["lee2006"]["constraints"] == n_con
    assert info["qp"]["lee2006"]["variables"] == k + 2
    assert info["qp"]["proposed"]["variables"] == k + len(model.templates) + 2
    assert set(model.values) == {"proposed", "lee2006"}
    assert model.values["lee2006"].feature_names == LINEAR_FEATURE_NAMES
    assert info["timings_s"]["total"] < 30


def test_value_function_ranks_the_planted_experts_choice_first():
    # The expert is eq. 4 with a planted V* on linear features; eq. 7 (margin part, beta = 0)
    # with 3 sub-optimal instances per demonstration must recover a V that puts the
    # expert's action first among *all* reachable candidates (about 45) far more often than
    # chance (about 2 %), and among its top two on most training states.  Pooled over three
    # independent demonstration sets: per set, the first-choice count ranges from a third
    # to two thirds of 29, so one set alone would make a fragile test.
    first = top2 = total = 0
    for seed in range(3):
        ds = walk_demos(29, seed=seed, expert=planted_expert)
        m = M.train(ds, M.TrainConfig(beta=0.0))
        pol = ValueFunctionPolicy(m, "lee2006")
        for d in ds.demonstrations:
            hm = ds.height_map(d)
            c = make_candidates(d.state, hm, ds.crawl, ds.candidates)
            idx = np.flatnonzero(c.reachable)
            score = pol.scores(d.state, c, hm, d.goal_xy, idx)
            better = int((score > score[np.searchsorted(idx, d.chosen)]).sum())
            first += better == 0
            top2 += better <= 1
        total += len(ds)
    assert first > total / 3, f"expert's action ranked first on only {first}/{total}"
    assert top2 > total / 2, f"expert's action in the top two on only {top2}/{total}"


def test_train_rejects_a_demo_whose_choice_is_unreachable(demos):
    d = demos.demonstrations[0]
    bad = dataclasses.replace(d, chosen=int(np.flatnonzero(~d.reachable)[0]))
    ds = DemoSet((bad,) + demos.demonstrations[1:], demos.crawl, demos.candidates,
                 demos.perception)
    with pytest.raises(InputError) as e:
        M.train(ds, source="demos.json")
    assert e.value.source == "demos.json" and e.value.field == "demonstrations[0].chosen"


def test_train_refuses_demonstrations_too_large_for_the_machine(demos, model, monkeypatch):
    # Memory grows with the square of the demonstrations; past what is free the kernel
    # would kill the fit without a word, so train says so first.
    info = model.info["ranking"]
    need = M.eq6_memory_bytes(info["pairs"], info["features"])
    monkeypatch.setattr(M, "available_memory_bytes", lambda: need - 1)
    with pytest.raises(InputError) as e:
        M.train(demos, source="demos.json")
    assert (e.value.source, e.value.field) == ("demos.json", "demonstrations")
    assert f"{info['pairs']} pairs x {info['features']} features" in e.value.message, e.value
    monkeypatch.setattr(M, "available_memory_bytes", lambda: None)  # not Linux: no check
    assert M.train(demos).info["ranking"]["pairs"] == info["pairs"]


# ----------------------------------------------------------------------------- model file

def test_model_round_trip(tmp_path, demos, model):
    path = tmp_path / "m.json"
    M.save_model(model, path)
    assert [f for f in os.listdir(tmp_path)] == ["m.json"], "no temporary file left"
    doc = json.loads(path.read_text())
    assert doc["format"] == "footdrake-model/1"
    m2 = M.load_model(path)
    assert m2.gamma == model.gamma and m2.ranking_names == model.ranking_names
    assert m2.ranking_weights == pytest.approx(model.ranking_weights)
    for s in ("medium", "large"):
        assert m2.templates.templates[s] == pytest.approx(model.templates.templates[s])
    for v in ("proposed", "lee2006"):
        a, b = model.values[v], m2.values[v]
        assert b.theta == pytest.approx(a.theta) and b.intercept == pytest.approx(a.intercept)
    assert m2.crawl == model.crawl and m2.reward_weights == model.reward_weights
    d = demos.demonstrations[3]
    hm = demos.height_map(d)
    c = make_candidates(d.state, hm, demos.crawl, demos.candidates)
    for P in (RankingPolicy, lambda m: ValueFunctionPolicy(m, "proposed")):
        assert P(m2).choose(d.state, c, hm, d.goal_xy) == P(model).choose(d.state, c, hm,
                                                                        d.goal_xy)


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(format="footdrake-model/0"), "format"),
    (lambda d: d.pop("ranking"), "ranking"),
    (lambda d: d.update(extra=1), "extra"),
    (lambda d: d.update(gamma=1.5), "gamma"),
    (lambda d: d["ranking"]["weights"].pop(), "ranking.weights"),
    (lambda d: d["ranking"]["feature_names"].reverse(), "ranking.feature_names"),
    (lambda d: d["value_functions"]["proposed"]["theta"].__setitem__(0, "x"),
     "value_functions.proposed.theta"),
    (lambda d: d["value_functions"]["lee2006"]["scale"].__setitem__(0, 0.0),
     "value_functions.lee2006.scale"),
    (lambda d: d["value_functions"].pop("lee2006"), "value_functions.lee2006"),
    (lambda d: d["templates"]["medium"]["heights"][0].pop(), "templates.medium.heights"),
    (lambda d: d["configs"]["crawl"].update(stride="long"), "configs.crawl.stride"),
    (lambda d: d["configs"]["candidates"].update(grid_x=11.5), "configs.candidates.grid_x"),
    (lambda d: d["configs"]["reward"].update(bonus=1.0), "configs.reward.bonus"),
    # Finite but outside the configs' own ranges (errors.check_ranges).
    (lambda d: d["configs"]["reward"].update(edge_clearance=-1e308),
     "configs.reward.edge_clearance"),
    (lambda d: d["configs"]["reward"].update(fall=-10.0), "configs.reward.fall"),
    (lambda d: d["configs"]["templates"].update(samples=0), "configs.templates.samples"),
    (lambda d: d["configs"]["features"].update(large_size=1e9), "configs.features.large_size"),
    (lambda d: d["configs"]["perception"].update(noise_std=-0.1),
     "configs.perception.noise_std"),
    # Finite but absurd: scores would overflow to inf and NaN, and indices would not cast.
    (lambda d: d["value_functions"]["proposed"]["theta"].__setitem__(0, 1e308),
     "value_functions.proposed.theta"),
    (lambda d: d["value_functions"]["lee2006"].update(intercept=-1e300),
     "value_functions.lee2006.intercept"),
    (lambda d: d["ranking"]["weights"].__setitem__(0, 1e12), "ranking.weights"),
    (lambda d: d["ranking"]["weights"].__setitem__(0, 10**400), "ranking.weights"),
    (lambda d: d["configs"]["reward"].update(fall=10**400), "configs.reward.fall"),
    (lambda d: d.update(gamma=10**400), "gamma"),
    (lambda d: d["templates"]["large"]["heights"][0].__setitem__(3, 50.0),
     "templates.large.heights"),
    (lambda d: d["templates"]["medium"]["sources"][0].__setitem__(1, 2.5),
     "templates.medium.sources"),
])
def test_malformed_model_files_name_the_field(tmp_path, model, edit, field):
    doc = M.model_to_dict(model)
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError) as e:
        M.load_model(path)
    assert e.value.source == str(path), e.value
    assert e.value.field == field, f"expected field {field}, got {e.value}"


def test_unreadable_model_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        M.load_model(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="invalid JSON"):
        M.load_model(tmp_path / "x.json")


def test_default_model_path():
    p = M.default_model_path()
    assert p.name == "default_model.json" and p.parent.name == "data"
    assert p.parent.parent.name == "footdrake"


# ----------------------------------------------------------------------------- policies

def _hand_model(theta_lin, ranking=None, gamma=0.9):
    """A Model built by hand: no templates, V(s) = theta . phi_linear(s)."""
    lib = TemplateLibrary({})
    names = tuple(M.ranking_feature_names(lib))
    k = len(LINEAR_FEATURE_NAMES)
    W = np.zeros(len(names)) if ranking is None else np.asarray(ranking, float)
    v = M.LinearValue(LINEAR_FEATURE_NAMES, np.asarray(theta_lin, float), np.zeros(k),
                      np.ones(k))
    return M.Model(templates=lib, ranking_names=names, ranking_weights=W,
                   values={"proposed": v, "lee2006": v}, gamma=gamma)


def test_value_policy_returns_the_eq4_argmax():
    t = step_terrain(0)
    hm = HeightMap.from_terrain(t, noise_std=0.002, seed=1)
    s, crawl = _start(hm, x0=0.1)
    c = make_candidates(s, hm, crawl)
    c = dataclasses.replace(c, reachable=np.ones(len(c), bool))  # a bare input
    goal = np.array([1.6, 0.0])
    rng = np.random.default_rng(0)
    theta = rng.normal(size=len(LINEAR_FEATURE_NAMES)) * 10
    m = _hand_model(theta, gamma=0.8)
    q = (reward(s, c.p_WF, c.next_states, c.reachable, goal, hm, m.crawl, m.reward_weights)
         + 0.8 * linear_features(c.next_states, goal, hm) @ theta)
    for variant in ("proposed", "lee2006"):
        pol = ValueFunctionPolicy(m, variant)
        assert pol.name == variant
        assert pol.choose(s, c, hm, goal) == int(np.argmax(q))
        assert pol.scores(s, c, hm, goal) == pytest.approx(q)
    # Unreachable candidates are never chosen while one is reachable ...
    best = int(np.argmax(q))
    reach = np.ones(len(c), bool)
    reach[best] = False
    k = ValueFunctionPolicy(m).choose(s, dataclasses.replace(c, reachable=reach), hm, goal)
    assert k != best and reach[k]
    # ... and with none reachable the argmax runs over all of them.
    none = dataclasses.replace(c, reachable=np.zeros(len(c), bool))
    assert ValueFunctionPolicy(m).choose(s, none, hm, goal) == best
    with pytest.raises(ValueError):
        ValueFunctionPolicy(m, "ranking")


def test_ranking_policy_is_the_greedy_argmax():
    hm = grid_map(np.zeros((201, 201)))
    s, crawl = _start(hm)
    c = make_candidates(s, hm, crawl)
    names = M.ranking_feature_names(TemplateLibrary({}))
    W = np.zeros(len(names))
    W[names.index("nominal_distance")] = -1.0  # prefer the nominal foothold
    pol = RankingPolicy(_hand_model(np.zeros(len(LINEAR_FEATURE_NAMES)), W))
    assert pol.name == "ranking"
    bare = dataclasses.replace(c, reachable=np.ones(len(c), bool))
    assert pol.choose(s, bare, hm, np.array([1.0, 0.0])) == c.nominal_index
    k = pol.choose(s, c, hm, np.array([1.0, 0.0]))
    assert c.reachable[k]
    d = np.linalg.norm(c.p_WF[:, :2] - c.p_WF[c.nominal_index, :2], axis=-1)
    assert d[k] == pytest.approx(d[c.reachable].min())


def test_learned_policies_beat_chance_on_their_training_demos(demos, model):
    hits = {"ranking": 0, "proposed": 0}
    for d in demos.demonstrations:
        hm = demos.height_map(d)
        c = make_candidates(d.state, hm, demos.crawl, demos.candidates)
        e = np.minimum(step_edge_distance(hm, c.p_WF[:, :2], 0.04, 0.012), 0.04)
        for pol in (RankingPolicy(model), ValueFunctionPolicy(model, "proposed")):
            k = pol.choose(d.state, c, hm, d.goal_xy)
            assert c.reachable[k]
            hits[pol.name] += e[k] >= 0.02  # the expert keeps feet off step edges
    assert hits["ranking"] >= 0.8 * len(demos), hits
    assert hits["proposed"] >= 0.8 * len(demos), hits


# ----------------------------------------------------------------------------- command

def test_train_command(tmp_path, monkeypatch, capsys, demos):
    io = pytest.importorskip("footdrake.experts.io")
    from footdrake.learning.commands import run_train_command

    monkeypatch.setattr(io, "load_demos", lambda path: demos)
    out = tmp_path / "model.json"
    rc = run_train_command(types.SimpleNamespace(demos="demos.json", out=str(out), config=None))
    assert rc == 0
    text = capsys.readouterr().out
    assert "before pruning" in text and "kept templates" in text
    assert "eq. 7 QP proposed" in text and "eq. 7 QP lee2006" in text
    assert "training time" in text
    default = M.load_model(out)
    assert default.info["n_demonstrations"] == len(demos)
    # --config: a YAML TrainConfig; keys left out keep their defaults.
    cfg = tmp_path / "train.yaml"
    cfg.write_text("n_suboptimal: 1\nreward: {edge_clearance: 0.03}\n")
    out1 = tmp_path / "model1.json"
    assert run_train_command(types.SimpleNamespace(demos="demos.json", out=str(out1),
                                                   config=str(cfg))) == 0
    m1 = M.load_model(out1)
    assert m1.reward_weights.edge_clearance == 0.03 and m1.gamma == default.gamma
    q0, q1 = default.info["qp"]["lee2006"], m1.info["qp"]["lee2006"]
    assert q1["constraints"] < q0["constraints"], \
        f"one sub-optimal candidate per demonstration must give fewer margin constraints: {q1} {q0}"
