"""Runs on a Dask cluster: ``--cluster local:N`` or ``--scheduler ADDRESS``.

``evaluate``, ``ladder`` and ``reproduce`` run their walks in local processes by default
(``--jobs N``, joblib).  With ``--scheduler tcp://host:8786`` they submit them to a running
Dask scheduler (``dask scheduler`` and ``dask worker`` on any number of machines); with
``--cluster local:N`` the command starts a ``LocalCluster`` of N worker processes and stops
it at the end.  Either way the client, the command, writes each run's record the moment it
arrives (``evaluate._run_pending``), so an interrupted sweep resumes as with ``--jobs``.

Before the first run the client asks every worker for its fingerprint (footdrake's version,
the SHA-256 of the model file and of each plugin's source, as the worker sees them) and
refuses to start when one differs from its own: a worker with another footdrake or another
model would record runs that look like this evaluation's but are not.  A scheduler that does
not answer within CONNECT_TIMEOUT_S is one line and exit status 2.  A worker that dies in
the middle of a run loses nothing: the scheduler runs the task again on another worker, and
the client records each run once, from the one result it receives.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass

from footdrake.errors import InputError

CONNECT_TIMEOUT_S = 8.0
"""How long a client waits for ``--scheduler`` to answer [s]."""
_LOCAL = re.compile(r"^local:(\d+)$")


@dataclass(frozen=True)
class ClusterSpec:
    """Where the runs go: a scheduler's address, or a LocalCluster of ``workers``."""

    scheduler: str | None = None
    workers: int | None = None

    def __post_init__(self):
        if (self.scheduler is None) == (self.workers is None):
            raise ValueError("give a scheduler address or a number of local workers")


def parse_cluster(value: str) -> ClusterSpec:
    """``local:N`` (N >= 1) as a ClusterSpec; anything else is an InputError."""
    m = _LOCAL.match(str(value))
    if not m or int(m.group(1)) < 1:
        raise InputError("--cluster", str(value), "expected local:N with N >= 1, e.g. local:4 "
                                                  "(or --scheduler ADDRESS for a running one)")
    return ClusterSpec(workers=int(m.group(1)))


def cluster_option(args) -> ClusterSpec | None:
    """The ClusterSpec of a command's ``--cluster`` / ``--scheduler`` options, or None."""
    if getattr(args, "scheduler", None):
        return ClusterSpec(scheduler=str(args.scheduler))
    if getattr(args, "cluster", None):
        return parse_cluster(args.cluster)
    return None


@contextlib.contextmanager
def open_client(spec: ClusterSpec):
    """A ``distributed.Client`` for ``spec``, closed (and a LocalCluster stopped) at the end."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("--cluster" if spec.workers else "--scheduler", "dask",
                         "needs Dask distributed: pip install 'footdrake[cluster]'") from None
    import logging

    # The scheduler's and workers' INFO lines would bury the command's own output.
    logging.getLogger("distributed").setLevel(logging.WARNING)
    if spec.workers is not None:
        # One thread per worker: a walk is single-threaded Python, and two in one process
        # would share the GIL.
        with LocalCluster(n_workers=spec.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            yield client
        return
    try:
        client = Client(spec.scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError("--scheduler", spec.scheduler,
                         f"no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
                         f"({type(e).__name__})") from None
    try:
        yield client
    finally:
        client.close()


def fingerprint(model_path: str | None, plugin_files: Sequence[str]) -> dict:
    """What a worker must share with the client: footdrake's version, the SHA-256 of the
    model file, of the robot file (robot.model.urdf_path) and of each plugin source file
    (None where the file is missing there)."""
    import footdrake
    from footdrake.io import file_sha256

    def sha(path):
        return file_sha256(path) if path is not None and os.path.isfile(path) else None

    from footdrake.robot.model import urdf_path

    return {"footdrake_version": footdrake.__version__, "model_sha256": sha(model_path),
            "robot_sha256": sha(urdf_path()), "plugins": {p: sha(p) for p in plugin_files}}


def fingerprint_problem(mine: dict, workers: dict[str, dict]) -> str | None:
    """The first way a worker's fingerprint differs from the client's, as text, or None."""
    if not workers:
        return "the cluster has no workers"
    for address, theirs in sorted(workers.items()):
        for key in ("footdrake_version", "model_sha256", "robot_sha256"):
            if theirs.get(key) != mine[key]:
                return (f"worker {address} has {key} {theirs.get(key)!r}, this command "
                        f"{mine[key]!r}")
        for path, sha in mine["plugins"].items():
            if theirs.get("plugins", {}).get(path) != sha:
                return f"worker {address} has another {path} (or none)"
    return None


def check_workers(client, model_path: str | None, plugin_files: Sequence[str],
                  source: str) -> None:
    """InputError(source, ...) unless every worker has this command's fingerprint."""
    mine = fingerprint(model_path, plugin_files)
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise InputError(source, "workers", f"no worker joined the scheduler within "
                                            f"{CONNECT_TIMEOUT_S:g} s; no run started") from None
    workers = client.run(fingerprint, model_path, list(plugin_files))
    problem = fingerprint_problem(mine, workers)
    if problem is not None:
        raise InputError(source, "workers", f"{problem}; no run started")
