"""What keeps a stuck robot stuck: the stances with no reachable foothold, and what frees them.

    python examples/stuck_stances.py [--policy proposed] [--terrains ...] [--seed 20]
                                     [--config SIM.yaml]

Walks ``--policy`` once on each terrain (default: the 12 training terrains with seed 20,
about a minute; never the test terrains unless named) with the default SimConfig (or
``--config``'s; ``recovery_turn: 0`` there gives the stances before the turn retries), and
keeps every stance in which the planner found no reachable candidate even after its
recovery retries (planning/step_planner.candidates_for_some_leg: the lower body, the
turns, with ``recovery_stance_heading`` the stance's own heading and, with
``recovery_other_legs``, the other legs): the robot is then
re-placed where it stood and the fall is counted.  For each stance, at the lowest body the
planner tried, it prints which reachability tests fail for every candidate
(``Candidates.reach_tests``: the swing foot's lift-off point and the foothold from the
swing's body pose, the four feet from the next pose) and the lift-off's hip roll against
Table 1's limit less the planning margin.  Then it counts the stances each further retry
would free (some candidate reachable):

- the body moved to any point of a grid inside the stance's support triangle;
- the body 1 or 2 cm higher than the gait's;
- the body 3, 4 or 5 cm lower, with twice the crawl's largest tilt;
- no margin to the joint limits (``make_candidates(..., limits_margin=0)``), at any of
  the body heights the planner tried;
- the body turned by 0.04, 0.08, 0.16 or 0.3 rad either way from the walk's heading, at
  any of the body heights the planner tried (one line each; the planner's own turn
  retries, ``recovery_turn``, go up to 0.16 by default);
- the body turned to the heading the stance itself points along, from its hind feet to
  its front feet, at any of the body heights the planner tried (the retry of
  ``recovery_stance_heading``, on by default, so with the defaults it frees none);
- another leg, with all of the planner's retries, reaching a foothold (the retry of
  ``recovery_other_legs``, off by default).

CHANGELOG.md (the turns before giving up) and docs/findings.md report its runs with
the defaults of their day and with `recovery_turn: 0`.
"""

from dataclasses import replace

import numpy as np

import footdrake.planning.step_planner as step_planner
from footdrake.cli import ArgumentParser, nonneg_int, positive_float, run_script
from footdrake.gait.crawl import stance_triangle
from footdrake.io import config_option
from footdrake.planning.candidates import LIMITS_MARGIN, make_candidates
from footdrake.planning.transition import initial_state
from footdrake.robot.kinematics import feet_in_body, leg_ik
from footdrake.robot.model import JOINT_LIMITS, LEGS
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk
from footdrake.terrain.builtin import training_terrain_names

TESTS = ("lift-off", "foothold", *(f"next {leg}" for leg in LEGS))
"""The columns of Candidates.reach_tests."""


def record_stuck_stances(terrains, policy: str, seed: int, max_sim_time=None,
                         sim: SimConfig | None = None) -> list:
    """Walks ``policy`` on each terrain (with SimConfig ``sim``, default the defaults);
    returns (feet, yaw, leg, problem) of every stance the planner's recovery left without
    a reachable candidate."""
    real, stuck = step_planner.candidates_for_some_leg, []

    def recording(feet, yaw, leg, problem, *handed_off):
        state, candidates = real(feet, yaw, leg, problem, *handed_off)
        if not candidates.reachable.any():
            stuck.append((np.array(feet), yaw, leg, problem))
        return state, candidates

    step_planner.candidates_for_some_leg = recording  # next_step looks it up per call
    try:
        for terrain in terrains:
            simulate_walk(WalkConfig(terrain=terrain, policy=policy, seed=seed,
                                     max_sim_time=max_sim_time, sim=sim or SimConfig()))
    finally:
        step_planner.candidates_for_some_leg = real
    return stuck


def lowest_crawl(problem):
    """The crawl of the planner's last retry at the walk's heading: no stability margin,
    the body lowest."""
    return step_planner.zero_margin_crawls(problem)[-1]


def frees(feet, yaw, leg, problem, crawl, limits_margin=LIMITS_MARGIN, p_xy=None) -> bool:
    """Whether some candidate is reachable with ``crawl`` (and the body at ``p_xy``)."""
    state = initial_state(feet, yaw, crawl, leg)
    if p_xy is not None:
        state = replace(state, p_WB=np.array([p_xy[0], p_xy[1], state.p_WB[2]]))
    c = make_candidates(state, problem.height_map, crawl, problem.candidates, limits_margin)
    return bool(c.reachable.any())


def in_triangle_grid(tri: np.ndarray, n: int = 10) -> np.ndarray:
    """Points strictly inside triangle ``tri`` (3, 2): a barycentric grid of step 1/n."""
    w = np.array([(i, j, n - i - j) for i in range(1, n) for j in range(1, n - i)], float)
    return (w / n) @ tri


def retries(feet, yaw, leg, problem) -> dict:
    """Which further retries free the stance (see the module docstring)."""
    tried = step_planner.zero_margin_crawls(problem)  # the body heights the planner tried
    crawl, base = tried[-1], tried[0]  # the lowest body; the gait's, without margin
    h = problem.crawl.body_height
    return {
        "body anywhere in the support triangle": any(
            frees(feet, yaw, leg, problem, crawl, p_xy=p)
            for p in in_triangle_grid(stance_triangle(feet, leg))),
        "body 1-2 cm higher": any(
            frees(feet, yaw, leg, problem, replace(base, body_height=h + d))
            for d in (0.01, 0.02)),
        "body 3-5 cm lower, twice the tilt": any(
            frees(feet, yaw, leg, problem,
                  replace(base, body_height=h - d, max_body_tilt=2 * base.max_body_tilt))
            for d in (0.03, 0.04, 0.05)),
        "no margin to the joint limits, at a height the planner tried": any(
            frees(feet, yaw, leg, problem, c, 0.0) for c in tried),
        **{f"body turned by {turn:g} rad either way, at a height the planner tried": any(
            frees(feet, yaw + sign * turn, leg, problem, c)
            for sign in (1, -1) for c in tried) for turn in TURNS},
        "the stance's own heading, at a height the planner tried":
            step_planner.candidates_with_recovery(
                feet, yaw, leg, replace(problem, recovery_stance_heading=True))[1]
            .reachable.any(),
        "another leg, with the planner's retries": step_planner.candidates_for_some_leg(
            feet, yaw, leg, replace(problem, recovery_other_legs=True))[1].reachable.any(),
    }


TURNS = (0.04, 0.08, 0.16, 0.3)
"""The heading changes [rad] whose retries ``retries`` counts."""


def diagnose(feet, yaw, leg, problem) -> tuple[list[str], float]:
    """(the reachability tests that no candidate passes, the lift-off's hip roll [rad]) at
    the planner's lowest body."""
    crawl = lowest_crawl(problem)
    state = initial_state(feet, yaw, crawl, leg)
    c = make_candidates(state, problem.height_map, crawl, problem.candidates)
    failing = [name for name, ok in zip(TESTS, c.reach_tests.any(0), strict=True) if not ok]
    p_BF = feet_in_body(feet[leg][None, None], state.p_WB[None], state.rpy_WB[None])[0, 0]
    q, _ = leg_ik(p_BF, leg, 0.0, 0.0)
    return failing, float(q[0])


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", default="proposed")
    p.add_argument("--terrains", nargs="+", default=list(training_terrain_names()))
    p.add_argument("--seed", type=nonneg_int, default=20)
    p.add_argument("--max-sim-time", type=positive_float, default=None)
    p.add_argument("--config", help="a SimConfig YAML file (default: the defaults)")
    args = p.parse_args()
    sim = config_option(SimConfig, args.config)
    stuck = record_stuck_stances(args.terrains, args.policy, args.seed, args.max_sim_time, sim)
    roll_limit = float(JOINT_LIMITS[0, 0, 1]) - LIMITS_MARGIN
    print(f"{len(stuck)} stuck stances of {args.policy}, seed {args.seed}; at the lowest body "
          f"tried, the tests no candidate passes, and the lift-off's hip roll "
          f"(limit less margin: {roll_limit:.2f} rad):")
    freed, at_roll_limit = {}, 0
    for feet, yaw, leg, problem in stuck:
        failing, roll = diagnose(feet, yaw, leg, problem)
        at_roll_limit += abs(roll) > roll_limit
        print(f"  {LEGS[leg]} swings: fails {', '.join(failing) or 'no single test'}; "
              f"hip roll {roll:+.2f}")
        for name, ok in retries(feet, yaw, leg, problem).items():
            freed[name] = freed.get(name, 0) + ok
    print(f"{at_roll_limit} of {len(stuck)} have the lift-off past the hip roll's limit less "
          "the margin")
    for name, n in freed.items():
        print(f"{name}: frees {n} of {len(stuck)}")


if __name__ == "__main__":
    run_script(main)
