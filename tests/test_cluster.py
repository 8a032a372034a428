"""Runs on a Dask cluster (experiment/cluster.py): options, the workers' fingerprint, a
LocalCluster evaluation equal to the local one, an unreachable scheduler, a killed worker."""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

from footdrake.errors import InputError
from footdrake.experiment.cluster import (
    ClusterSpec,
    fingerprint,
    fingerprint_problem,
    parse_cluster,
)

TINY = ("--terrains", "flat", "--policies", "nominal", "--max-sim-time", "1", "--no-progress")


def test_cluster_options():
    assert parse_cluster("local:3") == ClusterSpec(workers=3)
    for bad in ("local:0", "local:", "tcp://x:8786", "3"):
        with pytest.raises(InputError) as err:
            parse_cluster(bad)
        assert err.value.source == "--cluster", bad


def test_a_worker_with_another_version_model_or_plugin_is_named():
    mine = fingerprint(None, [])
    assert fingerprint_problem(mine, {"tcp://a": dict(mine), "tcp://b": dict(mine)}) is None
    other = dict(mine, footdrake_version="0.0.9")
    assert "tcp://b" in fingerprint_problem(mine, {"tcp://a": mine, "tcp://b": other})
    assert "model_sha256" in fingerprint_problem(
        dict(mine, model_sha256="abc"), {"tcp://a": mine})
    assert "robot_sha256" in fingerprint_problem(
        dict(mine, robot_sha256="abc"), {"tcp://a": mine}), "a worker walking another robot"
    plugin = dict(mine, plugins={"p.py": "123"})
    assert "p.py" in fingerprint_problem(plugin, {"tcp://a": dict(plugin, plugins={})})
    assert "no workers" in fingerprint_problem(mine, {})


@pytest.mark.integration
def test_a_local_cluster_gives_the_local_evaluation(run_cli, tmp_path):
    for name, how in (("local", ("--jobs", "1")), ("dask", ("--cluster", "local:2"))):
        p = run_cli("evaluate", *TINY, "--runs", "2", *how, "--out", tmp_path / name)
        assert p.returncode == 0, p.stderr
    local, dask = (json.loads((tmp_path / n / "summary.json").read_text())
                   for n in ("local", "dask"))
    assert local == dask, "the same runs on Dask must give the same summary"
    assert len(list((tmp_path / "dask" / "runs").glob("*.json"))) == 2


@pytest.mark.integration
def test_an_unreachable_scheduler_is_one_line_within_15_s(run_cli, tmp_path):
    t0 = time.monotonic()
    p = run_cli("evaluate", *TINY, "--runs", "1", "--scheduler", "tcp://127.0.0.1:9",
                "--out", tmp_path / "out")
    assert time.monotonic() - t0 < 15, "the scheduler must be given up on within 15 s"
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "--scheduler: tcp://127.0.0.1:9: no Dask scheduler answered" in p.stderr
    assert not (tmp_path / "out").exists(), "no run started, nothing written"


@pytest.mark.integration
def test_a_worker_killed_mid_run_loses_no_run_and_records_none_twice(tmp_path):
    import subprocess
    import sys

    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        out = tmp_path / "out"
        cmd = subprocess.Popen(
            [sys.executable, "-m", "footdrake", "evaluate", "--terrains", "flat", "--policies",
             "nominal", "--runs", "4", "--max-sim-time", "3", "--no-progress",
             "--scheduler", cluster.scheduler_address, "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # Kill one worker while runs are in flight: after the first record arrives.
        deadline = time.monotonic() + 120
        while not list((out / "runs").glob("*.json")) if (out / "runs").exists() else True:
            assert time.monotonic() < deadline and cmd.poll() is None, cmd.communicate()
            time.sleep(0.2)
        pid = next(iter(client.run(os.getpid).values()))
        os.kill(pid, signal.SIGKILL)
        stdout, stderr = cmd.communicate(timeout=240)
    assert cmd.returncode == 0, stderr
    records = json.loads((out / "runs.json").read_text())
    assert sorted(r["seed"] for r in records) == [0, 1, 2, 3], "every run recorded once"
    assert len(list((out / "runs").glob("*.json"))) == 4
