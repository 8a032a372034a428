"""Where the swing feet really land: every step's foothold against its landing.

    python examples/missed_footholds.py [--policy proposed] [--terrains ...] [--seeds 20]
                                        [--jobs 2] [--max-sim-time S] [--config SIM.yaml]

Walks each terrain (default: the 12 training terrains) once per seed with one policy and
reads every closed step from the FootholdPlanner's log (``WalkOutcome.landings``: the
swing leg's lift-off point, its foothold and where its foot stood when the next step
was planned).  A step whose foot lands more than 2 cm from its foothold is a missed
foothold, a failed action of the run's record (step_planner.MISSED_TARGET_DISTANCE).
It prints how many steps missed, how far and which way (along the step's heading:
negative is short of the foothold), how often steps up, down and on one level missed,
and FootIK's failures per run.  It also counts the steps whose swing needed an apex out of
the leg's reach (``Landing.apex_reachable``: from the body pose held during the swing, the
foot cannot be at the apex above the start, the middle and the end of its path), how
many of those missed, and how many such swings the walks with a fall had against those
without (docs/limitations.md).  Last, the swings whose knee or shank the reward's leg
check predicts to strike the perceived map (gait.swing.swing_leg_clearance_profile):
where along the swing, and how many of them a higher apex (``--raise``, each in cm)
would clear: a swing path can change its middle, not its lift-off or its touchdown.

This is how the IK's fallback was found (CHANGELOG.md):
``--config`` on a file holding ``ik_fallback: hold`` gives the walks before it, where
whole steps froze in mid-air.
"""

import numpy as np
from joblib import Parallel, delayed

from footdrake.cli import ArgumentParser, nonneg_int, positive_float, positive_int, run_script
from footdrake.gait.crawl import rotation_z
from footdrake.gait.swing import swing_leg_clearance_profile
from footdrake.io import config_option
from footdrake.planning.step_planner import MISSED_TARGET_DISTANCE
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.builtin import training_terrain_names

LEVEL = 0.01
"""A step whose foothold is within this of its lift-off point's height is on one level [m]."""


def landings_of(terrain: str, policy: str, seed: int, max_sim_time, sim: SimConfig,
                raises=()):
    """(rows (k, 10 + len(raises)): miss distance, along and across the heading, rise of
    the step and miss in height [m], 1 where the foothold was missed (Landing.missed), 1
    where the swing's apex was out of reach (not Landing.apex_reachable), the leg's
    smallest clearance above the perceived map at lift-off, between, and at touchdown
    (swing_leg_clearance_profile), and its smallest clearance with the apex higher by each
    of ``raises`` [m]; FootIK's failures; falls) of one walk."""
    out = simulate_walk(WalkConfig(terrain=terrain, policy=policy, seed=seed,
                                   max_sim_time=max_sim_time, sim=sim))
    rows = []
    for landing in out.landings:
        miss = landing.p_WF_landed - landing.p_WF_target
        along, across = miss[:2] @ rotation_z(landing.yaw)  # in the step's heading frame
        apexes = landing.apex_z + np.array((0.0,) + tuple(raises))
        clear = swing_leg_clearance_profile(
            out.height_map, landing.leg, landing.p_WF_start,
            np.broadcast_to(landing.p_WF_target, (len(apexes), 3)), apexes,
            landing.p_WB_swing, landing.rpy_swing)
        rows.append((np.linalg.norm(miss), along, across,
                     landing.p_WF_target[2] - landing.p_WF_start[2], miss[2], landing.missed,
                     not landing.apex_reachable, clear[0, 0], clear[0, 1:-1].min(),
                     clear[0, -1], *clear[1:].min(-1)))
    return (np.array(rows, float).reshape(-1, 10 + len(raises)), out.ik_failures,
            out.record["falls"])


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", default="proposed")
    p.add_argument("--terrains", nargs="+", default=list(training_terrain_names()))
    p.add_argument("--seeds", type=nonneg_int, nargs="+", default=[20])
    p.add_argument("--jobs", type=positive_int, default=2)
    p.add_argument("--max-sim-time", type=positive_float, default=None)
    p.add_argument("--config", help="a SimConfig YAML file (default: the defaults)")
    p.add_argument("--raise", dest="raises", type=positive_float, nargs="+",
                   default=[1.0, 2.0, 3.0],
                   help="apex raises to test against the predicted leg strikes [cm]")
    args = p.parse_args()
    sim = config_option(SimConfig, args.config)
    walks = [(t, s) for t in args.terrains for s in args.seeds]
    results = Parallel(n_jobs=args.jobs)(
        delayed(landings_of)(t, args.policy, s, args.max_sim_time, sim,
                             [r / 100 for r in args.raises]) for t, s in walks)
    a = np.concatenate([rows for rows, _, _ in results])
    missed = a[:, 5] > 0
    print(f"{len(a)} steps of {args.policy} in {len(walks)} walks, {missed.sum()} of them "
          f"missed their foothold by more than {100 * MISSED_TARGET_DISTANCE:.0f} cm "
          f"({100 * missed.mean() if len(a) else 0:.0f} %)")
    if missed.any():
        m = a[missed] * 100
        along = np.percentile(m[:, 1], [10, 50, 90])
        print(f"  missed by {np.median(m[:, 0]):.1f} cm (median); along the heading "
              f"{along[1]:+.1f} cm (10 % / 90 %: {along[0]:+.1f} / {along[2]:+.1f}), "
              f"across {np.median(m[:, 2]):+.1f} cm, in height {np.median(m[:, 4]):+.1f} cm")
    rise = a[:, 3]
    kinds = {"up": rise > LEVEL, "down": rise < -LEVEL, "on one level": np.abs(rise) <= LEVEL}
    print("  missed, by step: " + ", ".join(
        f"{name} {missed[k].sum()} of {k.sum()}" for name, k in kinds.items()))
    failures = [f for _, f, _ in results]
    print(f"  FootIK failures per walk: {np.median(failures):.0f} median, "
          f"{min(failures)} to {max(failures)}")
    high = a[:, 6] > 0
    print(f"  swing apex out of reach: {high.sum()} of {len(a)} steps, "
          f"{missed[high].sum()} of them missed (of the others {missed[~high].sum()})")
    per_walk = np.array([rows[:, 6].sum() for rows, _, _ in results])
    fell = np.array([falls > 0 for _, _, falls in results])
    print("  swings out of reach per walk: " + ", ".join(
        f"{per_walk[k].mean():.1f} in the {k.sum()} walks {label}"
        for k, label in ((fell, "with a fall"), (~fell, "without")) if k.any()))
    lift, middle, touch = a[:, 7] < 0, a[:, 8] < 0, a[:, 9] < 0
    strike = lift | middle | touch
    print(f"  predicted leg strikes (knee or shank below the perceived map): {strike.sum()} of "
          f"{len(a)} swings; at lift-off {lift.sum()}, in between {middle.sum()}, at "
          f"touchdown {touch.sum()}; {(middle & ~lift & ~touch).sum()} only in between")
    print("  of those, cleared by a higher apex: " + ", ".join(
        f"+{r:g} cm {(strike & (a[:, 10 + j] >= 0)).sum()}"
        for j, r in enumerate(args.raises)))


if __name__ == "__main__":
    run_script(main)
