"""How hard the joints work: peak joint torques of walks against the URDF's 4 N m limit.

    python examples/peak_torques.py --out torques --jobs 2
    python examples/peak_torques.py --out torques --terrains terrain4 rough2 \
        --ladder-heights 0.06 0.08 --policies expert nominal --runs 3 [--config sim.yaml]

Walks each policy on each terrain (built-in names or terrain files; default terrain1-4 and
rough1-4) and, with ``--ladder-heights``, on the ladder's terrains of those heights
(``--kinds``, terrain seed 1000 + seed + k for run k, as ``footdrake ladder`` makes them),
``--runs`` walks each with walk seeds seed + k.  A TorqueMeter (footdrake/sim/torques.py)
samples every joint's net actuation every 10 ms; the walks are the ones ``evaluate`` and
``ladder`` record (the meter only reads).

Writes ``OUT/torques.csv`` (one row per walk: its outcome, the largest |torque| of each
joint and the share of samples with each joint at the limit, before its first fall) and
``OUT/torques.md``, and prints the table: per terrain (ladder terrains pooled by kind and
height) and policy, the median over walks of the largest |torque| of any joint, the median
share of the walk with some joint at the limit, and the joint most often there, each up to
the walk's first fall (a fall and the re-placement after it drive every joint to the
limit; the csv also has the whole walk's ``peak_nm`` and ``any_at_limit_share``).
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from footdrake.cli import ArgumentParser, nonneg_int, positive_float, positive_int, run_script
from footdrake.io import atomic_write_text, config_option
from footdrake.robot.model import JOINT_NAMES
from footdrake.sim.config import SimConfig
from footdrake.sim.torques import TorqueMeter
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.builtin import ROUGH_NAMES, TEST_NAMES
from footdrake.terrain.families import FAMILY_KINDS

COLUMNS = ("group", "terrain", "policy", "seed", "success", "falls", "peak_nm",
           "any_at_limit_share", "peak_before_fall_nm", "peak_joint",
           "any_at_limit_before_fall_share", "most_at_limit_joint",
           *(f"peak_{j}" for j in JOINT_NAMES), *(f"at_limit_{j}" for j in JOINT_NAMES))


def walk_torques(group: str, terrain: str, policy: str, seed: int, sim: SimConfig,
                 max_sim_time: float | None = None) -> dict:
    """One walk's outcome and torque summary, as a torques.csv row."""
    meter = TorqueMeter()
    outcome = simulate_walk(WalkConfig(terrain=terrain, policy=policy, seed=seed, sim=sim,
                                       max_sim_time=max_sim_time), on_start=meter.attach)
    whole, s, r = meter.summary(), meter.summary(before_first_fall=True), outcome.record
    row = {"group": group, "terrain": r["terrain"], "policy": policy, "seed": seed,
           "success": r["success"], "falls": r["falls"],
           "peak_nm": round(float(whole.peak_nm.max()), 3),
           "any_at_limit_share": round(whole.any_at_limit_share, 4),
           "peak_before_fall_nm": round(float(s.peak_nm.max()), 3), "peak_joint": s.peak_joint,
           "any_at_limit_before_fall_share": round(s.any_at_limit_share, 4),
           "most_at_limit_joint": s.most_at_limit_joint}
    row.update({f"peak_{j}": round(float(v), 3)
                for j, v in zip(JOINT_NAMES, s.peak_nm, strict=True)})
    row.update({f"at_limit_{j}": round(float(v), 4)
                for j, v in zip(JOINT_NAMES, s.at_limit_share, strict=True)})
    return row


def plan_walks(args) -> list[tuple[str, str, str, int]]:
    """(group, terrain, policy, walk seed) of every walk; writes the ladder terrains."""
    walks = [(t, t, p, args.seed + k) for t in args.terrains for p in args.policies
             for k in range(args.runs)]
    if args.ladder_heights:
        from footdrake.experiment.ladder import plan_ladder, write_ladder_terrains

        cells = plan_ladder(args.out, args.policies, args.kinds, args.ladder_heights,
                            args.runs, args.seed)
        write_ladder_terrains(cells)
        walks += [(f"{c.kind} {100 * c.height_m:g} cm", c.spec.terrain, c.spec.policy,
                   c.spec.seed) for c in cells]
    return walks


def table(rows: list[dict], limit_nm: float = 4.0) -> str:
    """The markdown table of torques.md (module docstring)."""
    lines = [f"| terrain | policy | walks | success | falls per walk | peak torque [N m], "
             f"median (max) | time with a joint at {limit_nm:g} N m, median | "
             f"joint most at the limit |",
             "|---|---|---:|---:|---:|---|---:|---|"]
    keys = list(dict.fromkeys((r["group"], r["policy"]) for r in rows))
    for group, policy in keys:
        rs = [r for r in rows if r["group"] == group and r["policy"] == policy]
        peaks = np.array([r["peak_before_fall_nm"] for r in rs])
        shares = np.array([r["any_at_limit_before_fall_share"] for r in rs])
        # The joint most at the limit over the cell's walks: summed shares per joint.
        sums = np.array([[r[f"at_limit_{j}"] for j in JOINT_NAMES] for r in rs]).sum(0)
        joint = JOINT_NAMES[int(np.argmax(sums))] if sums.any() else "none"
        ok = sum(bool(r["success"]) for r in rs)
        falls = np.mean([r["falls"] for r in rs])
        lines.append(f"| {group} | {policy} | {len(rs)} | {ok}/{len(rs)} | {falls:.1f} | "
                     f"{np.median(peaks):.2f} ({peaks.max():.2f}) | "
                     f"{100 * np.median(shares):.1f} % | {joint} |")
    return "\n".join(lines) + "\n"


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--terrains", nargs="*", default=[*TEST_NAMES, *ROUGH_NAMES])
    p.add_argument("--ladder-heights", nargs="*", type=positive_float, default=[])
    p.add_argument("--kinds", nargs="+", choices=list(FAMILY_KINDS), default=list(FAMILY_KINDS))
    p.add_argument("--policies", nargs="+", default=["proposed", "nominal", "expert"])
    p.add_argument("--runs", type=positive_int, default=3)
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--jobs", type=positive_int, default=2)
    p.add_argument("--config", default=None, help="a SimConfig YAML file")
    p.add_argument("--max-sim-time", type=positive_float, default=None,
                   help="end each walk here (default: the terrain's, as evaluate's)")
    args = p.parse_args()
    from footdrake.io import check_output_dir
    from footdrake.planning.registry import check_policy
    from footdrake.terrain.builtin import resolve_terrain

    check_output_dir("--out", args.out)
    sim = config_option(SimConfig, args.config)
    for policy in args.policies:
        check_policy(policy, "--policies")
    for t in args.terrains:
        resolve_terrain(t, "--terrains")
    walks = plan_walks(args)
    if not walks:
        p.error("nothing to walk: give --terrains or --ladder-heights")
    from joblib import Parallel, delayed
    from tqdm import tqdm

    print(f"{len(walks)} walks", flush=True)
    rows = Parallel(n_jobs=args.jobs, return_as="generator")(
        delayed(walk_torques)(*w, sim, args.max_sim_time) for w in walks)
    rows = list(tqdm(rows, total=len(walks), unit="walk"))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    os.makedirs(args.out, exist_ok=True)
    atomic_write_text(Path(args.out) / "torques.csv", buf.getvalue())
    text = table(rows)
    atomic_write_text(Path(args.out) / "torques.md", text)
    print(text, end="")


if __name__ == "__main__":
    run_script(main)
