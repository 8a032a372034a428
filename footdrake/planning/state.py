"""The planning state s of section III.A: the four feet, the body pose, the swing leg.

``RobotState`` is one state; ``StateBatch`` holds n states as stacked arrays so that
features, rewards and the value function are evaluated for all candidates at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class RobotState:
    """One planning state.

    Attributes:
      p_WF: (4, 3) foothold positions (on the terrain surface), legs LF RF LH RH.
      p_WB: (3,) body-centre position (the body's origin is its centre of mass).
      rpy_WB: (3,) body roll, pitch, yaw.
      swing_leg: index (into LEGS) of the leg that moves next.
    """

    p_WF: np.ndarray
    p_WB: np.ndarray
    rpy_WB: np.ndarray
    swing_leg: int

    def as_batch(self) -> StateBatch:
        """A one-state batch; the last-placed leg is the one before the swing leg."""
        from footdrake.gait.crawl import previous_swing_leg

        return StateBatch(self.p_WF[None], self.p_WB[None], self.rpy_WB[None],
                          np.array([self.swing_leg]),
                          np.array([previous_swing_leg(self.swing_leg)]))

    def to_dict(self) -> dict:
        return {"p_WF": self.p_WF.tolist(), "p_WB": self.p_WB.tolist(),
                "rpy_WB": self.rpy_WB.tolist(), "swing_leg": int(self.swing_leg)}

    @staticmethod
    def from_dict(d: dict) -> RobotState:
        return RobotState(np.asarray(d["p_WF"], float).reshape(4, 3),
                          np.asarray(d["p_WB"], float).reshape(3),
                          np.asarray(d["rpy_WB"], float).reshape(3), int(d["swing_leg"]))


@dataclass(frozen=True, eq=False)
class StateBatch:
    """n planning states as arrays: p_WF (n, 4, 3), p_WB (n, 3), rpy_WB (n, 3),
    swing_leg (n,) the leg that moves next, moved_leg (n,) the leg placed last."""

    p_WF: np.ndarray
    p_WB: np.ndarray
    rpy_WB: np.ndarray
    swing_leg: np.ndarray
    moved_leg: np.ndarray

    def __len__(self) -> int:
        return self.p_WF.shape[0]

    def take(self, idx) -> StateBatch:
        """The sub-batch of states ``idx`` (with the derived quantities already computed)."""
        idx = np.asarray(idx)
        sub = StateBatch(self.p_WF[idx], self.p_WB[idx], self.rpy_WB[idx],
                         self.swing_leg[idx], self.moved_leg[idx])
        for name in _DERIVED:
            if name in self.__dict__:
                sub.__dict__[name] = self.__dict__[name][idx]
        return sub

    @cached_property
    def R_WB(self) -> np.ndarray:
        """(n, 3, 3) the body rotations (robot.kinematics.rpy_to_matrix), computed once."""
        from footdrake.robot.kinematics import rpy_to_matrix

        return rpy_to_matrix(self.rpy_WB)

    def __getitem__(self, i: int) -> RobotState:
        return RobotState(self.p_WF[i], self.p_WB[i], self.rpy_WB[i], int(self.swing_leg[i]))

    @cached_property
    def support_margin(self) -> np.ndarray:
        """(n,) the static stability margin each state keeps while its swing leg swings:
        the body centre's signed distance inside the other three feet's support triangle
        (computed once, shared by the reward and the features)."""
        from footdrake.gait.crawl import stance_triangle, support_margin

        return support_margin(self.p_WB[:, :2], stance_triangle(self.p_WF, self.swing_leg))

    @cached_property
    def p_BF(self) -> np.ndarray:
        """(n, 4, 3) the foot-sphere centres in each state's body frame
        (robot.kinematics.points_in_body), computed once: the reachability test of the
        candidates and the kinematic features both read them."""
        from footdrake.robot.kinematics import points_in_body

        return points_in_body(self.p_WF, self.p_WB, self.R_WB)

    def feet_goal_distance(self, goal_xy: np.ndarray) -> np.ndarray:
        """(n,) mean xy distance of each state's feet to ``goal_xy``
        (learning.features.feet_goal_distance), computed once per goal: the reward's
        progress term and the progress feature both read it."""
        from footdrake.learning.features import feet_goal_distance

        key = (float(goal_xy[0]), float(goal_xy[1]))
        memo = self.__dict__.setdefault("_feet_goal_distance", {})
        if key not in memo:
            memo[key] = feet_goal_distance(self.p_WF, goal_xy)
        return memo[key]

    @property
    def p_WF_moved(self) -> np.ndarray:
        """(n, 3) the foothold of the leg placed last (where templates are evaluated)."""
        return self.p_WF[np.arange(len(self)), self.moved_leg]


_DERIVED = ("R_WB", "support_margin", "p_BF")
"""StateBatch's cached per-state quantities (cached_property: the arrays are never written)."""
