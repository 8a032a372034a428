"""``footdrake bench``: the speed figures that say where time goes.

Every figure is a median over repeats, with its spread (min, max), measured in this one
process so that figures which are compared (the closed loop against the bare plant) see
the same machine load.  ``--quick`` runs a reduced version in seconds, for CI.
"""


import json
import os
import statistics
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from footdrake.io import atomic_write_json, check_output_file, reported_as
from footdrake.planning.candidates import CandidateConfig


@dataclass
class BenchConfig:
    """How much to measure."""

    terrain: str = "terrain1"
    walk_time: float = 20.0
    """Simulated seconds per closed-loop walk (and per bare-plant run)."""
    repeats: int = 5
    """Closed-loop and bare-plant runs, alternated; the machine is shared and noisy, so
    the figures are medians."""
    candidate_grids: tuple[int, ...] = (5, 7, 10, 15)
    """Square candidate grids for the latency-vs-candidates curve (25 ... 225)."""
    eval_runs: int = 8
    """Runs per throughput measurement; enough that starting the worker pool (each worker
    imports Drake) does not dominate the --jobs 2 figure."""
    eval_sim_time: float = 8.0
    ik_samples: int = 200
    qp_scale_up: bool = True
    """Also solve eq. 7 at 10x the demonstrations."""

    @staticmethod
    def quick() -> "BenchConfig":
        return BenchConfig(walk_time=2.0, repeats=1, candidate_grids=(5, 10), eval_runs=2,
                           eval_sim_time=1.0, ik_samples=20, qp_scale_up=False)


def _stats(values) -> dict:
    v = [float(x) for x in values]
    return {"median": statistics.median(v), "min": min(v), "max": max(v), "n": len(v)}


def _bare_plant(terrain, sim):
    """(builder, plant, model): a DiagramBuilder holding a walk's plant on ``terrain`` (its
    time step, contact model and friction from SimConfig ``sim``), finalized, with no
    other system."""
    from pydrake.systems.framework import DiagramBuilder

    from footdrake.sim.diagram import AddQuadruped, AddWalkPlant
    from footdrake.terrain.scene import AddTerrain

    pc = sim.plant
    builder = DiagramBuilder()
    plant, _ = AddWalkPlant(builder, pc)
    AddTerrain(plant, terrain, pc.friction)
    model = AddQuadruped(plant, pc)
    plant.Finalize()
    return builder, plant, model


def plant_only_rtf(terrain_name: str, duration: float, sim=None,
                   python_event_period: float | None = None) -> float:
    """Real-time factor of the bare plant: same plant, terrain and time step as a walk,
    the robot standing under its PD actuators with fixed targets (no Python systems).
    ``python_event_period`` adds a Python LeafSystem whose periodic discrete update does
    nothing (python_event_cost_us)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import ConstantVectorSource

    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import set_robot_pose, standing_pose
    from footdrake.terrain.builtin import resolve_terrain

    sim = sim or SimConfig()
    terrain = resolve_terrain(terrain_name)
    builder, plant, model = _bare_plant(terrain, sim)
    d = terrain.direction
    pose = standing_pose(terrain, np.asarray(terrain.start, float),
                         float(np.arctan2(d[1], d[0])), sim)
    hold = builder.AddSystem(ConstantVectorSource(np.concatenate([pose.q_joints, np.zeros(12)])))
    builder.Connect(hold.get_output_port(), plant.get_desired_state_input_port(model))
    if python_event_period is not None:
        builder.AddSystem(_IdleUpdate(python_event_period))
    simulator = Simulator(builder.Build())
    set_robot_pose(plant, plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                   model, pose)
    simulator.Initialize()
    t0 = time.perf_counter()
    simulator.AdvanceTo(duration)
    return duration / (time.perf_counter() - t0)


def _IdleUpdate(period: float):  # noqa: N802 (a system factory, named like one)
    """A LeafSystem with one periodic discrete update that does nothing."""
    from pydrake.systems.framework import LeafSystem

    class IdleUpdate(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareDiscreteState(1)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.UpdateNothing)

        def UpdateNothing(self, context, discrete_state):
            pass

    return IdleUpdate()


def python_event_cost_us(terrain_name: str, duration: float, rtf_without: float,
                         period: float = 0.01) -> float:
    """Wall time [us] that one Python discrete update costs when it does nothing: the
    bare plant with a Python system updating every ``period`` against ``rtf_without``
    (the bare plant's real-time factor, measured just before).  It is the dispatch that
    every Python event of the walk pays before its own work."""
    rtf_with = plant_only_rtf(terrain_name, duration, python_event_period=period)
    return (1.0 / rtf_with - 1.0 / rtf_without) * period * 1e6


def replay_rtf(terrain_name: str, duration: float, model: str | None, sim=None) -> float:
    """Real-time factor of the bare plant *walking*: a closed-loop walk of ``proposed``
    records the PD's desired state at every plant step, and the same plant, started in the
    walk's initial state, replays it from a (C++) TrajectorySource, with no Python system.
    The closed loop cannot run faster than this: the physics of a walking robot (feet
    touching down and lifting off) costs more than that of a standing one.  A run that fell
    replays its fall too, since the robot is not re-placed."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import EventStatus
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from footdrake.sim.config import SimConfig
    from footdrake.sim.walk import WalkConfig, simulate_walk
    from footdrake.terrain.builtin import resolve_terrain

    sim = sim or SimConfig()
    samples: dict[float, np.ndarray] = {}
    start = {}

    def attach(walk, simulator):
        hold, ik, plant = walk.joint_command, walk.ik, walk.plant

        def monitor(root):
            q_d = hold.get_output_port().Eval(hold.GetMyContextFromRoot(root))
            v_d = ik.joint_velocities_output.Eval(ik.GetMyContextFromRoot(root))
            samples[round(root.get_time(), 9)] = np.concatenate([q_d, v_d])
            start.setdefault("x", plant.GetPositionsAndVelocities(
                plant.GetMyContextFromRoot(root)).copy())
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)

    simulate_walk(WalkConfig(terrain=terrain_name, policy="proposed", model=model, seed=0,
                             max_sim_time=duration, sim=sim), on_start=attach)
    times = np.array(sorted(samples))
    trajectory = PiecewisePolynomial.ZeroOrderHold(
        times, np.column_stack([samples[t] for t in times]))
    builder, plant, model_instance = _bare_plant(resolve_terrain(terrain_name), sim)
    source = builder.AddSystem(TrajectorySource(trajectory))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(model_instance))
    simulator = Simulator(builder.Build())
    plant.SetPositionsAndVelocities(
        plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), start["x"])
    simulator.Initialize()
    t0 = time.perf_counter()
    simulator.AdvanceTo(float(times[-1]))
    return float(times[-1]) / (time.perf_counter() - t0)


def closed_loop(terrain_name: str, policy: str, duration: float, model: str | None):
    """One closed-loop walk; returns its WalkOutcome."""
    from footdrake.sim.walk import WalkConfig, simulate_walk

    return simulate_walk(WalkConfig(terrain=terrain_name, policy=policy, model=model, seed=0,
                                    max_sim_time=duration))


def _decision_problems(model_path):
    """The ``proposed`` policy and the bundled demonstrations' decisions: (policy, model,
    [(state, perceived map, goal)]), each map prepared as the FootholdPlanner prepares it
    (the policy's per-map layers)."""
    from footdrake.experts.io import load_demos
    from footdrake.learning.model import default_demos_path, default_model_path, load_model
    from footdrake.learning.policies import ValueFunctionPolicy

    model = load_model(model_path or default_model_path())
    policy = ValueFunctionPolicy(model, "proposed")
    demos = load_demos(default_demos_path())
    maps, problems = {}, []
    for d in demos.demonstrations:
        key = (d.terrain.name, d.height_map_seed)
        if key not in maps:
            maps[key] = demos.height_map(d)
            policy.prepare(maps[key])
        problems.append((d.state, maps[key], np.asarray(d.goal_xy, float)))
    return policy, model, problems


def _time_decision(policy, model, problem, cfg: CandidateConfig) -> float:
    """Wall time [s] of one decision: the candidates and the eq. 4 argmax."""
    from footdrake.planning.candidates import make_candidates

    state, hm, goal = problem
    t0 = time.perf_counter()
    c = make_candidates(state, hm, model.crawl, cfg)
    policy.choose(state, c, hm, goal)
    return time.perf_counter() - t0


def decision_latency_by_candidates(model_path, grids, repeats: int) -> dict:
    """Median ``proposed`` decision time [ms] on the bundled demonstrations' states (mid-walk
    states of the training terrains, each on its perceived map), for square candidate
    grids of each size and the model's own grid, one BLAS thread as in a walk.  Back to
    back, so the planner's code and data stay in the caches; inside a walk the physics
    between two decisions evicts them, and the walk's decision_latencies_s are higher
    (docs/performance.md)."""
    from footdrake.sim.walk import one_blas_thread

    policy, model, problems = _decision_problems(model_path)
    half = 0.5 * (model.candidates.grid_x - 1) * model.candidates.spacing_x
    out = {}
    # The squares, and the walk's own grid (15 x 9 by default) to compare with the walk.
    configs = sorted([CandidateConfig.square(g, half) for g in grids] + [model.candidates],
                     key=lambda c: c.count)
    with one_blas_thread():
        for cfg in configs:
            for p in problems:  # once untimed: the first call of each size builds caches
                _time_decision(policy, model, p, cfg)
            times = [_time_decision(policy, model, p, cfg)
                     for _ in range(max(repeats, 1)) for p in problems]
            out[cfg.count] = _stats(np.array(times) * 1e3)
    return out


def ik_timings(samples: int) -> tuple[dict, dict, dict]:
    """Median Drake IK solve [ms] on random reachable targets, called as FootIK calls it,
    with the default solver (NLopt) and with SNOPT; and the closed-form IK [us]."""
    from footdrake.control.ik_system import FootIKSolver
    from footdrake.robot.model import FOOT_RADIUS, legs_inverse_kinematics, p_BH

    rng = np.random.default_rng(0)
    p_WB = np.array([0.0, 0.0, 0.105])
    targets = []
    while len(targets) < samples:
        p = np.c_[p_BH[:, :2] + rng.uniform(-0.03, 0.03, (4, 2)), rng.uniform(0, 0.02, 4)]
        if legs_inverse_kinematics(p + [0, 0, FOOT_RADIUS] - p_WB, 0.05)[1].all():
            targets.append(p)
    default, snopt = FootIKSolver(), FootIKSolver(solver="snopt")
    cf = []
    for p in targets:
        default.solve(p_WB, np.zeros(3), p, always_solve=True)
        snopt.solve(p_WB, np.zeros(3), p, always_solve=True)
        t0 = time.perf_counter()
        legs_inverse_kinematics(p + [0, 0, FOOT_RADIUS] - p_WB)
        cf.append(time.perf_counter() - t0)
    return (_stats(np.array(default.solve_times) * 1e3),
            _stats(np.array(snopt.solve_times) * 1e3), _stats(np.array(cf) * 1e6))


def prepare_timings(model_path, repeats: int, terrain_name: str = "terrain1") -> dict:
    """Time [ms] of ``proposed``'s prepare on a fresh perceived map (the per-map layers
    the FootholdPlanner builds once per run)."""
    from footdrake.learning.model import default_model_path, load_model
    from footdrake.learning.policies import ValueFunctionPolicy
    from footdrake.sim.walk import one_blas_thread
    from footdrake.terrain.builtin import resolve_terrain

    model = load_model(model_path or default_model_path())
    policy = ValueFunctionPolicy(model, "proposed")
    terrain = resolve_terrain(terrain_name)
    times = []
    with one_blas_thread():
        for k in range(max(repeats, 1)):
            hm = model.perception.perceive(terrain, k)
            t0 = time.perf_counter()
            policy.prepare(hm)
            times.append(time.perf_counter() - t0)
    return _stats(np.array(times) * 1e3)


def training_timings(demos_path, repeats: int,
                     scale_up: bool = True) -> tuple[dict, dict, dict | None, dict]:
    """Training wall time, the eq. 7 QP (proposed) solve time and size at the default size
    and at 10x the demonstrations (the set repeated ten times, each copy with its own
    sub-optimal draw; the QP alone, on the templates the default training kept: a 10x
    template library would not fit the eq. 6 step in memory)."""
    from footdrake.experts.dataset import DemoSet
    from footdrake.experts.io import load_demos
    from footdrake.learning.model import default_demos_path, fit_eq7, train

    demos = load_demos(demos_path or default_demos_path())
    train_s, qp1, qp10, size = [], [], [], {}
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        m = train(demos)
        train_s.append(time.perf_counter() - t0)
        qp1.append(m.info["qp"]["proposed"]["solve_time_s"] * 1e3)
        size["default"] = {k: m.info["qp"]["proposed"][k] for k in ("variables", "constraints")}
    if not scale_up:
        return _stats(train_s), _stats(qp1), None, size
    big = DemoSet(demos.demonstrations * 10, demos.crawl, demos.candidates, demos.perception)
    for _ in range(max(repeats, 1)):
        est = fit_eq7(big, m.templates)
        qp10.append(est.solve_time_s_ * 1e3)
    size["10x"] = {"variables": est.n_variables_, "constraints": est.n_constraints_}
    return _stats(train_s), _stats(qp1), _stats(qp10), size


def eval_throughput(runs: int, sim_time: float, jobs: int) -> float:
    """Evaluation runs per minute with ``jobs`` workers (nominal policy, flat terrain)."""
    from footdrake.experiment.evaluate import evaluate

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        evaluate(terrains=["flat"], policies=["nominal"], runs=runs, jobs=jobs, out_dir=out,
                 max_sim_time=sim_time)
        return 60.0 * runs / (time.perf_counter() - t0)


def machine() -> dict:
    """What the figures were measured on: the CPU's model name (Linux's /proc/cpuinfo, else
    platform.processor()), the CPU count and the versions of Python, numpy and drake.
    Benches from different machines differ by factors of two or three (docs/performance.md),
    so a bench file says which machine it comes from."""
    import platform
    from importlib import metadata

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f
                        if line.startswith("model name")), cpu)
    except OSError:
        pass  # not Linux: platform's name stands
    return {"cpu_model": cpu, "cpu_count": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__,
            "drake": metadata.version("drake")}


def run_bench(cfg: BenchConfig, model: str | None = None, demos: str | None = None,
              log=print) -> dict:
    """Measures everything; returns DESIGN.md's bench keys plus ``details``."""
    plant, closed, replay, lat, iks, event_us = [], [], [], [], [], []
    for k in range(cfg.repeats):
        plant.append(plant_only_rtf(cfg.terrain, cfg.walk_time))
        event_us.append(python_event_cost_us(cfg.terrain, cfg.walk_time, plant[-1]))
        out = closed_loop(cfg.terrain, "proposed", cfg.walk_time, model)
        closed.append(out.record["realtime_factor"])
        replay.append(replay_rtf(cfg.terrain, cfg.walk_time, model))
        lat += out.decision_latencies_s
        iks += out.ik_solve_times_s
        log(f"  repeat {k + 1}/{cfg.repeats}: bare plant {plant[-1]:.1f}x, "
            f"closed loop {closed[-1]:.1f}x, walking replay {replay[-1]:.1f}x real time")
    n_candidates = CandidateConfig().count
    by_n = decision_latency_by_candidates(model, cfg.candidate_grids, cfg.repeats)
    prepare_ms = prepare_timings(model, cfg.repeats)
    ik_ms, ik_snopt_ms, cf_us = ik_timings(cfg.ik_samples)
    train_s, qp1, qp10, qp_size = training_timings(demos, cfg.repeats, cfg.qp_scale_up)
    jobs1 = [eval_throughput(cfg.eval_runs, cfg.eval_sim_time, 1) for _ in range(1)]
    jobs2 = [eval_throughput(cfg.eval_runs, cfg.eval_sim_time, 2) for _ in range(1)]
    details = {
        "config": {"terrain": cfg.terrain, "walk_time_s": cfg.walk_time, "repeats": cfg.repeats,
                   "cpu_count": os.cpu_count()},
        "machine": machine(),
        "realtime_factor": _stats(closed),
        "plant_only_realtime_factor": _stats(plant),
        "closed_over_plant": _stats(np.array(closed) / np.array(plant)),
        "replay_realtime_factor": _stats(replay),
        "replay_over_plant": _stats(np.array(replay) / np.array(plant)),
        "python_event_us": _stats(event_us),
        "decision_latency_ms": _stats(np.array(lat) * 1e3),
        "decision_latency_ms_by_candidates": {str(k): v for k, v in by_n.items()},
        "prepare_ms": prepare_ms,
        "ik_solve_ms": ik_ms,
        "ik_solve_ms_snopt": ik_snopt_ms,
        "ik_solve_ms_in_walk": _stats(np.array(iks) * 1e3),
        "closed_form_ik_us": cf_us,
        "qp_solve_ms": qp1,
        "qp_solve_ms_10x": qp10,
        "qp_size": qp_size,
        "train_s": train_s,
        "eval_runs_per_min": _stats(jobs1),
        "eval_runs_per_min_jobs2": _stats(jobs2),
    }
    return {
        "realtime_factor": details["realtime_factor"]["median"],
        "plant_only_realtime_factor": details["plant_only_realtime_factor"]["median"],
        "decision_latency_ms": details["decision_latency_ms"]["median"],
        "n_candidates": n_candidates,
        "ik_solve_ms": ik_ms["median"],
        "qp_solve_ms": qp1["median"],
        "train_s": train_s["median"],
        "eval_runs_per_min": details["eval_runs_per_min"]["median"],
        "eval_runs_per_min_jobs2": details["eval_runs_per_min_jobs2"]["median"],
        "details": details,
    }


def format_table(result: dict) -> str:
    """The bench result as a readable table."""
    d = result["details"]

    def row(label, s, unit):
        return f"{label:44s} {s['median']:10.3f} {unit:8s} [{s['min']:.3f} .. {s['max']:.3f}]"

    m = d.get("machine")
    lines = [f"measured on {m['cpu_model']} ({m['cpu_count']} CPUs), Python {m['python']}, "
             f"numpy {m['numpy']}, drake {m['drake']}"] if m else []
    lines += [f"{'figure':44s} {'median':>10s} {'unit':8s} [min .. max]",
             row("closed-loop real-time factor", d["realtime_factor"], "x"),
             row("bare plant real-time factor (standing)", d["plant_only_realtime_factor"], "x"),
             row("closed loop / bare plant", d["closed_over_plant"], ""),
             row("walking replay / bare plant (physics floor)", d["replay_over_plant"], ""),
             row("one Python update doing nothing (dispatch)", d["python_event_us"], "us"),
             row(f"decision latency, proposed, {result['n_candidates']} candidates",
                 d["decision_latency_ms"], "ms")]
    for n, s in d["decision_latency_ms_by_candidates"].items():
        lines.append(row(f"  back to back, {n} candidates", s, "ms"))
    lines.append(row("per-map layers (prepare, once per run)", d["prepare_ms"], "ms"))
    lines += [row("Drake IK solve (NLopt, the default)", d["ik_solve_ms"], "ms"),
              row("Drake IK solve (SNOPT)", d["ik_solve_ms_snopt"], "ms"),
              row("IK per knot inside the walk (check, solve)", d["ik_solve_ms_in_walk"], "ms"),
              row("closed-form leg IK (reference)", d["closed_form_ik_us"], "us"),
              row(f"eq. 7 QP, {d['qp_size']['default']['variables']} vars x "
                  f"{d['qp_size']['default']['constraints']} constraints", d["qp_solve_ms"], "ms"),
              ]
    if d["qp_solve_ms_10x"] is not None:
        lines.append(row(f"eq. 7 QP, 10x demonstrations ({d['qp_size']['10x']['constraints']} "
                         "constraints)", d["qp_solve_ms_10x"], "ms"))
    lines += [row("training (demonstrations -> model)", d["train_s"], "s"),
              row("evaluation throughput, --jobs 1", d["eval_runs_per_min"], "runs/min"),
              row("evaluation throughput, --jobs 2", d["eval_runs_per_min_jobs2"], "runs/min")]
    return "\n".join(lines)


def run_bench_command(args) -> int:
    """Runs ``footdrake bench [--json FILE] [--quick]``."""
    check_output_file("--json", args.json)
    cfg = BenchConfig.quick() if args.quick else BenchConfig()
    result = run_bench(cfg)
    print(format_table(result))
    if args.json:
        with reported_as("--json", args.json):
            atomic_write_json(args.json, result)
    else:
        print(json.dumps({k: v for k, v in result.items() if k != "details"}, indent=2))
    return 0
