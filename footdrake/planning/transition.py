"""The state transition F(s, a) of section III.A, vectorised over actions."""

from __future__ import annotations

import numpy as np

from footdrake.gait.crawl import CrawlConfig, body_pose_for_step, next_swing_leg
from footdrake.planning.state import RobotState, StateBatch


def transition(state: RobotState, p_WF_new: np.ndarray, crawl: CrawlConfig) -> StateBatch:
    """F(s, a) for footholds ``p_WF_new`` (n, 3) of the state's swing leg.

    The swing foot lands on its foothold; the next leg of the crawl becomes the swing leg;
    the body goes where the gait will put it for that leg's step (body_pose_for_step).
    """
    p_WF_new = np.asarray(p_WF_new, float).reshape(-1, 3)
    n = p_WF_new.shape[0]
    # Filled in place, not np.repeat / np.full: see footdrake/fastmath.py.
    feet = np.empty((n, 4, 3))
    feet[:] = state.p_WF
    feet[:, state.swing_leg] = p_WF_new
    nxt = next_swing_leg(state.swing_leg)
    p_WB, rpy = body_pose_for_step(feet, nxt, state.rpy_WB[2], crawl)
    legs = np.empty((2, n), np.int64)
    legs[0] = nxt
    legs[1] = state.swing_leg
    return StateBatch(feet, p_WB, rpy, legs[0], legs[1])


def initial_state(p_WF: np.ndarray, yaw: float, crawl: CrawlConfig, swing_leg: int) -> RobotState:
    """The state before the first step: feet standing, body shifted for ``swing_leg``."""
    p_WB, rpy = body_pose_for_step(p_WF, swing_leg, yaw, crawl)
    return RobotState(np.asarray(p_WF, float), p_WB, rpy, int(swing_leg))
