"""How many of the experiment's fall-overs were a stuck robot rather than a tip-over.

    python examples/stuck_falls.py [--runs 10] [--jobs 2] [--policies ...] [--terrains ...]

The experiment's records count a robot with no reachable foothold, re-placed where it
stood, as a fall (docs/limitations.md): the paper's falls
are tip-overs.  This walks the same runs as ``footdrake reproduce`` (run k with seed k,
the bundled model, the default settings, so each run's record is the one in
docs/results/runs.csv) and splits each (terrain, policy) pair's falls into the two kinds
(``WalkOutcome.stuck_replacements``).  The whole protocol takes about 9 minutes with
``--jobs 2``.
"""

from joblib import Parallel, delayed

from footdrake.cli import ArgumentParser, nonneg_int, positive_float, positive_int, run_script
from footdrake.experiment.commands import REPRODUCE_POLICIES
from footdrake.experiment.evaluate import TEST_TERRAINS
from footdrake.sim.walk import WalkConfig, simulate_walk


def falls_of(terrain: str, policy: str, seed: int, max_sim_time: float | None):
    """(falls, of which stuck re-placements) of one run."""
    out = simulate_walk(WalkConfig(terrain=terrain, policy=policy, seed=seed,
                                   max_sim_time=max_sim_time))
    return out.record["falls"], out.stuck_replacements


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--terrains", nargs="+", default=list(TEST_TERRAINS))
    p.add_argument("--policies", nargs="+", default=list(REPRODUCE_POLICIES))
    p.add_argument("--runs", type=positive_int, default=10)
    p.add_argument("--seed", type=nonneg_int, default=0, help="run k uses seed SEED + k")
    p.add_argument("--jobs", type=positive_int, default=2)
    p.add_argument("--max-sim-time", type=positive_float, default=None)
    args = p.parse_args()
    grid = [(t, pol, args.seed + k) for t in args.terrains for pol in args.policies
            for k in range(args.runs)]
    results = Parallel(n_jobs=args.jobs)(
        delayed(falls_of)(t, pol, s, args.max_sim_time) for t, pol, s in grid)
    total = {}
    for (t, pol, _), (falls, stuck) in zip(grid, results, strict=True):
        f, s = total.get((t, pol), (0, 0))
        total[t, pol] = (f + falls, s + stuck)
    print(f"falls over {args.runs} runs per cell: all / stuck re-placements / tip-overs")
    print(f"{'terrain':10s} " + " ".join(f"{pol:>16s}" for pol in args.policies))
    for t in args.terrains:
        cells = [total[t, pol] for pol in args.policies]
        print(f"{t:10s} " + " ".join(f"{f:>6d} /{s:>3d} /{f - s:>3d}" for f, s in cells))
    f_all = sum(f for f, _ in total.values())
    s_all = sum(s for _, s in total.values())
    print(f"all cells: {f_all} falls, {s_all} of them stuck re-placements "
          f"({100 * s_all / max(f_all, 1):.0f} %)")


if __name__ == "__main__":
    run_script(main)
