"""One writer per output folder (footdrake/lock.py): held, refused, re-entrant, stale."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from footdrake.errors import InputError
from footdrake.lock import LOCK_NAME, output_lock


def _dead_pid() -> int:
    p = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                       capture_output=True, text=True, check=True)
    return int(p.stdout)  # that process has exited


def test_the_lock_names_its_holder_and_goes_away(tmp_path):
    out = tmp_path / "out"
    with output_lock("--out", out):
        doc = json.loads((out / LOCK_NAME).read_text())
        assert doc["pid"] == os.getpid() and doc["host"] == socket.gethostname()
        with output_lock("--out", out):  # re-entrant: reproduce's evaluate
            assert (out / LOCK_NAME).exists()
        assert (out / LOCK_NAME).exists(), "the inner release must not free the outer hold"
        (out / "record.json").write_text("{}")
    assert not (out / LOCK_NAME).exists()
    assert (out / "record.json").exists()


def test_a_folder_made_for_a_refused_command_is_removed(tmp_path):
    with pytest.raises(ValueError):
        with output_lock("--out", tmp_path / "new"):
            raise ValueError("refused before writing anything")
    assert not (tmp_path / "new").exists()


def test_a_running_holder_refuses_a_second_writer_and_a_dead_one_is_taken_over(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK_NAME).write_text(json.dumps(
            {"pid": holder.pid, "host": socket.gethostname(), "command": "footdrake evaluate"}))
        with pytest.raises(InputError) as err:
            with output_lock("--out", out):
                pass
        assert err.value.source == "--out" and str(holder.pid) in err.value.message
    finally:
        holder.kill()
        holder.wait()
    (out / LOCK_NAME).write_text(json.dumps(
        {"pid": _dead_pid(), "host": socket.gethostname(), "command": "killed"}))
    with output_lock("--out", out):
        assert json.loads((out / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (out / LOCK_NAME).exists()


def test_evaluate_refuses_a_folder_another_command_holds(run_cli, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK_NAME).write_text(json.dumps(
            {"pid": holder.pid, "host": socket.gethostname(), "command": "footdrake ladder"}))
        for args in (("evaluate", "--terrains", "flat", "--policies", "nominal", "--runs", "1"),
                     ("ladder", "--policies", "nominal", "--kinds", "mesa", "--heights", "0.02",
                      "--runs", "1")):
            p = run_cli(*args, "--max-sim-time", "1", "--out", out)
            assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
            assert f"--out: {out}: in use by process {holder.pid}" in p.stderr, p.stderr
        assert sorted(x.name for x in out.iterdir()) == [LOCK_NAME], "nothing else written"
    finally:
        holder.kill()
        holder.wait()
