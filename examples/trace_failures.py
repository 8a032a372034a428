"""Why a walk fell: what struck the terrain, how hard the joints pushed, what the planner saw.

    python examples/trace_failures.py --kind mesa --height 0.06 --terrain-seed 1000 \
        --policy expert --seed 0 [--falls 3] [--window 0.6]
    python examples/trace_failures.py --terrain rough4 --policy proposed --seed 2

Walks one run (a terrain of the ladder, by kind, height and terrain seed as
``footdrake ladder`` generates it, or any built-in terrain or terrain file) and samples it
every 10 ms through a Simulator monitor: the body's pose, the contact force on each robot
part (body, thighs, shanks, feet) from the terrain, and the net actuation of each joint.
The walk is the one ``footdrake ladder`` / ``evaluate`` records (the monitor only reads).
For each of the first ``--falls`` fall-overs it prints, over the ``--window`` seconds
before it:

- each robot part other than a standing foot that touched the terrain: its peak force and
  when it first touched; the knee is where a thigh capsule ends, so a knee strike shows as
  the thigh or the shank;
- each joint's peak |torque| and the share of samples at the URDF's effort limit (4 N m,
  which Drake enforces);
- the step in progress and the one before it (a fall that a swing sets off may be counted
  only in the next step): the swing leg, its chosen foothold with the height the planner
  perceived there and the true height, and the highest true and perceived terrain along
  the straight line from lift-off to foothold (what the swing had to clear).
"""

from __future__ import annotations

from contextlib import ExitStack

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import EventStatus

from footdrake.cli import ArgumentParser, nonneg_int, positive_float, positive_int, run_script
from footdrake.robot.model import JOINT_NAMES, LEGS
from footdrake.sim.torques import effort_limit
from footdrake.sim.walk import WalkConfig, simulate_walk

SAMPLE_PERIOD = 0.01


class Trace:
    """Samples of one walk, taken by a Simulator monitor."""

    def __init__(self):
        self.t, self.rpy, self.p_WB, self.forces, self.tau, self.falls = [], [], [], [], [], []
        self.parts: list[str] = []
        self.limit_nm = float("nan")
        self._next = 0.0

    def attach(self, walk, simulator):
        self.walk = walk
        plant, model = walk.plant, walk.model
        self.limit_nm = effort_limit(plant, model)
        inspector = walk.scene_graph.model_inspector()
        self._part_of = {}
        for body_index in plant.GetBodyIndices(model):
            body = plant.get_body(body_index)
            for gid in plant.GetCollisionGeometriesForBody(body):
                name = inspector.GetName(gid).split("::")[-1]
                part = name.rsplit("_", 1)[0]  # LF_thigh_capsule -> LF_thigh, body_box -> body
                self._part_of[gid.get_value()] = part
        self.parts = sorted(set(self._part_of.values()))
        self._index = {p: i for i, p in enumerate(self.parts)}
        self._body = plant.GetBodyByName("body", model)

        def monitor(root_context):
            t = root_context.get_time()
            if t + 1e-9 >= self._next:
                self._next = t + SAMPLE_PERIOD
                self._sample(root_context)
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)

    def _sample(self, root_context):
        walk = self.walk
        plant = walk.plant
        pc = plant.GetMyContextFromRoot(root_context)
        X_WB = plant.EvalBodyPoseInWorld(pc, self._body)
        f = np.zeros(len(self.parts))
        results = plant.get_contact_results_output_port().Eval(pc)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            for gid in (pair.id_A.get_value(), pair.id_B.get_value()):
                if gid in self._part_of:
                    k = self._index[self._part_of[gid]]
                    f[k] = max(f[k], float(np.linalg.norm(info.contact_force())))
        tau = plant.get_net_actuation_output_port(walk.model).Eval(pc)
        ms = walk.monitor.get_monitor_state(walk.monitor.GetMyContextFromRoot(root_context))
        self.t.append(root_context.get_time())
        self.p_WB.append(X_WB.translation().copy())
        self.rpy.append(RollPitchYaw(X_WB.rotation()).vector())
        self.forces.append(f)
        self.tau.append(np.asarray(tau, float).copy())
        self.falls.append(ms.falls)

    def arrays(self):
        return (np.array(self.t), np.array(self.p_WB), np.array(self.rpy),
                np.array(self.forces), np.array(self.tau), np.array(self.falls))


def fall_times(t: np.ndarray, falls: np.ndarray) -> list[float]:
    """The sample times at which the monitor's fall count rose."""
    return [float(t[i]) for i in np.flatnonzero(np.diff(falls) > 0) + 1]


def describe_fall(trace: Trace, t_fall: float, window: float, outcome, height_map, terrain):
    t, p_WB, rpy, forces, tau, _ = trace.arrays()
    w = (t >= t_fall - window) & (t <= t_fall)
    lines = [f"fall at t = {t_fall:.2f} s: body at x = {p_WB[w][-1, 0]:.3f} m, "
             f"z = {p_WB[w][-1, 2]:.3f} m, roll {np.degrees(rpy[w][-1, 0]):.0f} deg, "
             f"pitch {np.degrees(rpy[w][-1, 1]):.0f} deg"]
    touched = []
    for k, part in enumerate(trace.parts):
        fk = forces[w][:, k]
        if part.endswith("_foot") or not (fk > 1.0).any():
            continue
        first = t[w][np.argmax(fk > 1.0)]
        touched.append(f"{part} {fk.max():.0f} N (from t = {first:.2f} s)")
    feet = [f"{p} {forces[w][:, k].max():.0f} N" for k, p in enumerate(trace.parts)
            if p.endswith("_foot")]
    lines.append("  struck the terrain: " + (", ".join(touched) or "no part but the feet"))
    lines.append("  peak foot forces: " + ", ".join(feet))
    at_limit = np.abs(tau[w]) >= 0.99 * trace.limit_nm
    peak = np.abs(tau[w]).max(axis=0)
    worst = np.argsort(-peak)[:4]
    lines.append("  joints: " + ", ".join(
        f"{JOINT_NAMES[j]} {peak[j]:.2f} N m "
        f"({100 * at_limit[:, j].mean():.0f} % at {trace.limit_nm:g} N m)"
        for j in worst))
    steps = [d for d in outcome.decisions if d.t_start <= t_fall]
    # The step in flight when the monitor counted the fall, and the one before it: a fall
    # that a swing sets off may be counted only in the next step.
    for d, name in zip(steps[::-1][:2], ("step", "step before"), strict=False):
        lines.append(step_line(d, name, t_fall, outcome, height_map, terrain))
    return lines


def step_line(d, name: str, t_fall: float, outcome, height_map, terrain) -> str:
    """One decision ``d`` of the walk as a line of the fall's description: its swing leg,
    its foothold with the perceived and true height there, and the highest true and
    perceived terrain along the straight line from lift-off to foothold."""
    p = d.p_WF[d.chosen]
    believed = float(height_map.height_at(p[None, :2])[0])
    true = float(terrain.height_at(p[None, :2])[0])
    state_in = "in flight" if t_fall <= d.t_end else "ended"
    # Where the foot lifted off: where its previous step of this leg landed.
    before = [ln for ln in outcome.landings if ln.leg == d.leg
              and not np.allclose(ln.p_WF_target, p)]
    start = before[-1].p_WF_landed if before else None
    line = (f"  {name} {state_in} ({d.t_start:.2f}-{d.t_end:.2f} s): {LEGS[d.leg]} to "
            f"({p[0]:.3f}, {p[1]:.3f}), perceived height {believed * 100:.1f} cm, true "
            f"{true * 100:.1f} cm")
    if start is not None:
        s = np.linspace(0, 1, 50)[:, None]
        path = (1 - s) * start[:2] + s * p[:2]
        line += (f"; highest along its path: true {terrain.height_at(path).max() * 100:.1f}"
                 f" cm, perceived {height_map.height_at(path).max() * 100:.1f} cm")
    return line


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--terrain", default=None, help="built-in terrain or terrain file")
    p.add_argument("--kind", default="mesa", help="a ladder kind (without --terrain)")
    p.add_argument("--height", type=positive_float, default=0.06)
    p.add_argument("--terrain-seed", type=nonneg_int, default=1000)
    p.add_argument("--policy", default="expert")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--falls", type=positive_int, default=3)
    p.add_argument("--window", type=positive_float, default=0.6)
    p.add_argument("--max-sim-time", type=positive_float, default=None)
    p.add_argument("--config", default=None, help="a SimConfig YAML file")
    args = p.parse_args()
    from footdrake.io import config_option
    from footdrake.sim.config import SimConfig

    sim = config_option(SimConfig, args.config)
    with ExitStack() as stack:
        terrain_arg = args.terrain
        if terrain_arg is None:
            from footdrake.experiment.ladder import cell_terrain_file

            terrain_arg = stack.enter_context(
                cell_terrain_file(args.kind, args.height, args.terrain_seed))
        config = WalkConfig(terrain=terrain_arg, policy=args.policy, seed=args.seed,
                            max_sim_time=args.max_sim_time, keep_decisions=True, sim=sim)
        trace = Trace()
        outcome = simulate_walk(config, on_start=trace.attach)
        from footdrake.terrain.builtin import resolve_terrain

        terrain = resolve_terrain(terrain_arg)
    height_map = config.sim.perception.perceive(terrain, config.seed)
    r = outcome.record
    print(f"{r['terrain']} / {r['policy']} / seed {r['seed']}: reached goal {r['reached_goal']}, "
          f"{r['falls']} falls ({outcome.stuck_replacements} stuck re-placements), "
          f"{r['collisions']} collisions, {r['distance_m']:.2f} m in {r['sim_time_s']:.0f} s")
    t, *_, falls = trace.arrays()
    for t_fall in fall_times(t, falls)[:args.falls]:
        print("\n".join(describe_fall(trace, t_fall, args.window, outcome, height_map,
                                      terrain)))


if __name__ == "__main__":
    run_script(main)
