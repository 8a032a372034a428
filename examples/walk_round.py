"""Did the walks climb the obstacles, or pass round their end?

    python examples/walk_round.py [--kinds mesa gaps stones] [--height 0.06] [--runs 3]
                                  [--seed 100] [--policies proposed nominal expert]
                                  [--half-width 1.5] [--jobs 2] [--config SIM.yaml]
    python examples/walk_round.py --terrains rough1 rough3 [--runs 10] [--seed 0] ...

Walks the ladder's terrains (run k of each kind: the terrain of seed 1000 + ``--seed`` + k
with the walk's seed ``--seed`` + k, as ``footdrake ladder --seed`` does), with their
obstacles ``--half-width`` to either side of the centre line (the ladder's 1.5 m by
default; 0.5 gives the training set's width), or with ``--terrains`` built-in terrains
or terrain files, ``--runs`` walks of each with seeds from ``--seed`` on (as ``footdrake
evaluate`` does).  It prints one line per walk: its success and falls, and how far its body
went off the line from start to goal at any step.  A body centre farther off than every
box reaches walked beside the obstacles, not over them: round the end of a mesa, of a
flight of stairs or of a stone field.  The last line per policy counts the successful
walks that did.
"""

from joblib import Parallel, delayed

from footdrake.cli import ArgumentParser, add_cell_arguments, positive_float, run_script
from footdrake.experiment.ladder import cell_jobs, cell_terrain_file
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.builtin import resolve_terrain
from footdrake.terrain.families import FAMILY_HALF_WIDTH, TRAINING_HALF_WIDTH


def obstacles_half_width(terrain) -> float:
    """How far the terrain's boxes reach off the line from start to goal [m]."""
    corners = [(x, y) for b in terrain.boxes for x in (b.lower_xy[0], b.upper_xy[0])
               for y in (b.lower_xy[1], b.upper_xy[1])]
    return max((abs(terrain.offside(xy)) for xy in corners), default=0.0)


def walk_offside(terrain: str, policy: str, seed: int, sim: SimConfig) -> tuple[dict, float]:
    """(walk record, the largest distance of the body centre off the line from start to
    goal over the walk's steps [m])."""
    out = simulate_walk(WalkConfig(terrain=terrain, policy=policy, seed=seed, sim=sim))
    t = resolve_terrain(terrain)
    return out.record, max((abs(t.offside(landing.p_WB_swing[:2])) for landing in out.landings),
                           default=0.0)


def walk_cell_offside(kind, height, terrain_seed, policy, seed, sim, half_width):
    """walk_offside on a ladder cell's terrain, its obstacles ``half_width`` to either side."""
    with cell_terrain_file(kind, height, terrain_seed, half_width=half_width) as path:
        return walk_offside(path, policy, seed, sim)


def main():
    p = ArgumentParser(description=__doc__.split("\n\n")[0])
    add_cell_arguments(p, ["mesa", "gaps", "stones"], 3, ["proposed", "nominal", "expert"])
    p.add_argument("--half-width", type=positive_float, default=FAMILY_HALF_WIDTH,
                   help="how far the ladder's obstacles reach to either side of the centre "
                        f"line [m] (default {FAMILY_HALF_WIDTH:g}, at least "
                        f"{TRAINING_HALF_WIDTH:g})")
    p.add_argument("--terrains", nargs="+", default=None,
                   help="built-in terrains or terrain files instead of the ladder's cells")
    args = p.parse_args()
    if args.half_width < TRAINING_HALF_WIDTH:
        p.error(f"argument --half-width: {args.half_width:g} m is below "
                f"{TRAINING_HALF_WIDTH:g} m, the inner layout's half width")
    sim, jobs = cell_jobs(args)  # checks --config, --height and --policies in either mode
    if args.terrains is None:
        labels = [f"{kind} {height * 100:g} cm, terrain seed {terrain_seed}"
                  for kind, height, terrain_seed, _, _ in jobs]
        results = Parallel(n_jobs=args.jobs)(
            delayed(walk_cell_offside)(*job, sim, args.half_width) for job in jobs)
        widths = [args.half_width] * len(jobs)
    else:
        width = {t: obstacles_half_width(resolve_terrain(t, "--terrains"))
                 for t in args.terrains}
        jobs = [(t, policy, args.seed + k) for policy in args.policies for t in args.terrains
                for k in range(args.runs)]
        labels = [t for t, _, _ in jobs]
        results = Parallel(n_jobs=args.jobs)(delayed(walk_offside)(*job, sim) for job in jobs)
        widths = [width[t] for t, _, _ in jobs]
    round_end = {policy: [0, 0, 0] for policy in args.policies}
    for label, w, (record, y) in zip(labels, widths, results, strict=True):
        beside = y > w
        print(f"{label}, {record['policy']} seed {record['seed']}: success {record['success']}, "
              f"{record['falls']} falls, body up to {y:.2f} m off the centre line"
              f"{f' (beside the obstacles, which reach {w:.2f} m)' if beside else ''}")
        counts = round_end[record["policy"]]
        counts[0] += 1
        counts[1] += bool(record["success"])
        counts[2] += bool(record["success"]) and beside
    for policy, (n, wins, beside) in round_end.items():
        print(f"{policy}: {wins} successes of {n} walks, {beside} of them beside the obstacles")


if __name__ == "__main__":
    run_script(main)
