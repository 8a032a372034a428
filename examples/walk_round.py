"""Did the walks climb the obstacles, or pass round their end?

    python examples/walk_round.py [--kinds mesa gaps stones] [--height 0.06] [--runs 3]
                                  [--seed 100] [--policies proposed nominal expert]
                                  [--half-width 1.5] [--jobs 2] [--config SIM.yaml]

Walks the ladder's terrains (run k of each kind: the terrain of seed 1000 + ``--seed`` + k
with the walk's seed ``--seed`` + k, as ``footdrake ladder --seed`` does), with their
obstacles ``--half-width`` to either side of the centre line (the ladder's 1.5 m by
default; 0.5 gives the training set's width), and prints one line per walk: its success
and falls, and how far off the centre line its body went at any step.  A body centre
beyond the obstacles' half width walked beside them, not over them: round the end of a
mesa, of a flight of stairs or of a stone field.  The last line per policy counts the
successful walks that did.
"""

from joblib import Parallel, delayed

from footdrake.cli import ArgumentParser, add_cell_arguments, positive_float, run_script
from footdrake.experiment.ladder import cell_jobs, cell_terrain_file
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.families import FAMILY_HALF_WIDTH, TRAINING_HALF_WIDTH


def walk_offside(kind: str, height: float, terrain_seed: int, policy: str, seed: int,
                 sim: SimConfig, half_width: float) -> tuple[dict, float]:
    """(walk record, the largest |y| of the body centre over the walk's steps [m])."""
    with cell_terrain_file(kind, height, terrain_seed, half_width=half_width) as path:
        out = simulate_walk(WalkConfig(terrain=path, policy=policy, seed=seed, sim=sim))
    ys = [abs(float(landing.p_WB_swing[1])) for landing in out.landings]
    return out.record, max(ys, default=0.0)


def main():
    p = ArgumentParser(description=__doc__.split("\n\n")[0])
    add_cell_arguments(p, ["mesa", "gaps", "stones"], 3, ["proposed", "nominal", "expert"])
    p.add_argument("--half-width", type=positive_float, default=FAMILY_HALF_WIDTH,
                   help="how far the obstacles reach to either side of the centre line [m] "
                        f"(default {FAMILY_HALF_WIDTH:g}, at least {TRAINING_HALF_WIDTH:g})")
    args = p.parse_args()
    if args.half_width < TRAINING_HALF_WIDTH:
        p.error(f"argument --half-width: {args.half_width:g} m is below "
                f"{TRAINING_HALF_WIDTH:g} m, the inner layout's half width")
    sim, jobs = cell_jobs(args)
    results = Parallel(n_jobs=args.jobs)(
        delayed(walk_offside)(*job, sim, args.half_width) for job in jobs)
    round_end = {policy: [0, 0] for policy in args.policies}
    for (kind, height, terrain_seed, policy, seed), (record, y) in zip(jobs, results,
                                                                         strict=True):
        beside = y > args.half_width
        print(f"{kind} {height * 100:g} cm, terrain seed {terrain_seed}, {policy} seed {seed}: "
              f"success {record['success']}, {record['falls']} falls, body up to {y:.2f} m "
              f"off the centre line{' (beside the obstacles)' if beside else ''}")
        round_end[policy][0] += bool(record["success"])
        round_end[policy][1] += bool(record["success"]) and beside
    for policy, (wins, beside) in round_end.items():
        print(f"{policy}: {wins} successes of {args.runs * len(args.kinds)} walks, "
              f"{beside} of them beside the obstacles (|y| > {args.half_width:g} m)")


if __name__ == "__main__":
    run_script(main)
