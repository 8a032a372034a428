"""Shared test fixtures."""

import json
import os
import subprocess
import sys

import pytest

# Drake prints a harmless warning about half spaces and deformable contact; keep logs quiet.
os.environ.setdefault("SPDLOG_LEVEL", "error")


@pytest.fixture
def run_cli():
    """Runs ``python -m footdrake ARGS`` and returns the CompletedProcess."""

    def run(*args, cwd=None, timeout=600):
        return subprocess.run([sys.executable, "-m", "footdrake", *map(str, args)],
                              capture_output=True, text=True, cwd=cwd, timeout=timeout)

    return run


@pytest.fixture
def cliff_terrain(tmp_path):
    """A terrain file whose start stands the robot on a 15 cm platform that ends 27 cm
    ahead of it, with the goal beyond: within 4 s the nominal crawl reaches the edge,
    where no foothold is reachable, not even without stability margin, with the body
    lowered or turned (a 15 cm drop is beyond the 13 cm leg), and the robot is re-placed
    where it stands."""
    path = tmp_path / "cliff.json"
    path.write_text(json.dumps({
        "format": "footdrake-terrain/1", "name": "cliff", "start": [0, 0], "goal": [1, 0],
        "boxes": [{"center": [-0.315, 0, 0.075], "size": [1.17, 1.0, 0.15]}]}))
    return path


@pytest.fixture
def stand():
    """``stand(cfg, t)``: the robot standing on flat ground (the planner takes no step
    before t) simulated for t seconds; returns the walk diagram and the plant context."""

    def run(cfg, t):
        import dataclasses

        import numpy as np
        from pydrake.systems.analysis import Simulator

        from footdrake.planning.policy import NominalPolicy
        from footdrake.sim.diagram import MakeWalkDiagram, set_walk_pose, standing_pose
        from footdrake.terrain.builtin import get_builtin

        cfg = dataclasses.replace(cfg, settle_time=max(cfg.settle_time, t + 1.0))
        terrain = get_builtin("flat")
        pose = standing_pose(terrain, np.zeros(2), 0.0, cfg)
        walk = MakeWalkDiagram(cfg, terrain, NominalPolicy(),
                               cfg.perception.perceive(terrain, 0), np.array(terrain.goal), pose)
        sim = Simulator(walk.diagram)
        set_walk_pose(walk, sim.get_mutable_context(), pose)
        sim.AdvanceTo(t)
        return walk, walk.plant.GetMyContextFromRoot(sim.get_context()), pose

    return run
