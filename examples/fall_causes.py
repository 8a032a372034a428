"""Which swings the falls follow: those the leg cannot lift over what they cross.

    python examples/fall_causes.py [--kinds mesa gaps ...] [--height 0.06] [--runs 3]
                                   [--seed 100] [--policies nominal expert] [--jobs 2]
                                   [--config SIM.yaml]

Walks the ladder's terrains (run k of each kind: the terrain of seed 1000 + ``--seed`` + k
with the walk's seed ``--seed`` + k, as ``footdrake ladder --seed`` does) and, at each
decision, reads the measured body pose and feet through a Simulator monitor.  For every
step it asks two questions of the chosen swing, from that pose on the perceived map:

- does its path cross terrain higher than its lower end (an obstacle), with the apex out
  of the leg's reach above the start, the middle or the end of the path (the reward's
  swing-collision test, planning/reward.swing_apex_reachable);
- can the foot rise 1 cm above what its travel crosses, all along it
  (gait/swing.swing_reach_clear, the candidates' ``swing_reach`` check)?

It prints, for all steps, for the step in flight at each fall (the last one that started
before the monitor counted it) and for the step before that one (a fall that a swing sets
off may be counted only in the next step), how many crossed an obstacle and how many of
those failed each test (docs/robot-and-diagram.md).  Falls after swings the leg cannot
lift over what they cross, far more often than such swings occur, point at the swing's
reach, not at the foothold's place.
"""

import numpy as np
from joblib import Parallel, delayed
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import EventStatus

from footdrake.cli import ArgumentParser, add_cell_arguments, run_script
from footdrake.experiment.ladder import cell_jobs, cell_terrain_file
from footdrake.gait.swing import swing_apex, swing_reach_clear
from footdrake.planning.reward import RewardWeights, swing_apex_reachable
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.families import FAMILY_KINDS


def walk_steps(kind: str, height: float, terrain_seed: int, policy: str, seed: int,
               sim: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """(steps (k, 3) bool: the swing crossed an obstacle, its apex was out of reach, the
    foot cannot rise over what it crosses; in_flight (falls,) the index of the step each
    fall happened in, -1 before the first) of one walk."""
    samples = []

    def attach(walk, simulator):
        plant, body = walk.plant, walk.plant.GetBodyByName("body", walk.model)
        feet = [plant.GetFrameByName(f"{leg}_foot", walk.model) for leg in ("LF", "RF", "LH", "RH")]

        def monitor(root_context):
            pc = plant.GetMyContextFromRoot(root_context)
            X_WB = plant.EvalBodyPoseInWorld(pc, body)
            state = walk.monitor.get_monitor_state(walk.monitor.GetMyContextFromRoot(root_context))
            samples.append((root_context.get_time(), X_WB.translation().copy(),
                            RollPitchYaw(X_WB.rotation()).vector(), state.falls,
                            np.array([f.CalcPoseInWorld(pc).translation() for f in feet])))
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)

    with cell_terrain_file(kind, height, terrain_seed) as path:
        out = simulate_walk(WalkConfig(terrain=path, policy=policy, seed=seed,
                                       keep_decisions=True, sim=sim), on_start=attach)
    # The obstacle and apex exactly as the reward's swing-collision term finds them.
    hm, clearance, w = out.height_map, sim.crawl.step_clearance, RewardWeights()
    t = np.array([s[0] for s in samples])
    steps, starts = [], []
    for d in out.decisions:
        _, p_WB, rpy, _, feet = samples[min(int(np.searchsorted(t, d.t_start)), len(t) - 1)]
        a, q = feet[d.leg], d.p_WF[d.chosen]
        apex = float(swing_apex(hm, a, q, clearance, w.swing_half_width))
        crossed = apex - clearance > min(a[2], q[2]) + w.swing_obstacle_tolerance
        steps.append((crossed,
                      crossed and not swing_apex_reachable(d.leg, a, q, apex, p_WB, rpy),
                      not swing_reach_clear(hm, d.leg, a, q[None], p_WB[None], rpy[None])[0]))
        starts.append(d.t_start)
    falls = np.array([s[3] for s in samples])
    at = t[np.flatnonzero(np.diff(falls) > 0) + 1]
    in_flight = np.searchsorted(np.array(starts), at, side="left") - 1
    return np.array(steps, bool).reshape(-1, 3), in_flight


def main():
    p = ArgumentParser(description=__doc__.split("\n\n")[0])
    add_cell_arguments(p, FAMILY_KINDS, 3, ["nominal", "expert"])
    args = p.parse_args()
    sim, jobs = cell_jobs(args)
    results = Parallel(n_jobs=args.jobs)(delayed(walk_steps)(*job, sim) for job in jobs)
    steps = np.concatenate([s for s, _ in results])
    fell = np.concatenate([s[i[i >= 0]] for s, i in results])
    before = np.concatenate([s[i[i >= 1] - 1] for s, i in results])
    n_falls = sum(len(i) for _, i in results)
    print(f"{len(jobs)} walks, {len(steps)} steps, {n_falls} falls")
    for name, rows in (("all steps", steps), ("the step in flight at a fall", fell),
                       ("the step before it", before)):
        n = max(len(rows), 1)
        print(f"{name}: {len(rows)}; crossing an obstacle {rows[:, 0].sum()} "
              f"({100 * rows[:, 0].sum() / n:.0f} %), of which with the apex out of reach "
              f"{rows[:, 1].sum()} ({100 * rows[:, 1].sum() / n:.0f} % of all), the foot unable "
              f"to rise over it {rows[:, 2].sum()} ({100 * rows[:, 2].sum() / n:.0f} %)")


if __name__ == "__main__":
    run_script(main)
