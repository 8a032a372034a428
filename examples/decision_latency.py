"""Where a decision's time goes in the closed loop: the walk's own decisions, timed four ways.

    python examples/decision_latency.py [--terrain terrain1] [--time 20]

1. In the walk: the FootholdPlanner's own timer (what `footdrake bench` reports), split
   into building the candidates (with the planning state and the recovery loop) and the
   eq. 4 choice.
2. In the walk, repeated at once: the same walk again, each decision's state decided a
   second time right after the planner's own decision, with the caches it warmed.
3. Back to back: the same states replayed one after another (the candidates and the
   eq. 4 argmax; the fastest of 9 passes per decision, then the median over decisions).
4. After physics: the same states replayed, each after a second walking diagram (the
   nominal policy) has been advanced by one crawl step, as the walk's planner decides
   once per step with the physics in between.

The gaps between 1 and 2 and between 3 and 4 are the cost of the caches the physics leaves
cold; docs/performance.md discusses it.  One BLAS thread, as in a walk.

Instruction counts, which a noisy machine does not change (about 2 minutes)::

    valgrind --tool=callgrind --toggle-collect=functools_reduce \
        "$(python -c 'import sys; print(sys.executable)')" \
        examples/decision_latency.py --time 5 --callgrind
    callgrind_annotate callgrind.out.<pid>

(valgrind is given the interpreter itself: where ``python`` is a shell script that starts
it, as pyenv's shims are, valgrind would count the script and not follow the interpreter.)

``--callgrind`` replays the walk's decisions once, then once more each inside
``functools.reduce``, which ``--toggle-collect`` makes the only code counted: the total
divided by the printed number of decisions is the instructions per decision.

``--parts`` replays the walk's decisions after a step of physics, as 4., with a timer
around each of the decision's main functions (module attributes replaced by timed
wrappers; nested ones count inside their callers too) and prints their medians.

``--gaps`` asks whether it is the physics that makes a decision in the walk slow: it
replays the walk's decisions, each after a different kind of gap: none (right after the
same decision); a step of physics; 50 ms asleep; 2, 10 and 50 ms of a plain-Python busy
loop, which touches almost no code or data (if the decision still slows down, and more
the longer the loop, the machine, not the gap's work, cools its caches); and, with two or
more CPUs, a step of physics on this CPU and the decision on a thread pinned to another,
idle one.  The gaps take turns decision by decision, three rounds over the decisions, so
that a machine's slow moments fall on all of them alike; it prints each gap's median and
its ratio to back to back.

``--grids`` asks how much of a decision in the walk grows with the number of candidates:
it walks with grids of 5 x 3, 15 x 9 (the default) and 21 x 13 candidates over the same
area, the grids taking turns over two rounds, and prints each one's median decision in
the walk and the cost per added candidate.  (The walks differ a little, since the grids
offer different footholds; each is the same walk in both rounds.)
"""

import collections
import dataclasses
import functools
import importlib
import os
import queue
import threading
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from footdrake.cli import ArgumentParser, positive_float, run_script
from footdrake.learning.model import default_model_path, load_model
from footdrake.learning.policies import ValueFunctionPolicy
from footdrake.planning.candidates import CandidateConfig, make_candidates
from footdrake.planning.policy import NominalPolicy
from footdrake.sim.config import SimConfig
from footdrake.sim.diagram import MakeWalkDiagram, set_walk_pose, standing_pose
from footdrake.sim.walk import one_blas_thread, start_pose_from_seed
from footdrake.terrain.builtin import resolve_terrain


class RecordingPolicy:
    """Delegates to ``policy``, keeps every state it was asked about and times its choice
    (``choice_ms``); with ``redo``, also keeps ``redo(state)`` of each state, called right
    after the decision (``again``)."""

    def __init__(self, policy, redo=None):
        self.policy, self.name, self.states = policy, policy.name, []
        self.choice_ms, self.redo, self.again = [], redo, []

    def prepare(self, height_map):
        self.policy.prepare(height_map)

    def choose(self, state, candidates, height_map, goal_xy):
        self.states.append(state)
        t0 = time.perf_counter()
        k = self.policy.choose(state, candidates, height_map, goal_xy)
        self.choice_ms.append((time.perf_counter() - t0) * 1e3)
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


PARTS = (
    ("footdrake.planning.candidates", "nominal_foothold_xy"),
    ("footdrake.planning.candidates", "transition"),
    ("footdrake.planning.transition", "body_pose_for_step"),
    ("footdrake.planning.candidates", "_swing_body_pose"),
    ("footdrake.planning.candidates", "points_in_body"),
    ("footdrake.planning.candidates", "leg_ik"),
    ("footdrake.learning.policies", "reward"),
    ("footdrake.planning.reward", "leg_reachable"),
    ("footdrake.planning.reward", "step_edge_distance"),
    ("footdrake.learning.policies", "linear_features"),
    ("footdrake.learning.policies", "template_scores"),
)
"""(module, function) pairs that --parts times, as the module that calls them names them."""


def timed_parts(parts=PARTS):
    """Replaces each function of ``parts`` by a timed wrapper; returns the dict that
    accumulates their seconds (cleared by the caller before each decision)."""
    spent = collections.defaultdict(float)
    for module_name, name in parts:
        module = importlib.import_module(module_name)
        f, label = getattr(module, name), f"{module_name.rsplit('.', 1)[-1]}.{name}"

        def timed(*a, _f=f, _label=label, **k):
            t0 = time.perf_counter()
            try:
                return _f(*a, **k)
            finally:
                spent[_label] += time.perf_counter() - t0

        setattr(module, name, timed)
    return spent


def busy_wait(seconds):
    """A plain-Python loop for ``seconds``: the CPU stays busy on almost no code or data."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        pass


class PinnedThread:
    """Runs calls on a thread pinned to ``cpu`` (while this thread waits), Linux only."""

    def __init__(self, cpu):
        self._calls, self._results = queue.SimpleQueue(), queue.SimpleQueue()
        self._thread = threading.Thread(target=self._serve, args=(cpu,), daemon=True)
        self._thread.start()

    def _serve(self, cpu):
        os.sched_setaffinity(0, {cpu})  # 0: the calling thread
        while (call := self._calls.get()) is not None:
            self._results.put(call())

    def __call__(self, f):
        self._calls.put(f)
        return self._results.get()

    def close(self):
        self._calls.put(None)
        self._thread.join()


def time_gaps(states, total, between, step, rounds=3):
    """{gap: [decision ms]} of deciding each of ``states`` (``total(state)`` -> ms) after
    each kind of gap (the module docstring, ``--gaps``); ``between`` is a walking
    Simulator advanced by ``step`` simulated seconds for a step of physics."""

    def physics(_state):
        between.AdvanceTo(between.get_context().get_time() + step)

    # label -> (the gap, given the state about to be decided; what then decides it)
    gaps = {"back to back": (total, total),  # right after the same decision
            "after a step of physics": (physics, total),
            "after 50 ms asleep": (lambda _: time.sleep(0.05), total),
            "after 2 ms of a busy loop": (lambda _: busy_wait(0.002), total),
            "after 10 ms of a busy loop": (lambda _: busy_wait(0.01), total),
            "after 50 ms of a busy loop": (lambda _: busy_wait(0.05), total)}
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    pinned, mine = None, set(cpus)
    if len(cpus) >= 2:
        os.sched_setaffinity(0, {cpus[0]})
        pinned = PinnedThread(cpus[1])
        gaps["physics here, decision on an idle CPU"] = (
            physics, lambda s: pinned(lambda: total(s)))
    ms = {label: [] for label in gaps}
    try:
        for _ in range(rounds):
            for s in states:
                for label, (gap, decide) in gaps.items():
                    gap(s)
                    ms[label].append(decide(s))
    finally:
        if pinned is not None:
            pinned.close()
            os.sched_setaffinity(0, mine)
    return ms


GRIDS = ((5, 3), (15, 9), (21, 13))
"""--grids' candidate grids (along, across the heading), all over the default grid's area."""
GRID_ROUNDS = 2
"""--grids' walks per grid, the grids taking turns."""


def time_grids(sim, terrain, model, seconds, rounds=GRID_ROUNDS):
    """{(grid_x, grid_y): [decision ms in the walk]} of ``rounds`` walks per grid of GRIDS,
    the grids taking turns (``--grids``)."""
    base = sim.candidates
    hm = sim.perception.perceive(terrain, 0)  # the grid does not change what is perceived
    ms = {grid: [] for grid in GRIDS}
    for _ in range(rounds):
        for gx, gy in GRIDS:
            # The same extent as the default grid: spacing scaled to the number of gaps.
            grid = CandidateConfig(gx, gy, base.spacing_x * (base.grid_x - 1) / max(gx - 1, 1),
                                   base.spacing_y * (base.grid_y - 1) / max(gy - 1, 1))
            config = dataclasses.replace(sim, candidates=grid)
            walk, simulator = walking_simulator(config, terrain,
                                                ValueFunctionPolicy(model, "proposed"), hm)
            simulator.AdvanceTo(seconds)
            ms[(gx, gy)] += [t * 1e3 for t in walk.planner.latencies]
    return ms


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--terrain", default="terrain1")
    p.add_argument("--time", type=positive_float, default=20.0,
                   help="simulated seconds of the walk")
    p.add_argument("--callgrind", action="store_true",
                   help="only replay the decisions for callgrind (see the docstring)")
    p.add_argument("--parts", action="store_true",
                   help="only time the decision's main functions after physics (docstring)")
    p.add_argument("--gaps", action="store_true",
                   help="only replay the decisions after different gaps (docstring)")
    p.add_argument("--grids", action="store_true",
                   help="only walk with three candidate grids (docstring)")
    args = p.parse_args()
    sim, terrain = SimConfig(), resolve_terrain(args.terrain)
    model = load_model(default_model_path())
    if args.grids:
        with one_blas_thread():
            ms = time_grids(sim, terrain, model, args.time)
        med = {grid: float(np.median(v)) for grid, v in ms.items()}
        (gx0, gy0), (gx1, gy1) = GRIDS[0], GRIDS[-1]
        slope = (med[GRIDS[-1]] - med[GRIDS[0]]) / (gx1 * gy1 - gx0 * gy0) * 1e3
        print(f"decisions of `proposed` on {args.terrain} in the walk, by candidate grid, "
              f"{GRID_ROUNDS} rounds; median ms:")
        for (gx, gy), m in med.items():
            print(f"  {gx:2d} x {gy:2d} = {gx * gy:3d} candidates  {m:7.3f}  "
                  f"({len(ms[(gx, gy)])} decisions)")
        print(f"  per added candidate: {slope:.2f} us")
        return
    hm = sim.perception.perceive(terrain, 0)
    goal = np.asarray(terrain.goal, float)
    with one_blas_thread():
        inner = ValueFunctionPolicy(model, "proposed")

        def decide(state):
            """(candidates, choice) milliseconds of deciding ``state`` again."""
            t0 = time.perf_counter()
            c = make_candidates(state, hm, sim.crawl, sim.candidates)
            t1 = time.perf_counter()
            inner.choose(state, c, hm, goal)
            return (t1 - t0) * 1e3, (time.perf_counter() - t1) * 1e3

        policy = RecordingPolicy(inner)
        walk, simulator = walking_simulator(sim, terrain, policy, hm)
        simulator.AdvanceTo(args.time)
        if args.callgrind:
            for s in policy.states:  # warm, not counted
                decide(s)
            for s in policy.states:
                functools.reduce(lambda _, __, s=s: decide(s), [0], None)
            print(f"{len(policy.states)} decisions replayed inside functools.reduce")
            return
        if args.parts:
            _, between = walking_simulator(sim, terrain, NominalPolicy(), hm)
            spent, per_decision = timed_parts(), collections.defaultdict(list)
            for s in policy.states:
                between.AdvanceTo(between.get_context().get_time() + sim.crawl.step_duration)
                spent.clear()
                c_ms, choice_ms = decide(s)
                per_decision["candidates (make_candidates)"].append(c_ms)
                per_decision["choice (policy.choose)"].append(choice_ms)
                for label, seconds in spent.items():
                    per_decision[label].append(seconds * 1e3)
            n = len(policy.states)
            print(f"{n} decisions of `proposed` on {args.terrain}, each after a step of "
                  f"physics; median ms over the decisions that call each part:")
            for label, ms in sorted(per_decision.items(), key=lambda kv: -np.median(kv[1])):
                print(f"  {label:34s} {np.median(ms):7.3f}  ({len(ms)} of {n})")
            return
        if args.gaps:
            _, between = walking_simulator(sim, terrain, NominalPolicy(), hm)
            ms = time_gaps(policy.states, lambda s: sum(decide(s)), between,
                           sim.crawl.step_duration)
            base = np.median(ms["back to back"])
            print(f"{len(policy.states)} decisions of `proposed` on {args.terrain}, "
                  f"3 rounds; median ms, and ratio to back to back:")
            for label, values in ms.items():
                print(f"  {label:40s} {np.median(values):7.3f} {np.median(values) / base:6.2f}")
            return
        in_walk = np.array(walk.planner.latencies) * 1e3
        choice = np.array(policy.choice_ms)
        # The same walk again (decisions are pure: it takes the same path), each decision
        # repeated at once: the cost in the walk with the caches the first one warmed.
        repeating = RecordingPolicy(inner, redo=decide)
        _, simulator = walking_simulator(sim, terrain, repeating, hm)
        simulator.AdvanceTo(args.time)
        again = np.array(repeating.again)

        def total(state):
            return sum(decide(state))

        back_to_back = np.array([[total(s) for s in policy.states] for _ in range(9)]).min(0)
        _, between = walking_simulator(sim, terrain, NominalPolicy(), hm)
        after_physics = []
        for s in policy.states:
            between.AdvanceTo(between.get_context().get_time() + sim.crawl.step_duration)
            after_physics.append(total(s))
    med = np.median
    print(f"{len(in_walk)} decisions of `proposed` on {args.terrain}, "
          f"{sim.candidates.count} candidates each; medians [ms]:")
    print(f"{'':34s} {'total':>7s} {'candidates':>11s} {'choice':>7s}")
    print(f"  {'in the walk':32s} {med(in_walk):7.3f} {med(in_walk - choice):11.3f} "
          f"{med(choice):7.3f}")
    print(f"  {'in the walk, repeated at once':32s} {med(again.sum(1)):7.3f} "
          f"{med(again[:, 0]):11.3f} {med(again[:, 1]):7.3f}")
    print(f"  {'replayed back to back':32s} {med(back_to_back):7.3f}")
    print(f"  {'replayed after a step of physics':32s} {med(after_physics):7.3f}")


if __name__ == "__main__":
    run_script(main)
