"""``footdrake train --demos FILE --out FILE``: demonstrations -> model file."""

from __future__ import annotations

import sys
import time

from footdrake.io import check_output_file, config_option, reported_as
from footdrake.learning import model as learning_model


def run_train_command(args) -> int:
    """Loads the demonstrations, runs the offline pipeline, writes the model atomically and
    prints the library size before/after pruning, the kept templates, the QP sizes and
    solve times, and the total training time.  Returns the exit status (0)."""
    from footdrake.experts.io import load_demos

    check_output_file("--out", args.out)
    config = config_option(learning_model.TrainConfig, args.config)
    t0 = time.perf_counter()
    demos = load_demos(args.demos)
    t_load = time.perf_counter() - t0
    model = learning_model.train(demos, config, source=str(args.demos))
    with reported_as("--out", args.out):
        learning_model.save_model(model, args.out)
    total = time.perf_counter() - t0
    for line in summary_lines(model, t_load, total):
        print(line)
    print(f"wrote {args.out}")
    sys.stdout.flush()
    return 0


def summary_lines(model, load_s: float | None = None, total_s: float | None = None) -> list[str]:
    """The human-readable training report of ``model.info``."""
    info = model.info
    lib = info["library"]
    t = info["timings_s"]
    lines = [f"demonstrations: {info['n_demonstrations']}"]
    lines.append("template library: {b} before pruning (medium {bm}, large {bl}), {a} kept "
                 "(medium {am}, large {al})".format(
                     b=lib["before"]["total"], bm=lib["before"]["medium"],
                     bl=lib["before"]["large"], a=lib["after"]["total"],
                     am=lib["after"]["medium"], al=lib["after"]["large"]))
    kept = [f"{s}:{i} (demo {int(d)}, candidate {int(c)})"
            for s in ("medium", "large")
            for i, (d, c) in enumerate(model.templates.sources[s])]
    lines.append("kept templates: " + (", ".join(kept) if kept else "none"))
    r = info["ranking"]
    lines.append(f"ranking (eq. 6): {r['pairs']} pairs x {r['features']} features, C={r['C']}, "
                 f"{r['nonzero_weights']} non-zero weights ({t['ranking']:.2f} s)")
    for v, q in info["qp"].items():
        lines.append(f"eq. 7 QP {v}: {q['variables']} variables, {q['constraints']} "
                     f"constraints, {q['solver']} solve {1e3 * q['solve_time_s']:.1f} ms, "
                     f"delta={q['delta']:.4g}")
    total = t["total"] if total_s is None else total_s
    extra = "" if load_s is None else f" (loading demonstrations {load_s:.2f} s)"
    lines.append(f"training time: {total:.2f} s{extra}")
    return lines
