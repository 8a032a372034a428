"""The reinforcement-learning reward R(s, a) of section III.A, vectorised over actions.

The paper: "positive rewards for decrease of the average distance from feet to the goal
and negative rewards for collisions, fall overs, and failures in executing the actions".
Each term below is computed from the planner's knowledge only (the perceived height map
and the gait's transition model), for all candidate footholds a at once:

    R(s, a) = w_progress  * (mean_j |p_Fj(s) - goal| - mean_j |p_Fj(s') - goal|)
            - w_swing     * [the swing crosses an obstacle, needs an apex out of reach;
                             with swing_leg_check, or its knee or shank strikes the map]
            - w_edge      * [a step edge lies within edge_clearance of the foothold]
            - w_fall      * clip((fall_margin - m(s')) / fall_margin, 0, 1)
            - w_unreachable * [a is not reachable]

with s' = F(s, a), |.| the xy distance and m(s') the static stability margin of s' (body
centre inside the support triangle of its next swing).  This is *not* the eq. 6 ranking
function, which is learned (learning/ranking.py).
"""


from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
from footdrake.fastmath import clip_inplace, reduce_last
from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.swing import leg_clearance_map, swing_leg_clearance
from footdrake.learning.features import (
    feet_goal_distance,
    prepare_step_edges,
    step_edge_distance,
)
from footdrake.planning.state import RobotState, StateBatch
from footdrake.robot.kinematics import foot_reachable
from footdrake.terrain.heightmap import HeightMap

REWARD_TERMS: tuple[str, ...] = ("progress", "swing_collision", "edge_collision", "fall_risk",
                                 "unreachable")


@dataclass
class RewardWeights:
    """Weights and thresholds of R(s, a) (see the module docstring)."""

    progress: float = 40.0
    """Reward per metre of decrease of the mean feet-to-goal distance: a nominal 10 cm step
    of one foot moves the mean by 2.5 cm, worth +1."""
    swing_collision: float = 5.0
    """Penalty when the swing path crosses an obstacle and needs an apex (crawl.step_clearance
    above the highest perceived terrain along the path) that the leg cannot reach from the
    body: the foot would strike the terrain on its way."""
    edge_collision: float = 5.0
    """Penalty when a step edge is within ``edge_clearance`` of the foothold: the 1 cm foot
    sphere would hit the edge (below it) or land half off it (on top of it)."""
    fall: float = 10.0
    """Penalty for a next state whose stability margin is below ``fall_margin`` (linear in
    the shortfall, full at zero or negative margin)."""
    unreachable: float = 100.0
    """Penalty for an action the robot cannot execute (candidate not reachable)."""
    fall_margin: float = 0.01
    """Stability margin below which a fall-over is risked [m]."""
    edge_clearance: float = 0.02
    """Foot radius (1 cm) plus 1 cm for the height map's 1 cm cells [m]."""
    edge_threshold: float = 0.012
    """Height jump that counts as a step edge [m] (as features.FeatureConfig)."""
    swing_half_width: float = 0.02
    """Half width of the corridor along the swing path searched for obstacles [m] (as the
    gait's swing_apex)."""
    swing_obstacle_tolerance: float = 0.01
    """Terrain under the swing path counts as an obstacle when it is this much higher than
    the lower end of the path [m]: above the perception noise (2 mm std per cell, so the
    highest of ~50 cells under a path is ~5 mm up on flat ground)."""
    swing_leg_check: bool = False
    """Also predict a swing collision where the swinging leg's knee or shank comes closer
    than ``swing_leg_margin`` to the perceived map along the swing path, from the body pose
    held during the swing (gait.swing.swing_leg_clearance).  Off in the bundled model."""
    swing_leg_margin: float = 0.0
    """Clearance of the knee and shank below which swing_leg_check predicts a strike [m]."""

    def __post_init__(self):
        # Weights are never negative (a negative penalty would reward the hazard); the
        # radii and thresholds are map look-ups within a leg's reach.
        check_ranges(self, {
            "progress": (0, None), "swing_collision": (0, None), "edge_collision": (0, None),
            "fall": (0, None), "unreachable": (0, None), "fall_margin": (0, 0.5, "open"),
            "edge_clearance": (0, 0.5, "open"), "edge_threshold": (0, 1, "open"),
            "swing_half_width": (0, 0.5), "swing_obstacle_tolerance": (0, 0.5),
            "swing_leg_margin": (0, 0.1)})


def prepare_reward_layers(height_map: HeightMap, weights: RewardWeights | None = None) -> None:
    """Builds the per-map layers the reward reads (HeightMap.derived: the swing corridor's
    max-filtered map, the step-edge layers), so that a run's first decision does not."""
    w = weights or RewardWeights()
    height_map.max_filtered(w.swing_half_width)
    prepare_step_edges(height_map, w.edge_clearance, w.edge_threshold)
    if w.swing_leg_check:
        leg_clearance_map(height_map)


def reward_terms(state: RobotState, candidates_p_WF: np.ndarray, next_states: StateBatch,
                 reachable: np.ndarray, goal_xy: np.ndarray, height_map: HeightMap,
                 crawl: CrawlConfig, weights: RewardWeights | None = None) -> dict[str, np.ndarray]:
    """The unweighted terms of R(s, a) for every candidate: name (REWARD_TERMS) -> (n,).

    ``progress`` is in metres (decrease of the mean feet-to-goal distance); the collision
    and unreachable terms are 0/1 indicators; ``fall_risk`` is in [0, 1].
    """
    w = weights or RewardWeights()
    p = np.asarray(candidates_p_WF, float).reshape(-1, 3)
    n = len(p)
    goal = np.asarray(goal_xy, float)[:2]
    leg = int(state.swing_leg)
    d_now = feet_goal_distance(state.p_WF, goal)
    d_next = next_states.feet_goal_distance(goal)

    # Swing collision.  The gait's swing (gait/swing.py) is box-shaped: the foot rises
    # straight up to an apex step_clearance above the highest perceived terrain under the
    # path (swing_apex, corridor half width 2 cm), travels at the apex and descends
    # straight onto the foothold.
    # Where the path crosses terrain higher than its lower end (a step riser, a box), the
    # foot must really be at the apex above the start, the middle and the end of the path,
    # from the body pose held during the swing; if the leg cannot get there (Table 1 joint
    # limits, full extension), it will strike the terrain.  Where it does not (flat ground,
    # one level), a lower apex is harmless and no collision is predicted.
    a = state.p_WF[leg]
    # The highest point the foot must clear, as gait.swing.swing_apex computes it (the
    # terrain under the path and both ends; tests check the two agree), with the fast
    # look-up.  An obstacle when it stands above the lower end of the path (terrain in the
    # way, or a riser between the two ends).
    top = np.maximum(height_map.max_along_segments(a[:2], p[:, :2], w.swing_half_width),
                     np.maximum(a[2], p[:, 2]))
    apex_z = top + crawl.step_clearance
    obstacle = top > np.minimum(a[2], p[:, 2]) + w.swing_obstacle_tolerance
    # Only candidates whose path crosses an obstacle need the apex test (often none).
    swing_collision = np.zeros(n)
    k = obstacle.nonzero()[0]
    if k.size:
        pts = swing_apex_points(a, p[k], apex_z[k])
        swing_collision[k] = ~reduce_last(np.logical_and,
                                          leg_reachable(pts, leg, state.p_WB, state.rpy_WB))
    if w.swing_leg_check:
        # The leg along the very path the gait executes: a hind knee in a riser ahead of
        # the foot, a shank over a stone beside the foothold (any candidate, obstacle or not).
        clear = swing_leg_clearance(height_map, leg, a, p, apex_z, state.p_WB, state.rpy_WB)
        swing_collision = np.maximum(swing_collision, clear < w.swing_leg_margin)

    edge = step_edge_distance(height_map, p[:, :2], w.edge_clearance, w.edge_threshold)

    fall = clip_inplace((w.fall_margin - next_states.support_margin) / w.fall_margin, 0.0, 1.0)
    return {
        "progress": d_now - d_next,
        "swing_collision": swing_collision,
        "edge_collision": (edge < w.edge_clearance).astype(float),
        "fall_risk": fall,
        "unreachable": (~np.asarray(reachable, bool)).astype(float),
    }


_APEX_FRACTIONS = np.array([0.0, 0.5, 1.0])[:, None]
"""Where along the swing path the foot must reach the apex: above its start, middle, end."""


def swing_apex_points(p_start: np.ndarray, p_end: np.ndarray, apex_z: np.ndarray) -> np.ndarray:
    """(k, 3, 3) the points where swings from ``p_start`` (3,) to each of ``p_end`` (k, 3)
    must be at their apex ``apex_z`` (k,): above the start, the middle and the end (arrays
    as given: reward_terms calls it on the decision's hot path)."""
    pts = np.empty((len(p_end), 3, 3))  # (k, 3 points, xyz)
    pts[..., :2] = p_start[None, None, :2] + _APEX_FRACTIONS * (p_end[:, None, :2] - p_start[:2])
    pts[..., 2] = apex_z[:, None]
    return pts


def swing_apex_reachable(leg: int, p_start: np.ndarray, p_end: np.ndarray, apex_z: float,
                         p_WB: np.ndarray, rpy_WB: np.ndarray) -> bool:
    """Whether ``leg``'s foot can be at the apex ``apex_z`` above the start, the middle and
    the end of its swing ``p_start`` -> ``p_end`` (contact points (3,)) from the body pose
    held during the swing: the test of the swing-collision term (which predicts a strike
    where it fails and the path crosses an obstacle), for one executed step."""
    pts = swing_apex_points(np.asarray(p_start, float), np.asarray(p_end, float)[None],
                            np.array([apex_z], float))
    return bool(leg_reachable(pts, leg, np.asarray(p_WB, float), np.asarray(rpy_WB, float)).all())


def leg_reachable(p_WF: np.ndarray, leg: int, p_WB: np.ndarray, rpy_WB: np.ndarray,
                  limits_margin: float = 0.0, reach_margin: float = 0.0) -> np.ndarray:
    """Whether ``leg``'s foot can be at contact points ``p_WF`` (..., 3) from one body pose:
    robot.kinematics.foot_reachable with zero margins (physical capability, not planning
    slack)."""
    return foot_reachable(p_WF, leg, p_WB, rpy_WB, limits_margin, reach_margin)


def reward(state: RobotState, candidates_p_WF: np.ndarray, next_states: StateBatch,
           reachable: np.ndarray, goal_xy: np.ndarray, height_map: HeightMap,
           crawl: CrawlConfig, weights: RewardWeights | None = None) -> np.ndarray:
    """R(s, a) (section III.A) for every candidate foothold a of the state's swing leg: (n,).

    Args:
      state: s.
      candidates_p_WF: (n, 3) the candidate footholds.
      next_states: F(s, a) for each candidate (Candidates.next_states).
      reachable: (n,) bool, whether each candidate can be executed.
      goal_xy: (2,) the goal.
      height_map: the perceived terrain.
      crawl: the gait (its step clearance sets the swing apex).
      weights: RewardWeights (defaults if None).
    """
    w = weights or RewardWeights()
    t = reward_terms(state, candidates_p_WF, next_states, reachable, goal_xy, height_map, crawl, w)
    return (w.progress * t["progress"] - w.swing_collision * t["swing_collision"]
            - w.edge_collision * t["edge_collision"] - w.fall * t["fall_risk"]
            - w.unreachable * t["unreachable"])
