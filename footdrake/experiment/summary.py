"""The paper's statistics, tables and figures (section IV.C) from per-run records.

Pure functions of run records (the ``walk --json`` records of DESIGN.md section 3):
``summarize`` gives one row per (terrain, policy), ``tables_markdown`` the paper's tables
2-5, ``plot_counts`` its figures 4-5, ``write_runs_csv`` the flat table of runs (and
``read_runs_csv`` reads it back).  Nothing
here runs a simulation.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Sequence

from footdrake.errors import InputError
from footdrake.io import atomic_write_bytes, atomic_write_text
from footdrake.sim.record import BOOL_KEYS, INT_KEYS, RECORD_KEYS, TEXT_KEYS

# The keys of one summary row (DESIGN.md, evaluate --out, summary.json).
ROW_KEYS = (
    "terrain",
    "policy",
    "runs",
    "success_rate",
    "mean_collisions",
    "mean_falls",
    "collisions_per_foothold_successful",
)

# The paper's tables 2-5: (table number, row metric, title).
PAPER_TABLES = (
    (2, "mean_collisions", "Average number of collisions per run"),
    (3, "mean_falls", "Average number of fall-overs per run"),
    (4, "collisions_per_foothold_successful",
     "Average number of collisions per foothold on successful runs"),
    (5, "success_rate", "Success rate"),
)

# The paper shows its "Decrement" column (proposed vs [2]) in tables 2 and 3 only.
PAPER_DECREMENT_METRICS = ("mean_collisions", "mean_falls")

# How each policy is named in table headers (the paper's references in brackets).
POLICY_LABELS = {
    "nominal": "nominal",
    "ranking": "ranking [3]",
    "lee2006": "lee2006 [2]",
    "proposed": "proposed",
    "expert": "expert (oracle)",
}


def policy_header(policy: str) -> str:
    """A policy's name in table headers and legends: POLICY_LABELS for the built-in ones,
    ``stem.FACTORY`` for a plugin (planning/registry.policy_label; the records keep the
    full name)."""
    from footdrake.planning.registry import policy_label

    return POLICY_LABELS.get(policy) or policy_label(policy)


_FIGURE_METRICS = {
    "collisions": (4, "Number of collisions per run", "collisions"),
    "falls": (5, "Number of fall-overs per run", "fall-overs"),
}


def _check_record(record: dict, index: int) -> None:
    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        raise ValueError(f"run record {index}: missing keys {missing}")


def _ordered_groups(records: Iterable[dict]) -> dict[tuple[str, str], list[dict]]:
    """Groups records by (terrain, policy): terrains in order of first appearance, then
    policies in order of first appearance, records in input order within a group."""
    terrains: list[str] = []
    policies: list[str] = []
    groups: dict[tuple[str, str], list[dict]] = {}
    for i, r in enumerate(records):
        _check_record(r, i)
        t, p = str(r["terrain"]), str(r["policy"])
        if t not in terrains:
            terrains.append(t)
        if p not in policies:
            policies.append(p)
        groups.setdefault((t, p), []).append(r)
    return {(t, p): groups[(t, p)] for t in terrains for p in policies if (t, p) in groups}


def summarize(records: Iterable[dict]) -> list[dict]:
    """One row per (terrain, policy) with the paper's four metrics.

    Rows are ordered by terrain, then policy, each in order of first appearance in
    ``records``.  Each row has exactly ROW_KEYS:

    - ``runs``: number of records;
    - ``success_rate``: fraction of runs with ``success`` (reached the goal, no fall);
    - ``mean_collisions``, ``mean_falls``: means over all runs (tables 2, 3);
    - ``collisions_per_foothold_successful``: total collisions / total footholds over the
      successful runs only (table 4; DESIGN.md section 5); None when no run succeeded or
      the successful runs executed no foothold.
    """
    rows = []
    for (terrain, policy), group in _ordered_groups(records).items():
        n = len(group)
        ok = [r for r in group if bool(r["success"])]
        ok_footholds = sum(int(r["footholds"]) for r in ok)
        per_foothold = (
            sum(int(r["collisions"]) for r in ok) / ok_footholds if ok and ok_footholds > 0
            else None
        )
        rows.append({
            "terrain": terrain,
            "policy": policy,
            "runs": n,
            "success_rate": len(ok) / n,
            "mean_collisions": sum(int(r["collisions"]) for r in group) / n,
            "mean_falls": sum(int(r["falls"]) for r in group) / n,
            "collisions_per_foothold_successful": per_foothold,
        })
    return rows


def decrement(proposed: float | None, lee2006: float | None) -> float | None:
    """The paper's "Decrement" (tables 2, 3): (lee2006 - proposed) / lee2006, in percent.

    None (shown "n/a") when either value is missing or lee2006's is 0 (undefined).
    Negative when the proposed approach is worse.
    """
    if proposed is None or lee2006 is None or lee2006 == 0:
        return None
    return 100.0 * (lee2006 - proposed) / lee2006


def _trim(text: str) -> str:
    """'100.00' -> '100', '22.20' -> '22.2' (the paper writes 100% and 22.22%)."""
    return text.rstrip("0").rstrip(".") if "." in text else text


def _format_percent(value: float) -> str:
    return _trim(f"{value:.2f}") + "%"


def _format_cell(metric: str, value: float | None, runs: int, uniform_runs: bool) -> str:
    if value is None:
        return "n/a"
    if metric == "success_rate":
        text = _format_percent(100.0 * value)
        return text if uniform_runs else f"{text} of {runs}"
    if metric == "collisions_per_foothold_successful":
        # The paper writes e.g. 3.33 x 10^-2.
        return "0" if value == 0 else f"{value:.2e}"
    return _trim(f"{value:.3f}")


def tables_markdown(
    rows: Sequence[dict],
    *,
    policies: Sequence[str] | None = None,
    decrement_metrics: Sequence[str] = PAPER_DECREMENT_METRICS,
    title: str | None = "Evaluation",
) -> str:
    """The paper's tables 2-5 as Markdown: one table per metric, terrains as rows and
    policies side by side as columns.

    Args:
      rows: rows of ``summarize``.
      policies: column order (default: order of first appearance in ``rows``).
      decrement_metrics: tables that get the paper's "Decrement" column (proposed vs
        lee2006, see ``decrement``) when both policies are columns; by default tables 2
        and 3, as in the paper.
      title: a level-1 heading, or None for none.

    Cells with no data (a policy not run on a terrain, or no successful run for table 4)
    read "n/a".
    """
    terrains: list[str] = []
    seen_policies: list[str] = []
    by_key: dict[tuple[str, str], dict] = {}
    for r in rows:
        if r["terrain"] not in terrains:
            terrains.append(r["terrain"])
        if r["policy"] not in seen_policies:
            seen_policies.append(r["policy"])
        by_key[(r["terrain"], r["policy"])] = r
    columns = list(policies) if policies is not None else seen_policies
    run_counts = {int(r["runs"]) for r in rows}
    uniform_runs = len(run_counts) <= 1
    with_decrement = "proposed" in columns and "lee2006" in columns

    out: list[str] = []
    if title:
        out += [f"# {title}", ""]
    for number, metric, table_title in PAPER_TABLES:
        heading = f"## Table {number}. {table_title}"
        if metric == "success_rate" and uniform_runs and run_counts:
            n = next(iter(run_counts))
            heading += f" (out of {n} run{'s' if n != 1 else ''})"
        header = ["Terrain"] + [policy_header(p) for p in columns]
        show_decrement = with_decrement and metric in decrement_metrics
        if show_decrement:
            header.append("Decrement")
        lines = [heading, "", "| " + " | ".join(header) + " |",
                 "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|"]
        for t in terrains:
            cells = [t]
            for p in columns:
                r = by_key.get((t, p))
                cells.append(
                    "n/a" if r is None
                    else _format_cell(metric, r[metric], int(r["runs"]), uniform_runs)
                )
            if show_decrement:
                a, b = by_key.get((t, "proposed")), by_key.get((t, "lee2006"))
                d = decrement(a[metric], b[metric]) if a is not None and b is not None else None
                cells.append("n/a" if d is None else _format_percent(d))
            lines.append("| " + " | ".join(cells) + " |")
        out += lines + [""]
    if with_decrement:
        out.append("Decrement: (lee2006 - proposed) / lee2006; n/a where lee2006's value is 0.")
        out.append("")
    return "\n".join(out)


def _csv_value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_runs_csv(records: Iterable[dict], path: str | os.PathLike) -> None:
    """Writes one row per record with exactly RECORD_KEYS as columns (atomically).

    Booleans are written ``true``/``false`` (as in JSON), None as an empty cell, floats
    with full precision.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(RECORD_KEYS)
    for i, r in enumerate(records):
        _check_record(r, i)
        w.writerow([_csv_value(r[k]) for k in RECORD_KEYS])
    atomic_write_text(path, buf.getvalue())


LADDER_PREFIX = ("kind", "height_m", "terrain_seed")
"""The columns a ladder.csv has before a run record's (experiment/ladder.write_ladder_csv)."""


def read_runs_csv(path: str | os.PathLike) -> list[dict]:
    """The records of a runs.csv that write_runs_csv wrote (the inverse: the same values
    and types), or of a ladder.csv (its records, without the kind, height and terrain seed
    columns before them); a file that is not one is an InputError naming it, the row and
    the column."""
    src = str(path)
    try:
        with open(path, encoding="utf-8", newline="") as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise InputError(src, "file", "no such file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise InputError(src, "file", f"not a readable CSV file: {e}") from None
    # A runs.csv written before walks could give up has every column but gave_up; a
    # ladder.csv has the kind, height and terrain seed before the record's columns.
    legacy = tuple(k for k in RECORD_KEYS if k != "gave_up")
    header = tuple(rows[0]) if rows else ()
    columns = next((c for c in (RECORD_KEYS, legacy) if header[-len(c):] == c
                    and header[:-len(c)] in ((), LADDER_PREFIX)), None)
    if columns is None:
        raise InputError(src, "header", f"expected the columns {', '.join(RECORD_KEYS)}")
    skip = len(header) - len(columns)
    records = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(src, f"line {line}", f"expected {len(header)} cells, got "
                                                  f"{len(row)}")
        record = {"gave_up": False} if columns == legacy else {}
        for key, cell in zip(columns, row[skip:], strict=True):
            try:
                record[key] = _csv_parse(key, cell)
            except ValueError:
                raise InputError(src, f"line {line}.{key}", f"not a valid value: {cell!r}") \
                    from None
        records.append({k: record[k] for k in RECORD_KEYS})
    return records


def _csv_parse(key: str, cell: str):
    if key in TEXT_KEYS:
        return cell
    if key in BOOL_KEYS:
        if cell not in ("true", "false"):
            raise ValueError(cell)
        return cell == "true"
    if cell == "":
        return None
    return int(cell) if key in INT_KEYS else float(cell)


def plot_counts(records: Iterable[dict], metric: str, path: str | os.PathLike) -> None:
    """The paper's figure 4 (``metric="collisions"``) or 5 (``"falls"``): one panel per
    terrain, grouped bars with one bar per run (x = run, labelled by its seed) for each
    policy side by side.  Written as PNG, atomically.
    """
    if metric not in _FIGURE_METRICS:
        raise ValueError(f"metric must be one of {sorted(_FIGURE_METRICS)}, got {metric!r}")
    # Figure + the Agg canvas directly: no pyplot global state, no GUI backend.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator

    groups = _ordered_groups(records)
    terrains = list(dict.fromkeys(t for t, _ in groups))
    policies = list(dict.fromkeys(p for _, p in groups))
    number, title, ylabel = _FIGURE_METRICS[metric]

    n_panels = max(1, len(terrains))
    ncols = 1 if n_panels == 1 else 2
    nrows = (n_panels + ncols - 1) // ncols
    fig = Figure(figsize=(6.0 * ncols, 3.2 * nrows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    colors = {p: f"C{i}" for i, p in enumerate(policies)}
    width = 0.8 / max(1, len(policies))
    letters = "abcdefghijklmnopqrstuvwxyz"
    for i, ax in enumerate(axes):
        if i >= len(terrains):
            ax.set_visible(False)
            continue
        t = terrains[i]
        seeds = sorted({int(r["seed"]) for (tt, _), g in groups.items() if tt == t for r in g})
        x_of = {s: j for j, s in enumerate(seeds)}
        ymax = 0
        for k, p in enumerate(policies):
            g = groups.get((t, p), [])
            if not g:
                continue
            xs = [x_of[int(r["seed"])] + (k - (len(policies) - 1) / 2) * width for r in g]
            ys = [int(r[metric]) for r in g]
            ymax = max([ymax, *ys])
            ax.bar(xs, ys, width=width, color=colors[p])
        label = f"({letters[i]}) " if i < len(letters) else ""
        ax.set_title(f"{label}{t}")
        ax.set_xticks(range(len(seeds)), [str(s) for s in seeds])
        ax.set_xlabel("run (seed)")
        ax.set_ylabel(ylabel)
        ax.set_ylim(0, max(1, ymax) * 1.15)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"Figure {number}. {title}")
    # One legend for all panels, outside them, listing every policy (even all-zero ones).
    handles = [Patch(color=colors[p], label=policy_header(p)) for p in policies]
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles),
                   frameon=False)

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    # Temporary file in the same folder, then rename: never a half-written figure.
    atomic_write_bytes(path, buf.getvalue())
