"""``footdrake evaluate`` and ``footdrake reproduce`` (DESIGN.md sections 3-4)."""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

from footdrake.errors import InputError
from footdrake.experiment.cluster import cluster_option
from footdrake.experiment.evaluate import OUTPUT_FILES, TEST_TERRAINS, evaluate
from footdrake.io import (
    atomic_write_json,
    check_output_dir,
    check_output_file,
    config_option,
    first_difference,
)
from footdrake.lock import output_lock
from footdrake.sim.config import SimConfig
from footdrake.terrain.builtin import ROUGH_NAMES

# The paper's protocol (section IV.B-C, DESIGN.md section 4).
REPRODUCE_DEMONSTRATIONS = 29
REPRODUCE_DEMO_SEED = 0
REPRODUCE_POLICIES = ("proposed", "lee2006", "ranking", "expert", "nominal")
REPRODUCE_EVAL_SEED = 0
REPRODUCE_TERRAINS = (*TEST_TERRAINS, *ROUGH_NAMES)
"""The paper's four test terrains, then the rough test set beside them."""


def run_evaluate_command(args) -> int:
    """``footdrake evaluate``: runs the grid into ``--out`` and prints the tables."""
    summary = evaluate(
        model=args.model,
        terrains=args.terrains,
        policies=args.policies,
        runs=args.runs,
        seed=args.seed,
        jobs=args.jobs,
        html_dir=args.html_dir,
        out_dir=args.out,
        max_sim_time=args.max_sim_time,
        progress=not args.no_progress,
        sim=config_option(SimConfig, args.config),
        cluster=cluster_option(args),
    )
    out = Path(args.out)
    print((out / "tables.md").read_text(encoding="utf-8"), end="")
    n = len(summary["rows"]) * summary["config"]["runs"]
    print(f"{n} runs; wrote {', '.join(str(out / f) for f in OUTPUT_FILES)} "
          f"and {out / 'runs'}/")
    return 0


def run_ladder_command(args) -> int:
    """``footdrake ladder``: success against obstacle height into ``--out``; prints the
    pooled table."""
    from footdrake.experiment.ladder import OUTPUT_FILES as LADDER_FILES
    from footdrake.experiment.ladder import ladder
    from footdrake.terrain.families import FAMILY_KINDS

    summary = ladder(
        out_dir=args.out,
        policies=args.policies,
        kinds=args.kinds or list(FAMILY_KINDS),
        heights=args.heights,
        runs=args.runs,
        seed=args.seed,
        jobs=args.jobs,
        model=args.model,
        max_sim_time=args.max_sim_time,
        progress=not args.no_progress,
        sim=config_option(SimConfig, args.config),
        cluster=cluster_option(args),
    )
    out = Path(args.out)
    text = (out / "ladder.md").read_text(encoding="utf-8")
    print(text[text.index("## All kinds pooled"):], end="")
    n = sum(r["runs"] for r in summary["rows"] if r["kind"] != "all")
    print(f"{n} runs; wrote {', '.join(str(out / f) for f in LADDER_FILES)} "
          f"and {out / 'runs'}/, {out / 'terrains'}/")
    return 0


def run_compare_command(args) -> int:
    """``footdrake compare``: paired differences of two evaluations' runs, or of the
    policies of one against ``--baseline``; printed, and written to ``--json``."""
    from footdrake.experiment.compare import (
        COMPARE_FORMAT,
        compare_evaluations,
        compare_policies,
        format_rows,
        load_records,
        run_labels,
    )

    if len(args.runs) > 2:
        raise InputError("runs", " ".join(args.runs), "give one evaluation (with --baseline) "
                                                      "or two (before and after)")
    if (len(args.runs) == 1) != (args.baseline is not None):
        raise InputError("--baseline", args.baseline or "missing",
                         "needed with one evaluation, and only then (two are compared run "
                         "by run)")
    check_output_file("--json", args.json)
    records = [load_records(path) for path in args.runs]
    if args.baseline is not None:
        rows = compare_policies(records[0], args.baseline, args.by_terrain, args.runs[0])
        labels = ("", "")
    else:
        rows = compare_evaluations(records[0], records[1], args.by_terrain, tuple(args.runs))
        labels = run_labels(*args.runs)
    print(format_rows(rows, *labels), end="")
    if args.json:
        atomic_write_json(args.json, {"format": COMPARE_FORMAT, "runs": list(args.runs),
                                      "baseline": args.baseline, "rows": rows})
    return 0


def _stage(number: int, total: int, text: str) -> float:
    print(f"[{number}/{total}] {text} ...", flush=True)
    return time.perf_counter()


def _done(t0: float, what: str) -> None:
    print(f"      {what} in {time.perf_counter() - t0:.1f} s", flush=True)


def run_reproduce_command(args) -> int:
    """``footdrake reproduce``: the paper's whole protocol into ``--out``.

    1. 29 oracle demonstrations on the training terrains (never terrain1-4) -> demos.json;
    2. training (templates, ranking, value functions) -> model.json;
    3. evaluation of proposed, lee2006, ranking, expert and nominal on terrain1-4 and the
       rough set rough1-4, ``--runs`` runs each (run k uses seed k), with ``--jobs`` workers.

    ``--config SIM.yaml`` (a SimConfig) sets what every stage walks with: the oracle
    demonstrates with its crawl, candidate grid and perception, and the runs use all of
    it; ``--train-config TRAIN.yaml`` (a TrainConfig) sets the training.  A rerun with the
    same ``--out`` reuses demos.json and model.json if present, once they are checked to
    have been made with these settings, and resumes the evaluation (see ``evaluate``).
    """
    from footdrake.learning.model import TrainConfig

    sim = config_option(SimConfig, getattr(args, "config", None))
    train_config = config_option(TrainConfig, getattr(args, "train_config", None))
    out = Path(args.out)
    check_output_dir("--out", out)
    cluster = cluster_option(args)  # a bad --cluster fails now, not after the training
    with output_lock("--out", out):  # one writer per folder, for every stage
        return _reproduce(args, out, sim, train_config, cluster)


def _reproduce(args, out: Path, sim: SimConfig, train_config, cluster) -> int:
    from footdrake.experts.collect import collect_oracle_demonstrations
    from footdrake.experts.io import load_demos, save_demos
    from footdrake.learning.commands import summary_lines
    from footdrake.learning.model import load_model, save_model, train
    from footdrake.terrain.builtin import resolve_terrain, training_terrain_names

    demos_path, model_path = out / "demos.json", out / "model.json"
    progress = not args.no_progress
    t_start = time.perf_counter()
    walked = _walk_settings(sim)

    names = list(training_terrain_names())
    if demos_path.exists():
        t0 = _stage(1, 3, f"demonstrations: reusing {demos_path}")
        demos = load_demos(demos_path)
        _check_reused(demos_path, _walk_settings(demos), walked, "--config")
        _done(t0, f"{len(demos)} demonstrations loaded")
    else:
        t0 = _stage(1, 3, f"demonstrations: {REPRODUCE_DEMONSTRATIONS} oracle choices on "
                          f"the training terrains {', '.join(names)}")
        demos = collect_oracle_demonstrations(
            [resolve_terrain(n, option="--terrains") for n in names],
            count=REPRODUCE_DEMONSTRATIONS, seed=REPRODUCE_DEMO_SEED, crawl=sim.crawl,
            candidate_config=sim.candidates, perception=sim.perception)
        save_demos(demos, demos_path)
        _done(t0, f"{len(demos)} demonstrations -> {demos_path}")

    if model_path.exists():
        t0 = _stage(2, 3, f"training: reusing {model_path}")
        model = load_model(model_path)
        _check_reused(model_path, _walk_settings(model), walked, "--config")
        trained = _training_settings(model)
        _check_reused(model_path, trained,
                      {k: v for k, v in asdict(train_config).items() if k in trained},
                      "--train-config")
        _done(t0, "model reused (evaluate checks it before the runs)")
    else:
        t0 = _stage(2, 3, "training: templates, ranking (eq. 6) and value functions (eq. 7)")
        model = train(demos, train_config, source=str(demos_path))
        save_model(model, model_path)
        for line in summary_lines(model):
            print(f"      {line}")
        _done(t0, f"model -> {model_path}")

    t0 = _stage(3, 3, f"evaluation: {', '.join(REPRODUCE_POLICIES)} on "
                      f"{', '.join(REPRODUCE_TERRAINS)}, {args.runs} run(s) each, "
                      + (f"{args.jobs} job(s)" if cluster is None else
                         f"on Dask ({cluster.scheduler or f'local:{cluster.workers}'})"))
    evaluate(model=str(model_path), terrains=REPRODUCE_TERRAINS, policies=REPRODUCE_POLICIES,
             runs=args.runs, seed=REPRODUCE_EVAL_SEED, jobs=args.jobs, html_dir=None,
             out_dir=out, max_sim_time=None, progress=progress, sim=sim, cluster=cluster)
    _done(t0, f"{len(REPRODUCE_TERRAINS) * len(REPRODUCE_POLICIES) * args.runs} runs")

    print((out / "tables.md").read_text(encoding="utf-8"), end="")
    print(f"wrote {demos_path}, {model_path}, "
          f"{', '.join(str(out / f) for f in OUTPUT_FILES)} and {out / 'runs'}/")
    print(f"reproduce: wall time {time.perf_counter() - t_start:.1f} s")
    return 0


def _walk_settings(made) -> dict:
    """The crawl, candidate grid and perception of a SimConfig, or those that a DemoSet or
    Model records it was made with, as one dict."""
    return {"crawl": asdict(made.crawl), "candidates": asdict(made.candidates),
            "perception": asdict(made.perception)}


def _training_settings(model) -> dict:
    """The TrainConfig settings a model records (its feature and reward settings, gamma,
    and the training report's scalars), keyed as TrainConfig's fields."""
    recorded = dict(model.info.get("train_config", {}))
    recorded.update(templates=asdict(model.template_config),
                    features=asdict(model.feature_config),
                    reward=asdict(model.reward_weights), gamma=model.gamma)
    return recorded


def _check_reused(path: Path, recorded: dict, wanted: dict, option: str) -> None:
    """Refuses to reuse ``path`` when it was made with other settings than this run's."""
    diff = first_difference(recorded, wanted)
    if diff is not None:
        name, was, now = diff
        raise InputError(str(path), name, f"made with {was!r}, but this reproduction has "
                                          f"{now!r} ({option}); use another --out or delete "
                                          f"{path.name}")
