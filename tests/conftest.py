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
