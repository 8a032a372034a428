"""How policies hold up against faults: a payload, low friction, noisy perception, pushes and
a weak leg, each paired run by run against the same walks without it.

    python examples/robustness.py --out robust --jobs 2
    python examples/robustness.py --out robust --conditions push weak_leg \
        --terrains terrain4 rough2 --policies proposed nominal --runs 5

Each condition is a SimConfig (CONDITIONS below; faults in sim/faults.py) under which
``footdrake evaluate`` walks the policies on the terrains (default: proposed, lee2006 and
nominal on terrain1-4 and rough1-4, 10 runs each) into ``OUT/<condition>``; the default
settings walk into ``OUT/default``.  Every evaluation resumes as ``evaluate`` does.  The
table pairs each condition's run of a (terrain, policy, seed) with the default's
(``footdrake compare OUT/default OUT/<condition>``) and prints, per condition and policy,
success in percentage points, falls and collisions per run: the condition's mean, then the
paired difference +- one standard error.  It is also written to ``OUT/robustness.md``.
"""

import dataclasses

from footdrake.cli import ArgumentParser, nonneg_int, positive_int, run_script
from footdrake.experiment.compare import compare_evaluations
from footdrake.experiment.evaluate import evaluate
from footdrake.io import atomic_write_text
from footdrake.robot.model import BODY_MASS
from footdrake.sim.config import SimConfig
from footdrake.sim.faults import FaultConfig
from footdrake.terrain.builtin import ROUGH_NAMES, TEST_NAMES


def _faults(**changes) -> SimConfig:
    return SimConfig(faults=FaultConfig(**changes))


def _plant(**changes) -> SimConfig:
    return SimConfig(plant=dataclasses.replace(SimConfig().plant, **changes))


CONDITIONS = {
    "payload20": ("payload of 20 % of the body's mass", _faults(payload_mass=0.2 * BODY_MASS)),
    "payload50": ("payload of 50 % of the body's mass", _faults(payload_mass=0.5 * BODY_MASS)),
    "friction04": ("friction 0.4", _plant(friction=0.4)),
    "noise1cm": ("perception noise 1 cm", SimConfig(perception=dataclasses.replace(
        SimConfig().perception, noise_std=0.01))),
    "push": ("a 5 N lateral push for 0.2 s every 5 s",
             _faults(push_force=[0.0, 5.0, 0.0], push_duration=0.2, push_period=5.0)),
    "weak_leg": ("the front-left leg at half gain", _faults(leg_gain_scale=[0.5, 1, 1, 1])),
}


def table(out, conditions, policies) -> str:
    from footdrake.experiment.compare import load_records

    base = load_records(f"{out}/default")
    lines = ["| condition | policy | pairs | success [%] | falls per run | collisions per run |",
             "|---|---|---:|---|---|---|"]
    for name in conditions:
        rows = compare_evaluations(base, load_records(f"{out}/{name}"),
                                   sources=("default", name))
        for row in rows:
            if row["policy"] not in policies:
                continue
            cells = []
            for key, k in (("success", 0), ("falls", 2), ("collisions", 1)):
                m = row["metrics"][key]  # success already in percentage points
                se = m["standard_error"]
                cells.append(f"{m['after']:.{k}f} ({m['difference']:+.{k}f}"
                             + (f" ± {se:.{k}f})" if se is not None else ")"))
            lines.append(f"| {CONDITIONS[name][0]} | {row['policy']} | {row['pairs']} | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--conditions", nargs="+", choices=list(CONDITIONS),
                   default=list(CONDITIONS))
    p.add_argument("--terrains", nargs="+", default=[*TEST_NAMES, *ROUGH_NAMES])
    p.add_argument("--policies", nargs="+", default=["proposed", "lee2006", "nominal"])
    p.add_argument("--runs", type=positive_int, default=10)
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--jobs", type=positive_int, default=2)
    args = p.parse_args()
    for name, sim in [("default", SimConfig())] + [(c, CONDITIONS[c][1])
                                                     for c in args.conditions]:
        print(f"{name}: {len(args.terrains) * len(args.policies) * args.runs} runs", flush=True)
        evaluate(terrains=args.terrains, policies=args.policies, runs=args.runs,
                 seed=args.seed, jobs=args.jobs, out_dir=f"{args.out}/{name}", sim=sim)
    text = table(args.out, args.conditions, args.policies)
    atomic_write_text(f"{args.out}/robustness.md", text)
    print(text, end="")


if __name__ == "__main__":
    run_script(main)
