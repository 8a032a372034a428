"""The paper's evaluation (section IV.C, DESIGN.md section 4): policies x terrains x runs.

Run k of a (terrain, policy) pair uses seed ``seed + k``.  Runs go to parallel workers
(joblib); each worker takes plain arguments and builds its own Drake diagram through
``footdrake.sim.walk.run_walk``, because pydrake objects do not pickle.  Every finished
run is saved at once as its own record file ``OUT/runs/<terrain>__<policy>__seed<k>.json``
so an interrupted evaluation loses nothing, and a rerun with the same ``--out`` only runs
what is missing.  Records made under another configuration (model file, max_sim_time,
terrain file contents, SimConfig, footdrake version) are refused rather than mixed in.

Outputs in OUT (DESIGN.md section 3, ``evaluate --out DIR``): runs.csv, runs.json,
summary.json, tables.md, collisions.png, falls.png.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import footdrake
from footdrake.errors import InputError, check_config
from footdrake.experiment.summary import (
    RECORD_KEYS,
    plot_counts,
    summarize,
    tables_markdown,
    write_runs_csv,
)
from footdrake.io import (
    atomic_write_json,
    atomic_write_text,
    check_format,
    check_output_dir,
    file_sha256,
    first_difference,
    load_json,
    reported_as,
)
from footdrake.lock import output_lock
from footdrake.planning.registry import (
    LEARNED_POLICIES,
    check_policy,
    policy_label,
    policy_source_sha256,
)
from footdrake.robot.model import bundled_urdf_path, urdf_path
from footdrake.sim.record import record_problem
from footdrake.terrain.builtin import resolve_terrain

RUN_FORMAT = "footdrake-run/1"
SUMMARY_FORMAT = "footdrake-evaluate/1"

TEST_TERRAINS = ("terrain1", "terrain2", "terrain3", "terrain4")

# The fields of a run's configuration that must agree between a recorded run and a
# rerun for the recorded result to be reused.
_CHECKED_CONFIG = ("model_sha256", "max_sim_time", "terrain_sha256", "policy_sha256", "sim",
                   "footdrake_version", "robot_sha256")

OUTPUT_FILES = ("runs.csv", "runs.json", "summary.json", "tables.md", "collisions.png",
                "falls.png")


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid.

    Attributes:
      terrain: the terrain as given (built-in name or terrain file path).
      label: the terrain's name in file names (the built-in name or the file's stem).
      policy: a built-in policy or a plugin (planning/registry.py).
      seed: the run's seed (``seed + k`` for run k).
    """

    terrain: str
    label: str
    policy: str
    seed: int

    @property
    def name(self) -> str:
        """File stem shared by the run's record file and its recording."""
        return f"{self.label}__{policy_label(self.policy)}__seed{self.seed}"


def is_terrain_file(spec: str) -> bool:
    """Whether a --terrains entry names a terrain file (an existing file or a name ending
    in .json) rather than a built-in terrain (the rule of ``resolve_terrain``)."""
    return os.path.isfile(spec) or spec.lower().endswith(".json")


def terrain_label(spec: str) -> str:
    """The terrain's name in file names: a built-in name as is, a file by its stem, with
    anything but letters, digits, '.', '-' and '_' replaced by '_'."""
    base = Path(spec).stem if is_terrain_file(spec) else spec
    return re.sub(r"[^A-Za-z0-9._-]", "_", base) or "terrain"


def resolve_model(model: str | None) -> tuple[str | None, str | None]:
    """(path to pass to the workers, its SHA-256), for ``--model`` or the bundled model.

    A missing ``--model`` file is an InputError.  Without ``--model`` and without a bundled
    model both are None (policies that need a model then fail in the simulator).
    """
    if model is None:
        # Imported here: the learning stack (scikit-learn, pydrake's solvers) takes about a
        # second to load, which a bad --terrains or --out should not wait for.
        from footdrake.learning.model import default_model_path

        bundled = default_model_path()
        path = str(bundled) if bundled.is_file() else None
    else:
        if not os.path.isfile(model):
            raise InputError("--model", str(model), "no such file")
        path = str(model)
    return path, (file_sha256(path) if path is not None else None)


def plan_runs(terrains: Sequence[str], policies: Sequence[str], runs: int,
              seed: int) -> list[RunSpec]:
    """The grid in its canonical order: terrain, then policy (as given), then seed.

    Raises InputError for an unknown or repeated policy, a repeated terrain, two terrains
    or two policies with the same file-name label, or non-positive counts.
    """
    if not terrains:
        raise InputError("--terrains", "(value)", "at least one terrain is needed")
    if not policies:
        raise InputError("--policies", "(value)", "at least one policy is needed")
    if int(runs) < 1:
        raise InputError("--runs", str(runs), "must be >= 1")
    if int(seed) < 0:
        raise InputError("--seed", str(seed), "must be >= 0")
    for p in policies:
        check_policy(p, "--policies")
    for what, values in (("--policies", policies), ("--terrains", terrains)):
        check_distinct(what, values)
    check_distinct("--terrains", terrains, terrain_label)
    check_distinct("--policies", policies, policy_label)
    return [RunSpec(t, terrain_label(t), p, int(seed) + k)
            for t in terrains for p in policies for k in range(int(runs))]


def check_distinct(what: str, values: Sequence, label=None) -> None:
    """InputError(what, ...) for a value given twice, or, with ``label``, for two values
    that would share a file name (``label(value)``)."""
    if label is None:
        if len(set(values)) != len(values):
            dup = next(v for v in values if list(values).count(v) > 1)
            raise InputError(what, str(dup), "given more than once")
        return
    labels: dict[str, str] = {}
    for v in values:
        lab = label(v)
        if lab in labels:
            raise InputError(what, str(v),
                             f"same file name {lab!r} as {labels[lab]!r}; rename one")
        labels[lab] = v


def _validate_terrains(terrains: Sequence[str]) -> dict[str, str | None]:
    """Fails fast on bad terrains (before any worker starts); returns the SHA-256 of each
    terrain file (None for built-in terrains)."""
    hashes: dict[str, str | None] = {}
    for t in terrains:
        if is_terrain_file(t):
            if not os.path.isfile(t):
                raise InputError(str(t), "file", "no such file")
            hashes[t] = file_sha256(t)
        else:
            hashes[t] = None
        resolve_terrain(t, "--terrains")  # raises InputError naming the terrain or file
    return hashes


def run_one(terrain: str, policy: str, model: str | None, seed: int,
            max_sim_time: float | None, html: str | None, sim=None) -> dict:
    """One simulated run in the current process (the parallel worker's body).

    Takes plain arguments (and the SimConfig dataclass, None for the defaults) only: the
    worker builds its own diagram.
    """
    from footdrake.sim.config import SimConfig
    from footdrake.sim.walk import WalkConfig, run_walk

    return run_walk(WalkConfig(terrain=terrain, policy=policy, model=model, seed=int(seed),
                               max_sim_time=max_sim_time, html=html, progress=False,
                               sim=sim if sim is not None else SimConfig()))


def _worker(index: int, kwargs: dict) -> tuple[int, dict]:
    return index, run_one(**kwargs)


def _record_problem(record, spec: RunSpec) -> tuple[str, str] | None:
    """(field, what is wrong) with a run record for ``spec``, or None."""
    if not isinstance(record, dict):
        return "record", f"expected a JSON object, got {type(record).__name__}"
    keys = set(record)
    if keys != set(RECORD_KEYS):
        missing = sorted(set(RECORD_KEYS) - keys)
        extra = sorted(keys - set(RECORD_KEYS))
        return "record", (f"keys differ from DESIGN.md's walk --json (missing {missing}, "
                          f"unexpected {extra})")
    problem = record_problem(record)
    if problem is not None:
        return f"record.{problem[0]}", problem[1]
    if not is_terrain_file(spec.terrain) and record["terrain"] != spec.terrain:
        return "record.terrain", f"is {record['terrain']!r}, expected {spec.terrain!r}"
    if record["policy"] != spec.policy or record["seed"] != spec.seed:
        return "record", (f"is policy {record['policy']!r} seed {record['seed']!r}, expected "
                          f"{spec.policy!r} seed {spec.seed}")
    return None


def _plain(value):
    """A numpy scalar as the Python number it holds (for JSON); other values as is."""
    item = getattr(value, "item", None)
    return item() if callable(item) and getattr(value, "shape", None) == () else value


def _load_done(path: Path, spec: RunSpec, run_config: dict, runs_dir: Path) -> dict:
    """Loads a recorded run; refuses one made under another configuration."""
    src = str(path)
    doc = check_format(src, load_json(path), RUN_FORMAT)
    cfg = doc.get("config")
    if not isinstance(cfg, dict):
        raise InputError(src, "config", "missing or not an object")
    if (cfg.get("terrain"), cfg.get("policy"), cfg.get("seed")) != (
            spec.terrain, spec.policy, spec.seed):
        raise InputError(src, "config", f"records terrain {cfg.get('terrain')!r} policy "
                         f"{cfg.get('policy')!r} seed {cfg.get('seed')!r}, not "
                         f"{spec.terrain!r} {spec.policy!r} {spec.seed}")
    for key in _CHECKED_CONFIG:
        recorded = cfg.get(key, {} if key == "sim" else None)
        if key == "robot_sha256" and recorded is None:
            recorded = _bundled_robot_sha256()  # recorded before another could be
        if key == "sim" and isinstance(recorded, dict):
            # Records from before the SimConfig was recorded were made with the defaults,
            # and so were those from before one of its settings existed, except where a
            # setting's default is no longer the behaviour it was added to change.
            recorded = _with_defaults(recorded, _legacy_sim_dict())
        if recorded != run_config[key]:
            if key == "sim":
                diff = _config_difference(recorded, run_config[key])
                raise InputError(src, "config.sim", f"recorded {diff}; use another --out or "
                                                    f"delete {runs_dir}")
            raise InputError(src, f"config.{key}",
                             f"recorded {recorded!r} but this evaluation has "
                             f"{run_config[key]!r}; use another --out or delete {runs_dir}")
    record = doc.get("record")
    problem = _record_problem(record, spec)
    if problem is not None:
        raise InputError(src, *problem)
    return {k: record[k] for k in RECORD_KEYS}


def _with_defaults(recorded: dict, defaults: dict) -> dict:
    """``recorded`` with the keys it lacks taken from ``defaults``, section by section."""
    out = dict(recorded)
    for k, v in defaults.items():
        if k not in out:
            out[k] = v
        elif isinstance(v, dict) and isinstance(out[k], dict):
            out[k] = _with_defaults(out[k], v)
    return out


def _legacy_sim_dict() -> dict:
    """The SimConfig a record lacking a setting was made with: the defaults, and the old
    behaviour for the settings of SimConfig.MADE_BEFORE_IT_EXISTED."""
    from footdrake.sim.config import SimConfig

    return dataclasses.asdict(SimConfig()) | SimConfig.MADE_BEFORE_IT_EXISTED


@functools.cache
def _bundled_robot_sha256() -> str:
    """The bundled robot file's SHA-256, read once (every legacy record on a resume asks)."""
    return file_sha256(bundled_urdf_path())


def _config_difference(recorded, current: dict) -> str:
    """The first setting in which a recorded SimConfig (a dict, or not one) differs from
    this evaluation's, as text: "crawl.stride = 0.1 but this evaluation has 0.12"."""
    diff = first_difference(recorded, current)
    if diff is None:
        return "another SimConfig"
    name, was, now = diff
    if not name:
        return f"{was!r}, not a SimConfig"
    return f"{name} = {was!r} but this evaluation has {now!r}"


def evaluate(
    model: str | None = None,
    terrains: Sequence[str] = TEST_TERRAINS,
    policies: Sequence[str] = ("proposed", "lee2006"),
    runs: int = 10,
    seed: int = 0,
    jobs: int = 1,
    html_dir: str | os.PathLike | None = None,
    out_dir: str | os.PathLike | None = None,
    max_sim_time: float | None = None,
    progress: bool = False,
    sim=None,
    cluster=None,
) -> dict:
    """Runs policies x terrains x runs (resuming what ``out_dir`` already holds) and
    writes the outputs of ``evaluate --out`` (DESIGN.md section 3).

    Args:
      model: model file for the learned policies; None = the bundled model.
      terrains: built-in terrain names or terrain files (rows of the tables).
      policies: policies to compare (columns of the tables).
      runs: runs per (terrain, policy); run k uses seed ``seed + k``.
      jobs: parallel worker processes (1 = in this process).
      html_dir: if given, one Meshcat recording per run, ``<record name>.html``.
      out_dir: output folder (required).
      max_sim_time: simulated seconds per run; None = derived from the terrain length.
      progress: show a progress bar over runs (stderr).
      sim: the SimConfig of every run (``--config``); None = the defaults.
      cluster: a Dask cluster to run on (experiment/cluster.ClusterSpec; ``--cluster``,
        ``--scheduler``) instead of ``jobs`` local processes.

    Returns:
      The summary, as written to summary.json: ``{"config": {...}, "rows": [...]}``.
      It does not depend on ``jobs`` or on run order (no wall times, no dates).

    Raises:
      InputError: bad arguments, bad terrains or model, or ``out_dir`` holds runs made
        under another configuration.
    """
    if out_dir is None:
        raise InputError("evaluate", "--out", "an output folder is required")
    if int(jobs) < 1:
        raise InputError("--jobs", str(jobs), "must be >= 1")
    terrains = [str(t) for t in terrains]
    policies = [str(p) for p in policies]
    if max_sim_time is not None:
        max_sim_time = float(max_sim_time)
        if not (max_sim_time > 0 and max_sim_time != float("inf")):
            raise InputError("--max-sim-time", str(max_sim_time), "must be positive and finite")
    if sim is None:
        from footdrake.sim.config import SimConfig

        sim = SimConfig()
    check_config(sim)  # a SimConfig read by yaml_load_typed skipped its sections' checks
    sim_dict = dataclasses.asdict(sim)
    check_output_dir("--out", out_dir)
    check_output_dir("--html-dir", html_dir)
    specs = plan_runs(terrains, policies, runs, seed)
    with output_lock("--out", out_dir):  # one writer per folder
        grid = run_grid(specs, model=model, jobs=jobs, html_dir=html_dir, out_dir=out_dir,
                        max_sim_time=max_sim_time, progress=progress, sim=sim, cluster=cluster)
        ordered = grid.records
        out = Path(out_dir)
        _check_terrain_names(specs, ordered)
        summary = {
            "config": {
                "format": SUMMARY_FORMAT,
                "terrains": terrains,
                "policies": policies,
                "runs": int(runs),
                "seed": int(seed),
                "model": None if model is None else str(model),
                "model_sha256": grid.model_sha256,
                "terrain_sha256": {t: h for t, h in grid.terrain_sha256.items() if h is not None},
                "max_sim_time": max_sim_time,
                "sim": sim_dict,
                "footdrake_version": footdrake.__version__,
            },
            "rows": summarize(ordered),
        }
        with reported_as("--out", out):
            write_outputs(ordered, summary, out)
        return summary


@dataclass(frozen=True)
class GridResult:
    """What ``run_grid`` ran: one record per spec, in the specs' order, and the hashes that
    the records' configuration was checked against."""

    records: list
    model_sha256: str | None
    terrain_sha256: dict


def run_grid(specs: Sequence[RunSpec], *, model: str | None = None, jobs: int = 1,
             html_dir: str | os.PathLike | None = None,
             out_dir: str | os.PathLike | None = None, max_sim_time: float | None = None,
             progress: bool = False, sim=None, desc: str = "evaluate",
             cluster=None) -> GridResult:
    """Runs ``specs`` (resuming what ``out_dir/runs`` already holds) and returns their
    records: the engine of ``evaluate`` and ``ladder``.

    Each finished run is saved at once as ``out_dir/runs/<spec.name>.json``; a record made
    under another configuration (model, terrain file, policy source, SimConfig,
    max_sim_time, footdrake version) is refused with an InputError rather than mixed in.
    ``cluster`` (experiment/cluster.ClusterSpec) runs them on Dask instead of ``jobs``
    local processes.
    """
    if out_dir is None:
        raise InputError("evaluate", "--out", "an output folder is required")
    if int(jobs) < 1:
        raise InputError("--jobs", str(jobs), "must be >= 1")
    if sim is None:
        from footdrake.sim.config import SimConfig

        sim = SimConfig()
    check_config(sim)
    sim_dict = dataclasses.asdict(sim)
    check_output_dir("--out", out_dir)
    check_output_dir("--html-dir", html_dir)
    terrains = list(dict.fromkeys(spec.terrain for spec in specs))
    policies = list(dict.fromkeys(spec.policy for spec in specs))
    terrain_hashes = _validate_terrains(terrains)
    model_path, model_sha = resolve_model(model)
    robot_sha = file_sha256(urdf_path())  # the robot walked: $FOOTDRAKE_URDF or the bundled one
    policy_hashes = {p: policy_source_sha256(p) for p in policies}
    if model_path is not None and set(policies) & set(LEARNED_POLICIES):
        from footdrake.learning.model import load_model

        load_model(model_path)  # a bad file fails now, in one line, not in every worker

    out = Path(out_dir)
    runs_dir = out / "runs"
    html_path = Path(html_dir) if html_dir is not None else None

    def run_config(spec: RunSpec) -> dict:
        return {
            "terrain": spec.terrain,
            "terrain_sha256": terrain_hashes[spec.terrain],
            "policy": spec.policy,
            "policy_sha256": policy_hashes[spec.policy],
            "seed": spec.seed,
            "model": None if model is None else str(model),
            "model_sha256": model_sha,
            "max_sim_time": max_sim_time,
            "sim": sim_dict,
            "footdrake_version": footdrake.__version__,
            "robot_sha256": robot_sha,
        }

    def html_for(spec: RunSpec) -> Path | None:
        return None if html_path is None else html_path / f"{spec.name}.html"

    records: dict[int, dict] = {}
    todo: list[int] = []
    for i, spec in enumerate(specs):
        rec_path = runs_dir / f"{spec.name}.json"
        if rec_path.exists():
            rec = _load_done(rec_path, spec, run_config(spec), runs_dir)
            h = html_for(spec)
            if h is None or h.is_file():
                records[i] = rec
                continue
        todo.append(i)

    # The folders are made before the first run, so that one that cannot be made (a
    # read-only place) is reported at once, in one line.
    with reported_as("--out", out):
        out.mkdir(parents=True, exist_ok=True)
        runs_dir.mkdir(exist_ok=True)
    if html_path is not None:
        with reported_as("--html-dir", html_path):
            html_path.mkdir(parents=True, exist_ok=True)
    if todo:
        _run_pending(specs, todo, records, run_config, html_for, model_path, max_sim_time,
                     sim, runs_dir, jobs, progress, desc, cluster)

    return GridResult([records[i] for i in range(len(specs))], model_sha, terrain_hashes)


def _run_pending(specs, todo, records, run_config, html_for, model_path, max_sim_time, sim,
                 runs_dir, jobs, progress, desc, cluster=None) -> None:
    from tqdm import tqdm

    def kwargs(spec: RunSpec) -> dict:
        h = html_for(spec)
        return {"terrain": spec.terrain, "policy": spec.policy, "model": model_path,
                "seed": spec.seed, "max_sim_time": max_sim_time,
                "html": None if h is None else str(h), "sim": sim}

    def save(i: int, record) -> None:
        spec = specs[i]
        # Checked as it will be saved (numpy scalars made plain).
        if isinstance(record, dict) and set(record) == set(RECORD_KEYS):
            record = {k: _plain(record[k]) for k in RECORD_KEYS}
        problem = _record_problem(record, spec)
        if problem is not None:  # the simulator broke its contract: internal failure
            raise RuntimeError(f"run_walk for {spec.name}: {problem[0]}: {problem[1]}")
        # Saved at once: an interruption loses only the runs still in flight.
        atomic_write_json(runs_dir / f"{spec.name}.json",
                          {"format": RUN_FORMAT, "config": run_config(spec), "record": record})
        records[i] = record
        bar.set_postfix_str(spec.name, refresh=False)
        bar.update(1)

    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), unit="run", desc=desc,
               disable=not progress, dynamic_ncols=True)
    try:
        for h in (html_for(specs[i]) for i in todo):
            if h is not None:
                h.parent.mkdir(parents=True, exist_ok=True)
        if cluster is not None:
            _run_on_cluster(cluster, specs, todo, kwargs, save, model_path)
            return
        from joblib import Parallel, delayed

        n_jobs = min(int(jobs), len(todo))
        results = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
            delayed(_worker)(i, kwargs(specs[i])) for i in todo)
        for i, record in results:
            save(i, record)
    finally:
        bar.close()


def _run_on_cluster(cluster, specs, todo, kwargs, save, model_path) -> None:
    """The pending runs on a Dask cluster (experiment/cluster.py), each record saved as it
    arrives; a run whose worker died is run again by the scheduler, and saved once."""
    import uuid

    from distributed import as_completed

    from footdrake.experiment.cluster import check_workers, open_client
    from footdrake.planning.registry import is_plugin, plugin_source

    source = "--scheduler" if cluster.scheduler else "--cluster"
    sources = (plugin_source(specs[i].policy, "--policies") for i in todo
               if is_plugin(specs[i].policy))
    plugins = sorted({str(path) for path in sources if path is not None})
    with open_client(cluster) as client:
        check_workers(client, model_path, plugins, source)
        batch = uuid.uuid4().hex[:8]  # keys unique to this command, not shared with others
        futures = {client.submit(run_one, **kwargs(specs[i]), pure=False,
                                 key=f"footdrake-{batch}-{specs[i].name}"): i for i in todo}
        for future in as_completed(futures):
            save(futures[future], future.result())


def _check_terrain_names(specs: list[RunSpec], records: list[dict]) -> None:
    """Rows are keyed by the records' terrain names: two terrains must not share one."""
    owner: dict[str, str] = {}
    for spec, rec in zip(specs, records, strict=True):
        name = str(rec["terrain"])
        if owner.setdefault(name, spec.terrain) != spec.terrain:
            raise InputError("--terrains", spec.terrain,
                             f"has the same terrain name {name!r} as {owner[name]!r}")


def write_outputs(records: list[dict], summary: dict, out_dir: str | os.PathLike) -> None:
    """Writes runs.csv, runs.json, summary.json, tables.md, collisions.png and falls.png
    (each atomically) from records in their final order and the summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_runs_csv(records, out / "runs.csv")
    atomic_write_json(out / "runs.json", records)
    atomic_write_json(out / "summary.json", summary)
    cfg = summary["config"]
    atomic_write_text(out / "tables.md", tables_markdown(
        summary["rows"], policies=cfg["policies"],
        title=f"footdrake evaluation: {cfg['runs']} run(s) per terrain and policy, "
              f"seeds {cfg['seed']}..{cfg['seed'] + cfg['runs'] - 1}"))
    plot_counts(records, "collisions", out / "collisions.png")
    plot_counts(records, "falls", out / "falls.png")
