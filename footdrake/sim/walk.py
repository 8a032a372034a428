"""One walk: build the diagram, simulate until the goal or the time limit, report metrics.

The run loop advances the Simulator in short chunks; between chunks it checks the goal
line and the ContactMonitor's fall flag.  After a fall the robot is re-placed upright in
its standing pose at its current (x, y), facing the goal, and the run continues (the
paper's protocol); the fall stays counted.  Where its body would stand in an obstacle
there, it is re-placed just behind it (diagram.replacement_pose).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.systems.analysis import Simulator
from threadpoolctl import threadpool_limits

from footdrake.errors import check_config, check_ranges
from footdrake.monitor.events import CHANNELS
from footdrake.planning.policy import PolicyChoiceError
from footdrake.planning.registry import is_plugin, make_policy, plugin_error, policy_label
from footdrake.sim.config import SimConfig, gives_up
from footdrake.sim.diagram import (
    MakeWalkDiagram,
    WalkDiagram,
    release_walk_diagram,
    replacement_pose,
    set_walk_pose,
    standing_pose,
)
from footdrake.sim.faults import biased
from footdrake.terrain.builtin import resolve_terrain
from footdrake.terrain.terrain import Terrain


@dataclass
class WalkConfig:
    """One run: plain values only, so parallel workers can receive it."""

    terrain: str = "terrain1"
    """Built-in terrain name or terrain file."""
    policy: str = "proposed"
    model: str | None = None
    """Model file; None is the bundled default model."""
    seed: int = 0
    max_sim_time: float | None = None
    """Simulated seconds before giving up; None derives it from the terrain length."""
    html: str | None = None
    """Save a Meshcat recording here as self-contained HTML."""
    progress: bool = False
    keep_decisions: bool = False
    """Keep every decision with the policy's scores of its candidates
    (WalkOutcome.decisions); a walk saved as a recording keeps them anyway, to draw them."""
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self):
        # A negative time would end the walk before it starts, a negative seed fails in
        # numpy's generator: both fail here, where the config is made.
        check_ranges(self, {"seed": (0, None)})
        if self.max_sim_time is not None:
            check_ranges(self, {"max_sim_time": (0, None, "open")})


def start_pose_from_seed(terrain: Terrain, seed: int, config: SimConfig):
    """Start (x, y) and yaw: the terrain's start, perturbed by the run's seed."""
    rng = np.random.default_rng([seed, 1])
    xy = np.asarray(terrain.start, float) + rng.uniform(-1, 1, 2) * config.start.position_jitter
    yaw0 = float(np.arctan2(terrain.direction[1], terrain.direction[0]))
    yaw = yaw0 + np.radians(rng.uniform(-1, 1) * config.start.yaw_jitter_deg)
    return xy, yaw


def default_max_sim_time(terrain: Terrain, config: SimConfig) -> float:
    """Time to walk the terrain at 2/3 of the crawl's nominal speed, plus 15 s."""
    crawl = config.crawl
    speed = crawl.stride / (4 * crawl.step_duration)
    return 15.0 + 1.5 * terrain.length / speed


def body_xy(walk: WalkDiagram, context) -> np.ndarray:
    plant_context = walk.plant.GetMyContextFromRoot(context)
    body = walk.plant.GetBodyByName("body", walk.model)
    return walk.plant.EvalBodyPoseInWorld(plant_context, body).translation()


def replace_after_fall(walk: WalkDiagram, simulator, goal_xy, stuck: bool = False) -> None:
    """Re-places the robot upright at its current (x, y), facing the goal (or just behind
    it, where its body would stand in an obstacle: diagram.replacement_pose); ``stuck``
    when the planner found no reachable foothold (then the fall is counted here)."""
    context = simulator.get_mutable_context()
    t = context.get_time()
    xy = body_xy(walk, context)[:2]
    d = np.asarray(goal_xy, float) - xy
    pose = replacement_pose(walk.terrain, xy, float(np.arctan2(d[1], d[0])), walk.config)
    set_walk_pose(walk, context, pose)
    planner_context = walk.planner.GetMyMutableContextFromRoot(context)
    old = walk.planner.get_planner_state(planner_context)
    # Stand at least settle_time, until the planner's next tick.
    new = walk.initial_planner_state(pose, t, walk.planner.next_tick_after(
        t + walk.config.settle_time) - t)
    walk.planner.set_planner_state(planner_context, replace(
        new, footholds=old.footholds, failed_actions=old.failed_actions,
        decisions=old.decisions))
    walk.monitor.reset_after_fall(walk.monitor.GetMyMutableContextFromRoot(context),
                                  count_fall=stuck)


@dataclass
class WalkOutcome:
    """A finished walk: the record (DESIGN.md ``walk --json``) and timing diagnostics."""

    record: dict
    decision_latencies_s: list
    ik_solve_times_s: list
    ik_failures: int
    collisions_by_channel: dict
    stuck_replacements: int = 0
    """Falls that were a stuck robot (no reachable foothold), not a tip-over."""
    landings: list = field(default_factory=list)
    """Every closed step's planning.step_planner.Landing: where each swing foot landed."""
    decisions: list = field(default_factory=list)
    """Every decision (planning.decision_log.Decision: candidates, scores, choice), for a
    walk saved as a recording (WalkConfig.html) or asked to keep them
    (WalkConfig.keep_decisions); empty otherwise."""
    height_map: object | None = None
    """The terrain as the planner perceived it (terrain.heightmap.HeightMap)."""


def run_walk(config: WalkConfig) -> dict:
    """Walks one terrain with one policy; returns the DESIGN.md ``walk --json`` record."""
    return simulate_walk(config).record


def simulate_walk(config: WalkConfig, on_start=None) -> WalkOutcome:
    """Walks one terrain with one policy (see run_walk), keeping diagnostics.

    ``on_start(walk, simulator)``, if given, is called once the diagram is built and the
    robot placed, before the first step: a place to attach a Simulator monitor that traces
    the walk (examples/trace_failures.py).  It must not change the walk.

    The walk runs on one core: BLAS is limited to one thread for its duration.  The
    planner's matrix products are small, and OpenBLAS's worker threads would otherwise
    spin on the second core after each one (measured: twice the CPU time for the same wall
    time), competing with a parallel evaluation's other worker.
    """
    with one_blas_thread():
        try:
            return _simulate_walk(config, on_start)
        except PolicyChoiceError as e:
            if not is_plugin(config.policy):
                raise  # a built-in policy broke the contract: an internal failure
            # A plugin's choose() returned no candidate index (or its scores() no score per
            # candidate): one line naming the plugin.
            raise plugin_error(config.policy, e.what, e.method) from None


def one_blas_thread():
    """A context in which BLAS runs on one thread, as a walk does (simulate_walk)."""
    # threadpoolctl limits the libraries loaded when it is entered; the height map's max
    # filters import scipy, which brings its own OpenBLAS, so load it first.
    import scipy.ndimage  # noqa: F401

    return threadpool_limits(limits=1, user_api="blas")


def _simulate_walk(config: WalkConfig, on_start=None) -> WalkOutcome:
    terrain = resolve_terrain(config.terrain)
    sim = config.sim
    check_config(sim)  # a SimConfig read by yaml_load_typed skipped its sections' checks
    policy = make_policy(config.policy, terrain=terrain, model_path=config.model, sim=sim)
    height_map = biased(sim.perception.perceive(terrain, config.seed), sim.faults)
    xy, yaw = start_pose_from_seed(terrain, config.seed, sim)
    pose = standing_pose(terrain, xy, yaw, sim)
    goal = np.asarray(terrain.goal, float)
    meshcat = None
    if config.html:
        from footdrake.sim.recording import new_meshcat
        meshcat = new_meshcat()
    walk = MakeWalkDiagram(sim, terrain, policy, height_map, goal, pose, meshcat)
    simulator = Simulator(walk.diagram)
    context = simulator.get_mutable_context()
    set_walk_pose(walk, context, pose)
    if walk.visualizer is not None:
        from footdrake.sim.recording import decorate_scene
        decorate_scene(meshcat, terrain)
        walk.visualizer.StartRecording(False)
    if walk.visualizer is not None or config.keep_decisions:
        walk.planner.decisions = []  # a recording draws them (draw_decisions)
    if on_start is not None:
        on_start(walk, simulator)
    max_t = config.max_sim_time or default_max_sim_time(terrain, sim)
    bar = None
    if config.progress:
        from tqdm import tqdm
        bar = tqdm(total=round(max_t, 1), unit="sim s",
                   desc=f"{terrain.name}/{policy_label(config.policy)}", leave=False,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                   "{n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    start_progress = float(terrain.progress(xy))
    reached = False
    gave_up = False
    replacements: list[tuple[float, float]] = []  # (time, progress) of each re-placement
    stuck_replacements = 0
    wall0 = time.perf_counter()
    try:
        simulator.Initialize()
        t = 0.0
        while t < max_t - 1e-9:
            t = min(t + sim.check_period, max_t)
            simulator.AdvanceTo(t)
            if bar is not None:
                bar.n = t
                bar.refresh()
            if terrain.crossed_goal_line(body_xy(walk, context)):
                reached = True
                break
            metrics = walk.monitor.metrics_output.Eval(walk.monitor.GetMyContextFromRoot(context))
            fallen = metrics[2] > 0.5
            stuck = walk.planner.get_planner_state(walk.planner.GetMyContextFromRoot(context)).stuck
            if fallen or stuck:
                stuck_replacements += int(stuck and not fallen)
                replacements.append((t, float(terrain.progress(body_xy(walk, context)))))
                if gives_up(replacements, sim.give_up):
                    gave_up = True
                    if stuck and not fallen:  # counted as the fall it is, as a re-placement
                        walk.monitor.reset_after_fall(
                            walk.monitor.GetMyMutableContextFromRoot(context), count_fall=True)
                    break
                replace_after_fall(walk, simulator, goal, stuck=stuck and not fallen)
        wall = time.perf_counter() - wall0
    finally:
        if bar is not None:
            bar.close()  # on an error or Ctrl-C too: its line is cleared before they print
    if walk.visualizer is not None:
        walk.visualizer.StopRecording()
        from footdrake.sim.recording import draw_decisions, save_html
        draw_decisions(meshcat, walk.visualizer.get_mutable_recording(), walk.planner.decisions)
        walk.visualizer.PublishRecording()
        save_html(meshcat, config.html)
    ms = walk.monitor.get_monitor_state(walk.monitor.GetMyContextFromRoot(context))
    ps = walk.planner.get_planner_state(walk.planner.GetMyContextFromRoot(context))
    sim_time = context.get_time()
    distance = float(terrain.progress(body_xy(walk, context))) - start_progress
    record = {
        "terrain": terrain.name,
        "policy": config.policy,
        "seed": int(config.seed),
        "reached_goal": bool(reached),
        "success": bool(reached and ms.falls == 0),
        "gave_up": gave_up,
        "falls": int(ms.falls),
        "collisions": int(ms.collisions),
        "footholds": int(ps.footholds),
        "failed_actions": int(ps.failed_actions),
        "distance_m": round(distance, 4),
        "sim_time_s": round(sim_time, 3),
        "wall_time_s": round(wall, 3),
        "realtime_factor": round(sim_time / wall, 3) if wall > 0 else None,
        "mean_speed_m_s": round(distance / sim_time, 4) if sim_time > 0 else 0.0,
    }
    outcome = WalkOutcome(record, list(walk.planner.latencies),
                          list(walk.ik.solver.solve_times), walk.ik.failures,
                          dict(zip(CHANNELS, ms.collisions_by_channel, strict=True)),
                          stuck_replacements, list(walk.planner.landings),
                          list(walk.planner.decisions or ()), height_map)
    del simulator, context
    release_walk_diagram(walk)
    return outcome
