"""The foothold-policy interface and the ``nominal`` policy.

A policy maps (state, candidates, perceived height map, goal) to the index of the chosen
candidate.  Learned policies (``ranking``, ``lee2006``, ``proposed``) and the ``expert``
plug into the FootholdPlanner through this interface.
"""

from __future__ import annotations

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
    without it.
    """

    name: str

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap,
               goal_xy: np.ndarray) -> int:
        """Returns the index of the chosen candidate."""
        ...


class NominalPolicy:
    """The reachable candidate nearest the nominal stride; no learning, blind to terrain."""

    name = "nominal"

    def choose(self, state, candidates, height_map, goal_xy) -> int:
        d = np.linalg.norm(candidates.p_WF[:, :2] - candidates.p_WF[candidates.nominal_index, :2],
                           axis=-1)
        d = np.where(candidates.reachable, d, np.inf)
        return int(np.argmin(d)) if np.isfinite(d).any() else candidates.nominal_index
