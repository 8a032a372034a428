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
def straddle_terrain(tmp_path):
    """A terrain file whose start puts three feet on an 8 cm block and the right hind one
    below it: within 4 s the nominal crawl gets stuck in a stance with no foothold
    reachable even without stability margin, with the body lowered or turned, and the
    robot is re-placed where it stands."""
    path = tmp_path / "straddle.json"
    path.write_text(json.dumps({
        "format": "footdrake-terrain/1", "name": "straddle", "start": [0, 0], "goal": [1, 0],
        "boxes": [{"center": [0.15, 0.25, 0.04], "size": [0.9, 0.5, 0.08]},
                  {"center": [0.3, -0.25, 0.04], "size": [0.6, 0.5, 0.08]}]}))
    return path
