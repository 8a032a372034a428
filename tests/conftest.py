"""Shared test fixtures."""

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
