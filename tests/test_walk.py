"""The closed-loop walking diagram stepped by the Simulator, and ``footdrake walk``."""

import json

import numpy as np
import pytest

from footdrake.sim.record import RECORD_KEYS
from footdrake.sim.walk import WalkConfig, run_walk, simulate_walk


@pytest.mark.parametrize("field, value", [("max_sim_time", -1.0), ("max_sim_time", 0.0),
                                          ("max_sim_time", float("nan")), ("seed", -1)])
def test_walk_config_refuses_a_run_that_cannot_run(field, value):
    from footdrake.errors import ConfigRangeError

    with pytest.raises(ConfigRangeError, match=field):
        WalkConfig(**{field: value})
    assert WalkConfig(max_sim_time=1e-3, seed=0).max_sim_time == 1e-3, \
        "any positive time and seed 0 are fine"


def test_robot_stands_three_seconds_without_sagging(stand):
    from footdrake.sim.config import SimConfig

    walk, ctx, pose = stand(SimConfig(), 3.0)  # the planner keeps standing: no step in 3 s
    p = walk.plant.EvalBodyPoseInWorld(ctx, walk.plant.GetBodyByName("body")).translation()
    assert pose.p_WB[2] - p[2] < 0.004, f"body sagged {1e3 * (pose.p_WB[2] - p[2]):.1f} mm"
    assert np.linalg.norm(p[:2] - pose.p_WB[:2]) < 0.003, "standing robot drifted"


def test_short_walk_on_flat_makes_progress_without_falling():
    out = simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=0, max_sim_time=5.0))
    r = out.record
    assert set(r) == set(RECORD_KEYS), "record keys must be DESIGN.md's walk --json keys"
    assert r["falls"] == 0 and r["collisions"] == 0, f"flat walk should be clean: {r}"
    assert r["distance_m"] > 0.2, f"5 s of crawl should cover > 20 cm, got {r['distance_m']}"
    assert r["footholds"] >= 8 and r["failed_actions"] == 0
    assert out.ik_failures == 0
    assert len(out.landings) == r["footholds"], "every closed step must be logged once"
    worst = max(np.linalg.norm(x.p_WF_landed - x.p_WF_target) for x in out.landings)
    assert worst < 0.01, f"on flat ground every foot should land within 1 cm, worst {worst:.3f} m"
    assert r["sim_time_s"] == pytest.approx(5.0)


def test_walks_are_reproducible_for_a_seed():
    a = run_walk(WalkConfig(terrain="flat", policy="nominal", seed=3, max_sim_time=2.0))
    b = run_walk(WalkConfig(terrain="flat", policy="nominal", seed=3, max_sim_time=2.0))
    c = run_walk(WalkConfig(terrain="flat", policy="nominal", seed=4, max_sim_time=2.0))
    drop = ("wall_time_s", "realtime_factor")
    assert {k: a[k] for k in a if k not in drop} == {k: b[k] for k in b if k not in drop}
    assert a["distance_m"] != c["distance_m"], "another seed perturbs the start pose"


def test_walk_cli_writes_json_and_self_contained_html(run_cli, tmp_path):
    j, h = tmp_path / "walk.json", tmp_path / "walk.html"
    p = run_cli("walk", "--terrain", "flat", "--policy", "nominal", "--max-sim-time", "1.5",
                "--json", j, "--html", h, "--no-progress")
    assert p.returncode == 0, p.stderr
    assert p.stderr == "", f"a clean walk must print nothing on stderr: {p.stderr!r}"
    r = json.loads(j.read_text())
    assert set(r) == set(RECORD_KEYS)
    html = h.read_text()
    assert len(html) > 1_000_000, "a recording embeds meshcat's viewer: expect > 1 MB"
    assert "<script src=\"http" not in html, "the HTML must not load scripts from the network"
    assert "animation" in html.lower() or "recording" in html.lower()


def test_walk_cli_rejects_a_malformed_terrain_file(run_cli, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "footdrake-terrain/1", "name": "x", "start": [0, 0],
                               "goal": [1, 0], "boxes": [{"center": [0, 0, 0],
                                                          "size": [1, -1, 1]}]}))
    out = tmp_path / "out.json"
    p = run_cli("walk", "--terrain", bad, "--policy", "nominal", "--json", out)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("footdrake: error:"), p.stderr
    assert str(bad) in lines[0] and "boxes[0].size" in lines[0]
    assert "Traceback" not in p.stderr and not out.exists()


def test_walk_cli_config_sets_the_sim_config(run_cli, tmp_path):
    # A shorter stride covers less ground in the same simulated time; a bad config file is
    # one line naming the file and the field, before any work.
    args = ("walk", "--terrain", "flat", "--policy", "nominal", "--max-sim-time", "4",
            "--no-progress")
    base = run_cli(*args)
    cfg = tmp_path / "short.yaml"
    cfg.write_text("crawl: {stride: 0.06}\n")
    short = run_cli(*args, "--config", cfg)
    assert base.returncode == 0 and short.returncode == 0, base.stderr + short.stderr
    d0, d1 = (json.loads(p.stdout)["distance_m"] for p in (base, short))
    assert d1 < 0.75 * d0, f"half the stride should walk well under the default's {d0} m: {d1}"
    cfg.write_text("crawl: {stride: -0.06}\n")
    out = tmp_path / "walk.json"
    bad = run_cli(*args, "--config", cfg, "--json", out)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert f"{cfg}: crawl.stride: must be in (0, 0.5]" in bad.stderr and not out.exists()


def test_walk_cli_rejects_bad_options(run_cli):
    p = run_cli("walk", "--policy", "nope")
    assert p.returncode == 2 and p.stderr.count("\n") == 1
    p = run_cli("walk", "--max-sim-time", "-3")
    assert p.returncode == 2 and "--max-sim-time" in p.stderr


def test_a_walk_runs_blas_on_one_thread(monkeypatch):
    # The planner's products must not wake OpenBLAS's worker threads (they spin on the
    # second core): inside a walk every BLAS library is limited to one thread.
    from threadpoolctl import threadpool_info

    import footdrake.sim.walk as walk_module
    from footdrake.planning.policy import NominalPolicy

    seen = []

    class Recording(NominalPolicy):
        def choose(self, *args):
            seen.extend(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")
            return super().choose(*args)

    monkeypatch.setattr(walk_module, "make_policy", lambda *a, **k: Recording())
    simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=0, max_sim_time=1.5))
    assert seen and max(seen) == 1, f"BLAS threads during the walk's decisions: {seen}"


def test_a_stuck_robot_is_re_placed_counted_as_a_fall_and_named(run_cli, tmp_path,
                                                                cliff_terrain):
    # The cliff (conftest): the robot gets stuck and is re-placed where it stands
    # (DESIGN.md section 5; docs/limitations.md).
    out = tmp_path / "walk.json"
    p = run_cli("walk", "--terrain", cliff_terrain, "--policy", "nominal", "--max-sim-time", "4",
                "--json", out, "--no-progress")
    assert p.returncode == 0, p.stderr
    falls = json.loads(out.read_text())["falls"]
    notes = [ln for ln in p.stderr.splitlines() if ln.startswith("footdrake: note: ")]
    assert len(notes) == 1, f"expected one note naming the stuck re-placements: {p.stderr!r}"
    stuck, total = (int(w) for w in notes[0].split()[2:6:3])  # "K of the F falls ..."
    assert total == falls and 1 <= stuck <= falls, \
        f"the note ({notes[0]}) does not match the record's {falls} falls"
    assert ("nor with the body 2 cm lower, nor turned by up to 0.16 rad, nor at the stance's "
            "own heading)") in notes[0], \
        f"the note does not say that the default retries were tried: {notes[0]}"


def test_the_stuck_note_names_the_retries_tried_or_how_to_turn_them_on():
    from footdrake.sim.commands import stuck_note
    from footdrake.sim.config import SimConfig

    both = stuck_note(1, 2, SimConfig(recovery_body_drop=0.015, recovery_turn=0.08,
                                      recovery_other_legs=True))
    assert ("nor with the body 1.5 cm lower, nor turned by up to 0.08 rad, nor at the "
            "stance's own heading, nor for any other leg") in both, both
    assert "--config" not in both, f"with every retry on there is nothing to turn on: {both}"
    off = stuck_note(1, 2, SimConfig(recovery_body_drop=0.0, recovery_turn=0.0,
                                     recovery_stance_heading=False))
    assert ("recovery_body_drop, recovery_turn and recovery_stance_heading in a --config file "
            "would try more") in off, \
        f"with the retries off, the note should say how to turn them on: {off}"
    assert "lower" not in off and "turned" not in off and "other leg" not in off, off
    assert "heading" not in off.split(";")[0], off
    one = stuck_note(1, 2, SimConfig(recovery_turn=0.0))
    assert "; recovery_turn in a --config file" in one, one
    default = stuck_note(1, 2, SimConfig())
    assert "other leg" not in default and "--config" not in default, \
        f"with the defaults, the note names the default retries only: {default}"


def _wall(face_x: float = 0.3):
    """A 20 cm wall across the path, its face at ``face_x``: too high to step over."""
    from footdrake.terrain.terrain import Box, Terrain

    return Terrain("wall", (0.0, 0.0), (1.2, 0.0), (Box((face_x + 0.05, 0.0, 0.1),
                                                          (0.1, 2.0, 0.2)),))


def test_a_robot_is_re_placed_clear_of_an_obstacle_it_walked_into():
    from footdrake.robot.model import BODY_SIZE
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import (
        REPLACE_CLEARANCE,
        body_clear_of_terrain,
        replacement_pose,
        standing_pose,
    )

    sim, wall = SimConfig(), _wall(0.3)
    free = standing_pose(wall, np.array([-0.2, 0.0]), 0.0, sim)
    assert body_clear_of_terrain(wall, free), "a body 35 cm from the wall must be clear"
    np.testing.assert_array_equal(replacement_pose(wall, np.array([-0.2, 0.0]), 0.0, sim).p_WB,
                                  free.p_WB, err_msg="a clear spot must not be moved")
    # Body centre 14 cm from the face: its front (15 cm ahead) stands in the wall.
    into = np.array([0.16, 0.0])
    assert not body_clear_of_terrain(wall, standing_pose(wall, into, 0.0, sim))
    pose = replacement_pose(wall, into, 0.0, sim)
    front = pose.p_WB[0] + 0.5 * BODY_SIZE[0]
    assert body_clear_of_terrain(wall, pose) and front <= 0.3 - REPLACE_CLEARANCE + 1e-9, \
        f"the re-placed body's front is at x = {front:.3f}, the wall's face at 0.3"
    assert front > 0.3 - REPLACE_CLEARANCE - 0.011, \
        f"moved back farther than needed (front at x = {front:.3f})"
    assert pose.p_WB[1] == pytest.approx(0.0, abs=1e-9), "moved back along the heading only"


def test_a_robot_at_a_wall_counts_each_bump_once_not_every_check(tmp_path):
    # Re-placed where it stood, the body would touch the wall at once and count a fall
    # every 0.1 s check (about 40 in these 8 s); re-placed clear of it, a fall is a new
    # walk into the wall.
    path = tmp_path / "wall.json"
    wall = _wall(0.3)
    path.write_text(json.dumps({
        "format": "footdrake-terrain/1", "name": "wall", "start": [0, 0], "goal": [1.2, 0],
        "boxes": [{"center": list(b.center), "size": list(b.size)} for b in wall.boxes]}))
    out = simulate_walk(WalkConfig(terrain=str(path), policy="nominal", seed=0,
                                   max_sim_time=8.0))
    assert 1 <= out.record["falls"] <= 12, \
        f"{out.record['falls']} falls in 8 s at the wall: re-placed into it again and again?"


@pytest.mark.integration
def test_a_walk_into_a_30_cm_wall_across_the_width_gives_up(tmp_path):
    from footdrake.sim.config import SimConfig

    path = tmp_path / "wall30.json"
    path.write_text(json.dumps({
        "format": "footdrake-terrain/1", "name": "wall30", "start": [0, 0], "goal": [1.5, 0],
        "boxes": [{"center": [0.40, 0.0, 0.15], "size": [0.1, 3.0, 0.3]}]}))
    out = simulate_walk(WalkConfig(terrain=str(path), policy="nominal", seed=0,
                                   max_sim_time=60.0))
    k = SimConfig().give_up.replacements
    r = out.record
    assert r["gave_up"] and not r["reached_goal"], r
    assert k <= r["falls"] <= k + 1, f"{r['falls']} falls: it gives up at the {k}th re-placement"
    assert r["sim_time_s"] < 40, f"it walked {r['sim_time_s']} s into the wall"


def test_each_step_starts_from_the_body_pose_the_plant_measures():
    from dataclasses import replace

    from pydrake.math import RollPitchYaw
    from pydrake.systems.analysis import Simulator

    from footdrake.planning.policy import NominalPolicy
    from footdrake.planning.step_planner import angle_difference
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import MakeWalkDiagram, set_walk_pose, standing_pose
    from footdrake.terrain.builtin import get_builtin

    terrain = get_builtin("flat")

    def step_starts(cfg, t_stop=3.0):
        """(measured p_WB, rpy_WB, the next plan) at each planner tick after the first step."""
        pose = standing_pose(terrain, np.zeros(2), 0.1, cfg)
        walk = MakeWalkDiagram(cfg, terrain, NominalPolicy(),
                               cfg.perception.perceive(terrain, 0), np.array(terrain.goal), pose)
        sim = Simulator(walk.diagram)
        set_walk_pose(walk, sim.get_mutable_context(), pose)
        ctx = sim.get_context()
        plant_ctx = walk.plant.GetMyContextFromRoot(ctx)
        planner_ctx = walk.planner.GetMyContextFromRoot(ctx)
        body, out = walk.plant.GetBodyByName("body"), []
        while (t := walk.planner.get_planner_state(planner_ctx).plan.t_end) < t_stop:
            before = walk.planner.get_planner_state(planner_ctx).plan
            sim.AdvanceTo(t)  # the tick's update reads this state, at the next advance
            X_WB = walk.plant.EvalBodyPoseInWorld(plant_ctx, body)
            measured = X_WB.translation(), RollPitchYaw(X_WB.rotation()).vector()
            sim.AdvanceTo(t + 1e-4)
            if before.swing_leg >= 0:
                out.append((*measured, before, walk.planner.get_planner_state(planner_ctx).plan))
        return out

    cfg = SimConfig()
    assert cfg.body_start == "measured", "the measured start is meant to be the default"
    starts = step_starts(cfg)
    assert len(starts) >= 4, f"3 s of crawl should close at least 4 steps, got {len(starts)}"
    for p_WB, rpy_WB, _, plan in starts:
        np.testing.assert_allclose(plan.p_WB_start, p_WB, atol=1e-12, err_msg=(
            "a step must start from the body position the plant reports at its tick"))
        np.testing.assert_allclose(plan.rpy_start, rpy_WB, atol=1e-12, err_msg=(
            "a step must start from the body attitude the plant reports at its tick"))
        turn = abs(angle_difference(plan.rpy_step[2], rpy_WB[2]))
        assert turn <= 0.08 + 1e-9, f"the heading must turn from the measured yaw, by {turn}"
    # With body_start: planned, each step starts where the previous one planned the body.
    for _, _, before, plan in step_starts(replace(cfg, body_start="planned")):
        np.testing.assert_array_equal(plan.p_WB_start, before.p_WB_step)
        np.testing.assert_array_equal(plan.rpy_start, before.rpy_step)


# --- giving up (SimConfig.give_up) ------------------------------------------------------------

def test_gives_up_after_k_replacements_within_t_seconds_without_progress():
    from footdrake.sim.config import GiveUpConfig, gives_up

    cfg = GiveUpConfig(replacements=3, within=20.0, progress=0.05)
    assert not gives_up([(1.0, 0.3), (5.0, 0.31)], cfg), "two re-placements are not three"
    assert gives_up([(1.0, 0.3), (5.0, 0.31), (9.0, 0.33)], cfg)
    assert not gives_up([(1.0, 0.3), (5.0, 0.31), (22.0, 0.31)], cfg), "spread over 21 s"
    assert not gives_up([(1.0, 0.3), (5.0, 0.36), (9.0, 0.40)], cfg), "10 cm of progress"
    assert gives_up([(1.0, 0.3), (5.0, 0.2), (9.0, 0.1)], cfg), "going backwards is none"
    # Only the last three count: a walk that progressed between old falls still gives up.
    assert gives_up([(0.0, 0.0), (2.0, 0.5), (3.0, 0.5), (4.0, 0.51)], cfg)
    assert not gives_up([(1.0, 0.3)] * 10, GiveUpConfig(replacements=0)), "0 never gives up"


@pytest.mark.integration
def test_a_walk_stuck_at_a_cliff_gives_up_and_says_so(run_cli, tmp_path, cliff_terrain):
    out = tmp_path / "walk.json"
    p = run_cli("walk", "--terrain", cliff_terrain, "--policy", "nominal", "--max-sim-time",
                "30", "--json", out, "--no-progress")
    assert p.returncode == 0, p.stderr
    record = json.loads(out.read_text())
    assert record["gave_up"] and not record["reached_goal"] and not record["success"], record
    assert 3 <= record["falls"] <= 5, f"three re-placements on the spot end it: {record}"
    assert record["sim_time_s"] < 15, "it ended long before max_sim_time"
    assert "gave up at" in p.stderr, p.stderr
    # Turned off, the same walk goes on to its time limit.
    cfg = tmp_path / "never.yaml"
    cfg.write_text("give_up: {replacements: 0}\n")
    p = run_cli("walk", "--terrain", cliff_terrain, "--policy", "nominal", "--max-sim-time",
                "12", "--json", out, "--config", cfg, "--no-progress")
    record = json.loads(out.read_text())
    assert p.returncode == 0 and not record["gave_up"] and record["sim_time_s"] >= 11.9, record


def test_a_walk_settles_before_each_step_onto_and_off_a_box(tmp_path):
    # crawl.settle_height = 2 cm on a 4 cm box: every step whose foothold is on another
    # level than its start lasts two periods (0.88 s), the others one, and the walk up and
    # off the box does not fall.
    from dataclasses import replace

    from footdrake.sim.config import SimConfig
    from footdrake.terrain.io import save_terrain
    from footdrake.terrain.terrain import Box, Terrain

    terrain = Terrain("box4", (0.0, 0.0), (1.2, 0.0), (Box((0.45, 0.0, 0.02),
                                                           (0.3, 1.0, 0.04)),))
    path = tmp_path / "box4.json"
    save_terrain(terrain, path)
    sim = SimConfig()
    sim = replace(sim, crawl=replace(sim.crawl, settle_height=0.02))
    out = simulate_walk(WalkConfig(terrain=str(path), policy="nominal", seed=0, sim=sim,
                                   max_sim_time=14.0, keep_decisions=True))
    durations = {round(d.duration, 6) for d in out.decisions}
    assert durations == {0.44, 0.88}, f"step durations: {durations}"
    # Each closed step (a Landing) is the decision before it.
    assert len(out.landings) >= len(out.decisions) - 1 > 10
    for d, landing in zip(out.decisions, out.landings, strict=False):
        rise = landing.p_WF_target[2] - landing.p_WF_start[2]
        assert (d.duration > 0.5) == (abs(rise) > 0.02), \
            f"a step rising {rise:.3f} m lasted {d.duration} s"
    assert out.record["falls"] == 0, out.record
    assert out.record["distance_m"] > 0.5, out.record


def test_the_walks_plant_steps_are_discrete_updates_not_unrestricted_ones():
    # AddWalkPlant turns the plant's output sampling off: each sampled step would be an
    # unrestricted update, after which the Simulator calls into every Python system for
    # its witness functions.  0.3 s of standing: 150 plant steps, and no other
    # unrestricted update than the planner's (none before its first tick at settle_time).
    from pydrake.systems.analysis import Simulator

    from footdrake.planning.policy import NominalPolicy
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import MakeWalkDiagram, set_walk_pose, standing_pose
    from footdrake.terrain.builtin import get_builtin

    cfg = SimConfig()
    terrain = get_builtin("flat")
    pose = standing_pose(terrain, np.zeros(2), 0.0, cfg)
    walk = MakeWalkDiagram(cfg, terrain, NominalPolicy(), cfg.perception.perceive(terrain, 0),
                           np.array(terrain.goal), pose)
    simulator = Simulator(walk.diagram)
    set_walk_pose(walk, simulator.get_mutable_context(), pose)
    simulator.AdvanceTo(0.3)
    assert cfg.settle_time > 0.3, "the test assumes the planner does not tick in 0.3 s"
    assert simulator.get_num_unrestricted_updates() == 0, \
        "plant steps must not be unrestricted updates (sampled output ports)"
    assert simulator.get_num_discrete_updates() >= 150, "the plant steps every 2 ms"


def test_a_finished_walk_frees_its_diagram():
    # pydrake keeps any diagram with a Python system alive for good (drake #22515, #23161);
    # simulate_walk releases it (sim/diagram.release_walk_diagram).  If a pydrake release
    # changes the bookkeeping this relies on, the plant stays alive and this fails.
    import gc
    import weakref

    kept = {}

    def keep(walk, simulator):
        kept["plant"] = weakref.ref(walk.plant)
        kept["diagram"] = weakref.ref(walk.diagram)

    out = simulate_walk(WalkConfig(terrain="flat", policy="nominal", seed=0, max_sim_time=0.5),
                        on_start=keep)
    gc.collect()
    assert out.record["sim_time_s"] == pytest.approx(0.5)
    assert kept["diagram"]() is None and kept["plant"]() is None, \
        "a finished walk's diagram and plant must be freed (about 5 MB a walk otherwise)"
