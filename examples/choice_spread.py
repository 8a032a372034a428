"""Where on the candidate grid each policy's choices fall: near the nominal, or at its edges.

    python examples/choice_spread.py [--kinds gaps mesa ...] [--height 0.06] [--runs 2]
                                     [--seed 100] [--policies proposed nominal expert]
                                     [--jobs 2] [--config SIM.yaml]

Walks the ladder's terrains (run k of each kind: the terrain of seed 1000 + ``--seed`` + k
with the walk's seed ``--seed`` + k, as ``footdrake ladder --seed`` does) and reads, at
every decision, the chosen candidate's place on the grid (``candidates.grid_x`` along the
heading by ``grid_y`` across it, the nominal foothold at its centre).  For each policy it
prints how many cells off the nominal the choices lie along and across the heading, the
share of choices on the grid's outer ring, and the counts per column and per row.

A value that is linear in features which change steadily with the foothold's place
(eq. 5) is highest at an edge or a corner of the grid unless its terrain features break
the tie: choices on the outer ring far more often than the ring's share of the cells point
at that.  A foot chosen at the grid's side stands out of its hip's line, where Table 1's
hip roll limit lets it lift least (docs/limitations.md).
"""

import numpy as np
from joblib import Parallel, delayed

from footdrake.cli import ArgumentParser, add_cell_arguments, run_script
from footdrake.experiment.ladder import cell_jobs, cell_terrain_file
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk


def walk_choices(kind: str, height: float, terrain_seed: int, policy: str, seed: int,
                 sim: SimConfig) -> np.ndarray:
    """(decisions, 2) the chosen candidates' grid offsets from the nominal (along, across)
    of one walk, in cells."""
    with cell_terrain_file(kind, height, terrain_seed) as path:
        out = simulate_walk(WalkConfig(terrain=path, policy=policy, seed=seed,
                                       keep_decisions=True, sim=sim))
    gx, gy = sim.candidates.grid_x, sim.candidates.grid_y
    chosen = np.array([d.chosen for d in out.decisions], int)
    return np.stack([chosen % gx - gx // 2, chosen // gx - gy // 2], -1).reshape(-1, 2)


def spread_lines(policy: str, cells: np.ndarray, grid_x: int, grid_y: int) -> list[str]:
    """The printed summary of one policy's choices ``cells`` (k, 2) on a grid_x x grid_y
    grid."""
    n = max(len(cells), 1)
    along, across = np.abs(cells[:, 0]), np.abs(cells[:, 1])
    ring = (along == grid_x // 2) | (across == grid_y // 2)
    ring_cells = grid_x * grid_y - max(grid_x - 2, 0) * max(grid_y - 2, 0)
    return [
        f"{policy}: {len(cells)} choices; off the nominal by {along.mean():.2f} cells along "
        f"and {across.mean():.2f} across on average; on the grid's outer ring "
        f"{100 * ring.sum() / n:.0f} % (the ring holds {100 * ring_cells / (grid_x * grid_y):.0f} "
        f"% of the cells)",
        "  along, back to front: " + " ".join(
            str(int(c)) for c in np.bincount(cells[:, 0] + grid_x // 2, minlength=grid_x)),
        "  across, right to left: " + " ".join(
            str(int(c)) for c in np.bincount(cells[:, 1] + grid_y // 2, minlength=grid_y)),
    ]


def main():
    p = ArgumentParser(description=__doc__.split("\n\n")[0])
    add_cell_arguments(p, ["gaps", "mesa"], 2, ["proposed", "nominal", "expert"])
    args = p.parse_args()
    sim, jobs = cell_jobs(args)
    results = Parallel(n_jobs=args.jobs)(delayed(walk_choices)(*job, sim) for job in jobs)
    per_policy = len(args.kinds) * args.runs
    for i, policy in enumerate(args.policies):
        cells = np.concatenate(results[i * per_policy:(i + 1) * per_policy])
        print("\n".join(spread_lines(policy, cells, sim.candidates.grid_x,
                                     sim.candidates.grid_y)))


if __name__ == "__main__":
    run_script(main)
