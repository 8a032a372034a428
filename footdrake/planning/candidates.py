"""Candidate footholds F = {f_1 ... f_n} for the swing leg (section III.A)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footdrake.gait.crawl import CrawlConfig, nominal_foothold_xy
from footdrake.planning.state import RobotState, StateBatch
from footdrake.planning.transition import transition
from footdrake.robot.kinematics import feet_reachable
from footdrake.robot.model import FOOT_RADIUS
from footdrake.terrain.heightmap import HeightMap


@dataclass
class CandidateConfig:
    """A square grid of candidates around the nominal foothold."""

    grid: int = 11
    """Candidates per side: grid * grid candidates (121 by default)."""
    spacing: float = 0.012
    """Distance between neighbouring candidates [m]."""


@dataclass(frozen=True, eq=False)
class Candidates:
    """The candidate footholds of one state.

    Attributes:
      p_WF: (n, 3) foothold positions on the perceived terrain surface (at the height the
        foot sphere rests at: HeightMap.support_height).
      reachable: (n,) whether the leg can reach it during the swing and all four feet stay
        reachable from the body pose that follows (closed-form kinematics, Table 1 limits).
      nominal_index: the candidate at the nominal foothold (grid centre).
      next_states: F(s, f_i) for every candidate, as a StateBatch.
    """

    p_WF: np.ndarray
    reachable: np.ndarray
    nominal_index: int
    next_states: StateBatch

    def __len__(self) -> int:
        return self.p_WF.shape[0]


def make_candidates(state: RobotState, height_map: HeightMap, crawl: CrawlConfig,
                    config: CandidateConfig | None = None) -> Candidates:
    """Builds the candidate grid for the state's swing leg, vectorised over candidates."""
    config = config or CandidateConfig()
    leg = state.swing_leg
    yaw = state.rpy_WB[2]
    center = nominal_foothold_xy(state.p_WF, yaw, leg, crawl)
    k = (np.arange(config.grid) - (config.grid - 1) / 2) * config.spacing
    DX, DY = np.meshgrid(k, k)
    offs = np.stack([DX.ravel(), DY.ravel()], -1)
    c, s = np.cos(yaw), np.sin(yaw)
    xy = center + offs @ np.array([[c, s], [-s, c]])
    p = np.concatenate([xy, height_map.support_height(xy, FOOT_RADIUS)[:, None]], -1)
    nxt = transition(state, p, crawl)
    # Reachable during the swing (from the current body pose) and after it (every foot
    # from the next body pose).
    during = feet_reachable(np.broadcast_to(p[:, None, :], (len(p), 4, 3)), state.p_WB,
                            state.rpy_WB)[:, leg]
    after = feet_reachable(nxt.p_WF, nxt.p_WB, nxt.rpy_WB).all(axis=-1)
    return Candidates(p_WF=p, reachable=during & after,
                      nominal_index=(config.grid * config.grid) // 2, next_states=nxt)
