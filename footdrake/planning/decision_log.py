"""What the planner decided at each step, kept for recordings and analysis.

A Decision holds one step's candidate footholds, which of them were reachable, the
policy's score of each and the one it chose.  The FootholdPlanner keeps them only when
asked to (``FootholdPlanner.decisions``: a walk saved as a Meshcat recording draws them,
sim/recording.draw_decisions), since scoring the candidates a second time for the record
costs about as much as the decision itself.  The scores come from the policy's optional
``scores`` method (policy_scores); the decision itself never depends on them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footdrake.planning.candidates import Candidates
from footdrake.planning.policy import PolicyChoiceError
from footdrake.planning.state import RobotState
from footdrake.terrain.heightmap import HeightMap


@dataclass(frozen=True, eq=False)
class Decision:
    """One foothold decision.

    Attributes:
      t_start: when the step it planned begins [s] (the shift, then the swing).
      duration: how long that step lasts [s].
      leg: the swing leg (index into LEGS).
      p_WF: (n, 3) the candidate footholds.
      reachable: (n,) whether each candidate was reachable (Candidates.reachable).
      chosen: the index of the candidate the policy chose.
      scores: (n,) the policy's score of each candidate, higher is better (nan where it
        gave none), or None for a policy without a ``scores`` method.
    """

    t_start: float
    duration: float
    leg: int
    p_WF: np.ndarray
    reachable: np.ndarray
    chosen: int
    scores: np.ndarray | None = None

    @property
    def t_end(self) -> float:
        return self.t_start + self.duration


def policy_scores(policy, state: RobotState, candidates: Candidates, height_map: HeightMap,
                  goal_xy: np.ndarray) -> np.ndarray | None:
    """The policy's scores of every candidate, (n,) floats, higher is better, or None when
    the policy has no ``scores(state, candidates, height_map, goal_xy)`` method (the
    learned policies' eq. 4 and eq. 6 scores, the oracle's negated search value and the
    nominal policy's negated distance to the nominal foothold all have one).  Infinite
    scores (a candidate the policy rules out) become nan; anything but one number per
    candidate is a PolicyChoiceError (for a plugin, one line naming it)."""
    scores = getattr(policy, "scores", None)
    if scores is None:
        return None
    n = len(candidates)
    got = scores(state, candidates, height_map, goal_xy)
    try:
        s = np.array(got, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise PolicyChoiceError(f"returned {type(got).__name__}; expected {n} numbers, one "
                                "per candidate", "scores") from None
    if s.shape != (n,):
        raise PolicyChoiceError(f"returned {s.size} values; expected {n}, one per candidate",
                                "scores")
    s[~np.isfinite(s)] = np.nan
    return s


def make_decision(policy, state: RobotState, candidates: Candidates, chosen: int,
                  t_start: float, duration: float, height_map: HeightMap,
                  goal_xy: np.ndarray) -> Decision:
    """The Decision of ``policy`` choosing candidate ``chosen`` for the step that begins at
    ``t_start`` (its scores computed again: policy_scores)."""
    return Decision(float(t_start), float(duration), int(state.swing_leg),
                    np.array(candidates.p_WF, float), np.array(candidates.reachable, bool),
                    int(chosen), policy_scores(policy, state, candidates, height_map, goal_xy))
