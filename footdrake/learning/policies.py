"""The learned foothold policies (FootholdPolicy, footdrake/planning/policy.py).

- ``RankingPolicy`` (Kalakrishnan et al. [3]): greedy, the reachable candidate with the
  highest learned ranking R(f) = W^T x(f) (eq. 6).
- ``ValueFunctionPolicy`` (eq. 4 with V* replaced by V-hat of eq. 5):
  argmax_a R(s, a) + gamma V-hat(F(s, a)), R the reward of section III.A
  (planning/reward.py), F(s, a) from ``candidates.next_states``.  ``variant="proposed"``
  uses the value function on linear features plus learned templates (the paper's method),
  ``"lee2006"`` the one on linear features only (Lee et al. [2]).

Both evaluate all candidates in one vectorised batch.  Unreachable candidates are never
chosen while a reachable one exists (for the value policy the reward's unreachable penalty
says the same; skipping them also saves their features): the argmax runs over the reachable
candidates, or over all of them when none is reachable.
"""

from __future__ import annotations

import numpy as np

from footdrake.learning.model import VARIANTS, Model, ranking_features, value_features
from footdrake.planning.candidates import Candidates
from footdrake.planning.reward import reward
from footdrake.planning.state import RobotState
from footdrake.terrain.heightmap import HeightMap


def _pool(candidates: Candidates) -> np.ndarray:
    """Indices the argmax runs over: the reachable candidates, or all if none is."""
    idx = np.flatnonzero(candidates.reachable)
    return idx if idx.size else np.arange(len(candidates))


class RankingPolicy:
    """Greedy argmax of the learned eq. 6 ranking over reachable candidates."""

    name = "ranking"

    def __init__(self, model: Model):
        self.model = model
        self._w = np.asarray(model.ranking_weights, float)

    def scores(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
        """R(f) = W^T x(f) for candidates ``idx`` (default all): (len(idx),)."""
        m = self.model
        idx = np.arange(len(candidates)) if idx is None else np.asarray(idx)
        X = ranking_features(candidates.next_states.take(idx), candidates.p_WF[idx],
                             candidates.p_WF[candidates.nominal_index], goal_xy, height_map,
                             m.feature_config, m.template_config, m.templates)
        return X @ self._w

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray) -> int:
        idx = _pool(candidates)
        return int(idx[np.argmax(self.scores(state, candidates, height_map, goal_xy, idx))])


class ValueFunctionPolicy:
    """Eq. 4: argmax over candidates of R(s, a) + gamma V-hat(F(s, a))."""

    def __init__(self, model: Model, variant: str = "proposed"):
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
        self.model = model
        self.variant = variant
        self.name = variant
        self._value = model.values[variant]
        self._templates = model.templates if variant == "proposed" else None

    def scores(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
        """R(s, a) + gamma V-hat(F(s, a)) for candidates ``idx`` (default all)."""
        m = self.model
        idx = np.arange(len(candidates)) if idx is None else np.asarray(idx)
        nxt = candidates.next_states.take(idx)
        r = reward(state, candidates.p_WF[idx], nxt, candidates.reachable[idx], goal_xy,
                   height_map, m.crawl, m.reward_weights)
        phi = value_features(nxt, goal_xy, height_map, m.template_config, self._templates)
        return r + m.gamma * self._value(phi)

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray) -> int:
        idx = _pool(candidates)
        return int(idx[np.argmax(self.scores(state, candidates, height_map, goal_xy, idx))])
