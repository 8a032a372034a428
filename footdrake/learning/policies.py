"""The learned foothold policies (FootholdPolicy, footdrake/planning/policy.py).

- ``RankingPolicy`` (Kalakrishnan et al. [3]): greedy, the reachable candidate with the
  highest learned ranking R(f) = W^T x(f) (eq. 6).
- ``ValueFunctionPolicy`` (eq. 4 with V* replaced by V-hat of eq. 5):
  argmax_a R(s, a) + gamma V-hat(F(s, a)), R the reward of section III.A
  (planning/reward.py), F(s, a) from ``candidates.next_states``.  ``variant="proposed"``
  uses the value function on linear features plus learned templates (the paper's method),
  ``"lee2006"`` the one on linear features only (Lee et al. [2]).

Both evaluate all candidates in one vectorised batch.  The template part of their scores is
a weighted sum that depends on the foothold's cell alone; ``prepare(height_map)``, called
once when the planner is built, computes it for every cell of the perceived map
(learning/template_layer.py), and decisions on that map read it instead of recomputing
it (the same numbers, see template_scores).  Unreachable candidates are never
chosen while a reachable one exists (for the value policy the reward's unreachable penalty
says the same; skipping them also saves their features): the argmax runs over the reachable
candidates, or over all of them when none is reachable.
"""

from __future__ import annotations

import weakref

import numpy as np

from footdrake.gait.crawl import CrawlConfig
from footdrake.learning.features import (
    LINEAR_FEATURE_NAMES,
    linear_features,
    prepare_step_edges,
)
from footdrake.learning.model import VARIANTS, Model, ranking_features
from footdrake.learning.template_layer import TemplateScoreLayer, template_scores
from footdrake.learning.templates import TemplateLibrary
from footdrake.planning.candidates import Candidates
from footdrake.planning.reward import prepare_reward_layers, reward
from footdrake.planning.state import RobotState
from footdrake.robot.model import FOOT_RADIUS
from footdrake.terrain.heightmap import HeightMap

_NO_TEMPLATES = TemplateLibrary({})


def _pool(candidates: Candidates) -> np.ndarray | None:
    """Indices the argmax runs over: the reachable candidates, or None (all of them) when
    every candidate or none is reachable."""
    idx = candidates.reachable.nonzero()[0]
    return idx if 0 < idx.size < len(candidates) else None


def _subset(candidates: Candidates, idx: np.ndarray | None):
    """(footholds, next states, reachable) of the candidates ``idx``; None is all of them,
    as they are (no copy)."""
    if idx is None:
        return candidates.p_WF, candidates.next_states, candidates.reachable
    idx = np.asarray(idx)
    return candidates.p_WF[idx], candidates.next_states.take(idx), candidates.reachable[idx]


def _argmax(scores: np.ndarray, idx: np.ndarray | None) -> int:
    """The candidate with the highest score, ``scores`` over the pool ``idx`` (_pool)."""
    k = int(scores.argmax())
    return k if idx is None else int(idx[k])


class RankingPolicy:
    """Greedy argmax of the learned eq. 6 ranking over reachable candidates."""

    name = "ranking"

    def __init__(self, model: Model):
        self.model = model
        w = np.asarray(model.ranking_weights, float)
        # W^T x = (weights of the hand-designed features) . x_hand + (template weights) . k
        # (ranking_feature_names: the templates' columns come last).
        t = len(model.templates)
        self._w_hand, self._w_templates = w[:len(w) - t], w[len(w) - t:]
        self._layers = _Layers(model, model.templates, self._w_templates)

    def prepare(self, height_map: HeightMap) -> None:
        """Computes the template scores for every cell of ``height_map`` (once per map) and
        the step-edge layers of the foothold features."""
        self._layers.prepare(height_map)
        cfg = self.model.feature_config
        prepare_step_edges(height_map, 0.5 * cfg.large_size, cfg.edge_threshold)

    def scores(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
        """R(f) = W^T x(f) for candidates ``idx`` (default all): (len(idx),)."""
        m = self.model
        p, nxt, _ = _subset(candidates, idx)
        X = ranking_features(nxt, p,
                             candidates.p_WF[candidates.nominal_index], goal_xy, height_map,
                             m.feature_config, m.template_config, _NO_TEMPLATES)
        return X @ self._w_hand + template_scores(m.templates, height_map, p, m.template_config,
                                                  self._w_templates, self._layers.get(height_map))

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray) -> int:
        idx = _pool(candidates)
        return _argmax(self.scores(state, candidates, height_map, goal_xy, idx), idx)


class ValueFunctionPolicy:
    """Eq. 4: argmax over candidates of R(s, a) + gamma V-hat(F(s, a))."""

    def __init__(self, model: Model, variant: str = "proposed", crawl: CrawlConfig | None = None):
        """``crawl``: the gait the robot walks, whose swing the reward predicts (default: the
        model's, the gait its demonstrations were made with)."""
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
        self.model = model
        self.crawl = crawl if crawl is not None else model.crawl
        self.variant = variant
        self.name = variant
        # phi = the linear features, then for "proposed" the templates at the last-placed
        # foot (model.value_features); the templates' weighted sum comes from template_scores.
        self._value = model.values[variant]
        self._w_templates = self._value.tail_weights(len(LINEAR_FEATURE_NAMES))
        self._templates = model.templates if variant == "proposed" else None
        self._layers = _Layers(model, self._templates or _NO_TEMPLATES, self._w_templates)

    def prepare(self, height_map: HeightMap) -> None:
        """Computes the template part of V-hat for every cell of ``height_map`` (once per
        map; none for lee2006) and the map layers the reward reads."""
        self._layers.prepare(height_map)
        prepare_reward_layers(height_map, self.model.reward_weights)

    def scores(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray, idx: np.ndarray | None = None) -> np.ndarray:
        """R(s, a) + gamma V-hat(F(s, a)) for candidates ``idx`` (default all)."""
        m = self.model
        p, nxt, ok = _subset(candidates, idx)
        r = reward(state, p, nxt, ok, goal_xy, height_map, self.crawl, m.reward_weights)
        tail = 0.0
        if self._templates is not None and len(self._templates):
            tail = template_scores(self._templates, height_map, nxt.p_WF_moved,
                                   m.template_config, self._w_templates,
                                   self._layers.get(height_map))
        return r + m.gamma * self._value.from_parts(linear_features(nxt, goal_xy, height_map),
                                                    tail)

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray) -> int:
        idx = _pool(candidates)
        return _argmax(self.scores(state, candidates, height_map, goal_xy, idx), idx)


class _Layers:
    """A policy's template-score layers (TemplateScoreLayer), one per prepared height map,
    held only as long as the map itself is."""

    def __init__(self, model: Model, templates: TemplateLibrary, weights: np.ndarray):
        self._args = (model.template_config, templates, weights)
        self._by_map: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def prepare(self, height_map: HeightMap) -> None:
        cfg, templates, weights = self._args
        if len(templates) and height_map not in self._by_map:
            self._by_map[height_map] = TemplateScoreLayer.build(templates, height_map, cfg,
                                                                weights, FOOT_RADIUS)

    def get(self, height_map: HeightMap) -> TemplateScoreLayer | None:
        return self._by_map.get(height_map)
