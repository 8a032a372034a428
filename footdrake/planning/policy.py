"""The foothold-policy interface and the ``nominal`` policy.

A policy maps (state, candidates, perceived height map, goal) to the index of the chosen
candidate.  Learned policies (``ranking``, ``lee2006``, ``proposed``) and the ``expert``
plug into the FootholdPlanner through this interface.
"""

from __future__ import annotations

import operator
from typing import Protocol

import numpy as np

from footdrake.planning.candidates import Candidates
from footdrake.planning.state import RobotState
from footdrake.terrain.heightmap import HeightMap


class FootholdPolicy(Protocol):
    """Chooses a foothold among candidates.

    A policy may also define ``prepare(height_map)``: the FootholdPlanner calls it once
    when it is built, with the run's perceived map, for work that depends on the map alone
    (the learned policies' template layers).  Decisions must give the same answer with or
    without it.  And it may define ``scores(state, candidates, height_map, goal_xy)``, its
    score of every candidate, (n,), higher is better: a walk saved as a Meshcat recording
    colours the candidates by it (planning/decision_log.py); the built-in policies have one.
    """

    name: str

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray) -> int:
        """Returns the index of the chosen candidate."""
        ...


class PolicyChoiceError(ValueError):
    """A policy's ``choose`` returned something that is not the index of a candidate (or
    its ``scores``, ``method``, something that is not one score per candidate); ``what``
    says what it returned and what was expected."""

    def __init__(self, what: str, method: str = "choose"):
        super().__init__(f"{method}() {what}")
        self.what = what
        self.method = method

    def __reduce__(self):
        # Rebuilt from its arguments: an evaluation's worker process hands the error back.
        return type(self), (self.what, self.method)


def candidate_index(choice, n_candidates: int) -> int:
    """``choice`` (what a policy's ``choose`` returned) as a candidate index, or
    PolicyChoiceError: it must be an integer (a Python or numpy one, not a bool, a float
    or a string) in 0 ... n_candidates - 1.  Indexing with it unchecked would take -1 as
    the last candidate and 2.5 as the third."""
    try:
        k = None if isinstance(choice, bool) else operator.index(choice)
    except TypeError:
        k = None
    if k is None or not 0 <= k < n_candidates:
        raise PolicyChoiceError(f"returned {choice!r}; a candidate index is an integer in "
                                f"0-{n_candidates - 1}")
    return k


class NominalPolicy:
    """The reachable candidate nearest the nominal stride; no learning, blind to terrain."""

    name = "nominal"

    def scores(self, state, candidates, height_map, goal_xy) -> np.ndarray:
        """Minus each candidate's xy distance to the nominal foothold [m] (n,)."""
        return -np.linalg.norm(
            candidates.p_WF[:, :2] - candidates.p_WF[candidates.nominal_index, :2], axis=-1)

    def choose(self, state, candidates, height_map, goal_xy) -> int:
        s = np.where(candidates.reachable, self.scores(state, candidates, height_map, goal_xy),
                     -np.inf)
        return int(np.argmax(s)) if np.isfinite(s).any() else candidates.nominal_index
