"""A foothold policy of your own, as a plugin: the reachable candidate farthest from a step
edge (up to 3 cm away), and among those the nearest to the nominal stride.

    footdrake walk --terrain terrain1 --policy examples/edge_avoiding_policy.py:EdgeAvoidingPolicy
    footdrake evaluate --policies examples/edge_avoiding_policy.py:EdgeAvoidingPolicy nominal \\
        --terrains terrain1 terrain2 --runs 3 --jobs 2 --out edge_vs_nominal

Any ``FILE.py:FACTORY`` or ``MODULE:FACTORY`` works the same way (docs/policies.md).  The
factory, here the class, is called with the keyword arguments it accepts among
``model_path`` and ``sim``; this one takes neither.  The policy sees what every planner
sees: the planning state, the candidates (with their reachability and next
states) and the perceived height map, never the true terrain.
"""

from __future__ import annotations

import numpy as np

from footdrake.learning.features import prepare_step_edges, step_edge_distance


class EdgeAvoidingPolicy:
    """Greedy: maximise min(edge distance, clearance) - nominal_weight * nominal distance."""

    name = "edge_avoiding"

    def __init__(self, clearance: float = 0.03, edge_threshold: float = 0.012,
                 nominal_weight: float = 0.1):
        self.clearance = clearance
        self.edge_threshold = edge_threshold
        self.nominal_weight = nominal_weight

    def prepare(self, height_map) -> None:
        # Called once per run by the FootholdPlanner: the map's step-edge layers, so that
        # decisions only read them.
        prepare_step_edges(height_map, self.clearance, self.edge_threshold)

    def scores(self, state, candidates, height_map, goal_xy) -> np.ndarray:
        # Optional: a recording (--html) colours the candidates by these, red to green.
        p = candidates.p_WF
        edge = step_edge_distance(height_map, p[:, :2], self.clearance, self.edge_threshold)
        nominal = np.linalg.norm(p[:, :2] - p[candidates.nominal_index, :2], axis=-1)
        return np.minimum(edge, self.clearance) - self.nominal_weight * nominal

    def choose(self, state, candidates, height_map, goal_xy) -> int:
        if not candidates.reachable.any():
            return candidates.nominal_index
        score = self.scores(state, candidates, height_map, goal_xy)
        return int(np.argmax(np.where(candidates.reachable, score, -np.inf)))
