"""A two-step check on top of eq. 4, as a plugin: skip footholds that lead to a dead end.

    footdrake evaluate --policies examples/dead_end_veto_policy.py:Proposed proposed \\
        --terrains train_stairs_0 train_blocks_0 --runs 3 --jobs 2 --out veto

Some of the experiment's falls are a robot left with no reachable foothold (docs/results.md;
most of them were, before the IK's nearest pose),
which the one-step lookahead of eq. 4 does not see coming. This policy ranks the
candidates as the value policy does (R + gamma V-hat), then walks down that ranking and
takes the first candidate after which the next leg of the crawl (or, with
``recovery_other_legs``, another leg) still has a reachable candidate, as the planner
would look for one (its recovery loop: the stability margin relaxed down to zero, the
body lowered and turned).  If none of the first ``depth`` candidates passes, it takes
the value policy's own choice.

``Proposed`` and ``Lee2006`` are the factories, for the two value functions; each gets the
``--model`` file (default: the bundled model) and the walk's SimConfig.
"""

from __future__ import annotations

import numpy as np

from footdrake.learning.model import default_model_path, load_model
from footdrake.learning.policies import ValueFunctionPolicy
from footdrake.planning.step_planner import PlanningProblem, candidates_for_some_leg


class DeadEndVetoPolicy:
    """Eq. 4's ranking, skipping candidates whose next state has no reachable foothold."""

    def __init__(self, value_policy: ValueFunctionPolicy, sim, depth: int = 8):
        self.value_policy = value_policy
        self.sim = sim
        self.depth = depth
        self.name = f"{value_policy.name}+veto"
        self.vetoed = 0
        """How many times the first-ranked candidate was skipped (a diagnostic)."""

    def prepare(self, height_map) -> None:
        self.value_policy.prepare(height_map)

    def choose(self, state, candidates, height_map, goal_xy) -> int:
        scores = self.value_policy.scores(state, candidates, height_map, goal_xy)
        reachable = np.flatnonzero(candidates.reachable)
        if reachable.size == 0:
            return int(np.argmax(scores))
        ranked = reachable[np.argsort(-scores[reachable], kind="stable")]
        problem = PlanningProblem.for_walk(self.sim, height_map, goal_xy)
        yaw = float(state.rpy_WB[2])
        for rank, k in enumerate(ranked[:self.depth]):
            nxt = candidates.next_states[int(k)]
            _, after = candidates_for_some_leg(nxt.p_WF, yaw, nxt.swing_leg, problem)
            if after.reachable.any():
                self.vetoed += rank > 0
                return int(k)
        return int(ranked[0])


def _make(variant: str, model_path=None, sim=None):
    from footdrake.sim.config import SimConfig

    sim = sim or SimConfig()
    model = load_model(model_path or default_model_path())
    return DeadEndVetoPolicy(ValueFunctionPolicy(model, variant, crawl=sim.crawl), sim)


def Proposed(model_path=None, sim=None):  # noqa: N802 (a factory named as its policy)
    """The proposed value function (linear features + templates), with the veto."""
    return _make("proposed", model_path, sim)


def Lee2006(model_path=None, sim=None):  # noqa: N802
    """The lee2006 value function (linear features only), with the veto."""
    return _make("lee2006", model_path, sim)
