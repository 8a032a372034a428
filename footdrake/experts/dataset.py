"""Expert demonstrations (section III.B): one demonstration is one state, its candidate
set and the expert's choice.  File format ``footdrake-demos/1`` (JSON)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from footdrake.gait.crawl import CrawlConfig
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.state import RobotState
from footdrake.terrain.heightmap import HeightMap, PerceptionConfig
from footdrake.terrain.terrain import Terrain

DEMOS_FORMAT = "footdrake-demos/1"


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One expert choice.

    Attributes:
      terrain: the (true) terrain the state is on; its name keys the file's terrain table.
      height_map_seed: perception seed; the perceived map is
        ``perception.perceive(terrain, height_map_seed)`` of the owning DemoSet.
      goal_xy: (2,) the goal the robot walks to.
      state: the planning state s.
      candidates_p_WF: (n, 3) the candidate footholds F offered to the expert.
      reachable: (n,) bool, the candidates' reachability flags.
      chosen: index of the expert's choice f_c (a reachable candidate).
      expert: "oracle" or "interactive".
    """

    terrain: Terrain
    height_map_seed: int
    goal_xy: np.ndarray
    state: RobotState
    candidates_p_WF: np.ndarray
    reachable: np.ndarray
    chosen: int
    expert: str = "oracle"


@dataclass(frozen=True, eq=False)
class DemoSet:
    """A dataset of demonstrations with the settings they were made with."""

    demonstrations: tuple[Demonstration, ...]
    crawl: CrawlConfig = field(default_factory=CrawlConfig)
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)

    def height_map(self, demo: Demonstration) -> HeightMap:
        """The perceived height map the expert saw for ``demo``."""
        return self.perception.perceive(demo.terrain, demo.height_map_seed)

    def __len__(self) -> int:
        return len(self.demonstrations)
