"""Paired comparisons of run records: ``footdrake compare``.

Walks differ by seed (start pose, perception noise) far more than two policies or two
versions differ on average, so the guide's comparisons pair runs that share everything but
the change: the same terrain and seed under two policies (one evaluation), or the same
terrain, policy and seed under two evaluations (before and after a change).  Each metric
is then the mean of the paired differences, with one standard error of that mean
(the differences' sample standard deviation over the square root of their number).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from footdrake.errors import InputError
from footdrake.experiment.summary import read_runs_csv
from footdrake.io import load_json
from footdrake.sim.record import RECORD_KEYS, record_problem, with_gave_up

COMPARE_FORMAT = "footdrake-compare/1"

METRICS: tuple[tuple[str, str, float, int], ...] = (
    ("success", "success [%]", 100.0, 1),
    ("falls", "falls per run", 1.0, 2),
    ("collisions", "collisions per run", 1.0, 1),
    ("failed_actions", "failed actions per run", 1.0, 2),
    ("footholds", "footholds per run", 1.0, 1),
)
"""(record key, label, scale, decimals shown): success is compared in percentage points;
one decimal for percentages and counts in the tens, two for the rarer events."""


@dataclass(frozen=True)
class PairedDifference:
    """One metric over n pairs: the two means, the mean of the paired differences
    (``after - before``) and its standard error (None for fewer than two pairs)."""

    before: float
    after: float
    difference: float
    standard_error: float | None


def paired_difference(before: Sequence[float], after: Sequence[float]) -> PairedDifference:
    """The paired difference of two equally long sequences, pair i being (before[i],
    after[i]): means, mean difference and its standard error sd(d) / sqrt(n)."""
    n = len(before)
    if n != len(after) or n == 0:
        raise ValueError(f"need two sequences of the same non-zero length, got {n} and "
                         f"{len(after)}")
    d = [float(a) - float(b) for b, a in zip(before, after, strict=True)]
    mean_d = sum(d) / n
    se = None
    if n > 1:
        se = math.sqrt(sum((x - mean_d) ** 2 for x in d) / (n - 1) / n)
    return PairedDifference(sum(map(float, before)) / n, sum(map(float, after)) / n, mean_d, se)


def load_records(path: str | os.PathLike) -> list[dict]:
    """The run records of an evaluation folder (its runs.json, or its runs.csv where that is
    all it keeps, as docs/results), of a ladder's folder (its ladder.csv), of a runs.json,
    runs.csv or ladder.csv file, or of one ``walk --json`` record; every record checked as
    ``evaluate`` checks its own."""
    src = Path(path)
    if src.is_dir():
        # An evaluation's folder: its runs.json, or the runs.csv where that is all it keeps;
        # a ladder's: its ladder.csv.
        name = next((n for n in ("runs.json", "runs.csv", "ladder.csv")
                     if (src / n).exists()), "runs.json")
        src = src / name
    doc = read_runs_csv(src) if src.suffix == ".csv" else load_json(src)
    records = [doc] if isinstance(doc, dict) else doc
    if isinstance(records, list):
        records = [with_gave_up(r) for r in records]
    else:
        raise InputError(str(src), "file", "expected a list of run records or one record")
    for i, r in enumerate(records):
        where = f"[{i}]" if isinstance(doc, list) else "record"
        if not isinstance(r, dict):
            raise InputError(str(src), where, f"expected a run record (a JSON object), got "
                                              f"{type(r).__name__}")
        missing = [k for k in RECORD_KEYS if k not in r]
        if missing:
            raise InputError(str(src), where, f"missing keys {missing}")
        problem = record_problem(r)
        if problem is not None:
            raise InputError(str(src), f"{where}.{problem[0]}", problem[1])
    return records


def _index(records: Iterable[dict], source: str) -> dict:
    """{(terrain, policy, seed): record}; a second record of one key is bad input."""
    out = {}
    for i, r in enumerate(records):
        k = _key(r)
        if k in out:
            raise InputError(source, f"[{i}]", f"a second record of {_describe(k)}: pairs "
                                              "must be unique")
        out[k] = r
    return out


def _describe(k: tuple) -> str:
    return " ".join(str(x) for x in k)


def _row(terrain: str | None, policy: str, against: str, pairs: list[tuple[dict, dict]],
         unpaired: int) -> dict:
    metrics = {}
    for key, _, scale, _ in METRICS:
        d = paired_difference([scale * float(b[key]) for b, _ in pairs],
                              [scale * float(a[key]) for _, a in pairs])
        metrics[key] = {"before": d.before, "after": d.after, "difference": d.difference,
                        "standard_error": d.standard_error}
    return {"terrain": terrain, "policy": policy, "against": against, "pairs": len(pairs),
            "unpaired": unpaired, "metrics": metrics}


def _group(terrain: str, policy: str, by_terrain: bool) -> tuple:
    return terrain if by_terrain else None, policy


def _count(index: dict, by_terrain: bool) -> dict:
    """{group: number of records}: records per policy, or per terrain and policy."""
    counts: dict = {}
    for t, p, _s in index:
        g = _group(t, p, by_terrain)
        counts[g] = counts.get(g, 0) + 1
    return counts


def _grouped(pairs: dict, by_terrain: bool) -> dict:
    """{(terrain or None, policy): [(before, after)]}: pairs grouped by policy (pooled over
    terrains) or by terrain and policy, in order of first appearance."""
    groups: dict = {}
    for (terrain, policy, _seed), pair in pairs.items():
        groups.setdefault(_group(terrain, policy, by_terrain), []).append(pair)
    return groups


def _key(r: dict) -> tuple:
    return r["terrain"], r["policy"], r["seed"]


def compare_evaluations(before: list[dict], after: list[dict], by_terrain: bool = False,
                        sources: tuple[str, str] = ("before", "after")) -> list[dict]:
    """Rows pairing ``after``'s runs with ``before``'s of the same terrain, policy and seed
    (two evaluations: before and after a change), per policy or per terrain and policy.
    Each row's ``unpaired`` counts its group's runs, on either side, that found no partner."""
    b, a = _index(before, sources[0]), _index(after, sources[1])
    pairs = {k: (b[k], a[k]) for k in b if k in a}
    if not pairs:
        raise InputError(sources[1], "records", f"no run shares terrain, policy and seed with "
                                                f"{sources[0]}")
    nb, na = _count(b, by_terrain), _count(a, by_terrain)
    return [_row(g[0], g[1], g[1], prs, nb.get(g, 0) + na.get(g, 0) - 2 * len(prs))
            for g, prs in _grouped(pairs, by_terrain).items()]


def compare_policies(records: list[dict], baseline: str, by_terrain: bool = False,
                     source: str = "runs") -> list[dict]:
    """Rows pairing each policy's runs with ``baseline``'s of the same terrain and seed
    (one evaluation), per policy or per terrain and policy.  Each row's ``unpaired``
    counts its group's runs of the policy and of the baseline that found no partner."""
    policies = list(dict.fromkeys(r["policy"] for r in records))
    if baseline not in policies:
        raise InputError("--baseline", baseline, f"no run of this policy in {source} "
                                                 f"(policies: {', '.join(policies)})")
    if len(policies) < 2:
        raise InputError(source, "records", f"only runs of {baseline}: nothing to compare")
    index = _index(records, source)
    n = _count(index, by_terrain)
    rows = []
    for policy in policies:
        if policy == baseline:
            continue
        pairs = {(t, p, s): (index[(t, baseline, s)], r) for (t, p, s), r in index.items()
                 if p == policy and (t, baseline, s) in index}
        if not pairs:
            raise InputError(source, "records", f"no run of {policy} shares terrain and seed "
                                                f"with one of {baseline}")
        for g, prs in _grouped(pairs, by_terrain).items():
            base = (g[0], baseline)
            rows.append(_row(g[0], g[1], baseline, prs, n[g] + n.get(base, 0) - 2 * len(prs)))
    return rows


def run_labels(before: str | os.PathLike, after: str | os.PathLike) -> tuple[str, str]:
    """Names for two evaluations' columns: their folders' names (a runs.json or runs.csv
    file stands for its folder, another file for its own name without the suffix), or
    "before" and "after" where the two names are the same."""
    def name(path) -> str:
        p = Path(path).resolve()
        if p.is_dir():
            return p.name
        return p.parent.name if p.stem == "runs" else p.stem

    b, a = name(before), name(after)
    return ("before", "after") if b == a else (b, a)


def format_rows(rows: list[dict], before_label: str, after_label: str) -> str:
    """The rows as text: a block per row, the means before and after and the paired
    difference ± one standard error."""
    lines = []
    for row in rows:
        where = f" on {row['terrain']}" if row["terrain"] is not None else ""
        b = before_label or row["against"]
        a = after_label or row["policy"]
        if before_label:  # two evaluations: the policy is the same on both sides
            title = f"{row['policy']}{where}: {after_label} against {before_label}"
        else:
            title = f"{row['policy']} against {row['against']}{where}"
        extra = f", {row['unpaired']} runs without a partner left out" if row["unpaired"] else ""
        lines.append(f"{title} ({row['pairs']} pairs{extra})")
        lines.append(f"  {'':24s} {b:>12.12s} {a:>12.12s}   difference")
        for key, label, _, k in METRICS:
            m = row["metrics"][key]
            se = m["standard_error"]
            diff = f"{m['difference']:+.{k}f}" + (f" ± {se:.{k}f}" if se is not None else "")
            lines.append(f"  {label:24s} {m['before']:>12.{k}f} {m['after']:>12.{k}f}   {diff}")
        lines.append("")
    return "\n".join(lines)
