"""Where a decision's time goes in the closed loop: the walk's own decisions, timed four ways.

    python examples/decision_latency.py [--terrain terrain1] [--time 20]

1. In the walk: the FootholdPlanner's own timer (what `footdrake bench` reports).
2. In the walk, repeated at once: the same walk again, each decision's state decided a
   second time right after the planner's own decision, with the caches it warmed.
3. Back to back: the same states replayed one after another (the candidates and the
   eq. 4 argmax; the fastest of 9 passes per decision, then the median over decisions).
4. After physics: the same states replayed, each after a second walking diagram (the
   nominal policy) has been advanced by one crawl step, as the walk's planner decides
   once per step with the physics in between.

The gaps between 1 and 2 and between 3 and 4 are the cost of the caches the physics leaves
cold; README ("The decision") discusses it.  One BLAS thread, as in a walk.
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from footdrake.learning.model import default_model_path, load_model
from footdrake.learning.policies import ValueFunctionPolicy
from footdrake.planning.candidates import make_candidates
from footdrake.planning.policy import NominalPolicy
from footdrake.sim.config import SimConfig
from footdrake.sim.diagram import MakeWalkDiagram, set_walk_pose, standing_pose
from footdrake.sim.walk import one_blas_thread, start_pose_from_seed
from footdrake.terrain.builtin import resolve_terrain


class RecordingPolicy:
    """Delegates to ``policy`` and keeps every state it was asked about; with ``redo``, also
    times ``redo(state)`` right after each decision (in ``again``, milliseconds)."""

    def __init__(self, policy, redo=None):
        self.policy, self.name, self.states = policy, policy.name, []
        self.redo, self.again = redo, []

    def prepare(self, height_map):
        self.policy.prepare(height_map)

    def choose(self, state, candidates, height_map, goal_xy):
        self.states.append(state)
        k = self.policy.choose(state, candidates, height_map, goal_xy)
        if self.redo is not None:
            self.again.append(self.redo(state))
        return k


def walking_simulator(sim, terrain, policy, height_map, seed=0):
    """A walk's diagram and an initialised Simulator, standing at the seed's start."""
    xy, yaw = start_pose_from_seed(terrain, seed, sim)
    pose = standing_pose(terrain, xy, yaw, sim)
    walk = MakeWalkDiagram(sim, terrain, policy, height_map, np.asarray(terrain.goal, float),
                           pose)
    simulator = Simulator(walk.diagram)
    set_walk_pose(walk, simulator.get_mutable_context(), pose)
    simulator.Initialize()
    return walk, simulator


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--terrain", default="terrain1")
    p.add_argument("--time", type=float, default=20.0, help="simulated seconds of the walk")
    args = p.parse_args()
    sim, terrain = SimConfig(), resolve_terrain(args.terrain)
    model = load_model(default_model_path())
    hm = sim.perception.perceive(terrain, 0)
    goal = np.asarray(terrain.goal, float)
    with one_blas_thread():
        inner = ValueFunctionPolicy(model, "proposed")

        def decide(state):
            t0 = time.perf_counter()
            c = make_candidates(state, hm, sim.crawl, sim.candidates)
            inner.choose(state, c, hm, goal)
            return (time.perf_counter() - t0) * 1e3

        policy = RecordingPolicy(inner)
        walk, simulator = walking_simulator(sim, terrain, policy, hm)
        simulator.AdvanceTo(args.time)
        in_walk = np.array(walk.planner.latencies) * 1e3
        # The same walk again (decisions are pure: it takes the same path), each decision
        # repeated at once: the cost in the walk with the caches the first one warmed.
        repeating = RecordingPolicy(inner, redo=decide)
        _, simulator = walking_simulator(sim, terrain, repeating, hm)
        simulator.AdvanceTo(args.time)

        back_to_back = np.array([[decide(s) for s in policy.states] for _ in range(9)]).min(0)
        _, between = walking_simulator(sim, terrain, NominalPolicy(), hm)
        after_physics = []
        for s in policy.states:
            between.AdvanceTo(between.get_context().get_time() + sim.crawl.step_duration)
            after_physics.append(decide(s))
    print(f"{len(in_walk)} decisions of `proposed` on {args.terrain}, "
          f"{sim.candidates.count} candidates each; median [ms]:")
    print(f"  in the walk                       {np.median(in_walk):.3f}")
    print(f"  in the walk, repeated at once     {np.median(repeating.again):.3f}")
    print(f"  replayed back to back             {np.median(back_to_back):.3f}")
    print(f"  replayed after a step of physics {np.median(after_physics):.3f}")


if __name__ == "__main__":
    main()
