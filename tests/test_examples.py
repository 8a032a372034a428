"""The examples, each with a short duration (the layer above the command line)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(script, *args, cwd):
    return subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


def test_walk_terrain_example_walks_and_saves_a_recording(tmp_path):
    p = _run("walk_terrain.py", "--max-sim-time", 2.0, "--html", "w.html", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    record = json.loads(p.stdout[:p.stdout.rindex("}") + 1])
    assert record["policy"] == "proposed" and record["terrain"] == "terrain1", \
        "the example walks a test terrain with the proposed policy by default"
    html = (tmp_path / "w.html").read_text()
    assert "<html" in html.lower() and len(html) > 10_000, "a self-contained recording"


def test_decision_latency_example_times_the_four_ways(tmp_path):
    p = _run("decision_latency.py", "--time", 2.5, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = {}
    for line in p.stdout.splitlines()[2:]:
        words = line.split()
        k = next(i for i, w in enumerate(words) if w[0].isdigit())
        rows[" ".join(words[:k])] = [float(w) for w in words[k:]]
    assert set(rows) == {"in the walk", "in the walk, repeated at once", "replayed back to back",
                         "replayed after a step of physics"}, p.stdout
    assert all(0.0 < v < 100.0 for r in rows.values() for v in r), f"implausible times: {rows}"
    for label in ("in the walk", "in the walk, repeated at once"):
        total, candidates, choice = rows[label]
        assert candidates < total and choice < total, (
            f"{label}: the parts of a decision must each take less than the whole: {rows}")


def test_decision_latency_example_replays_for_callgrind(tmp_path):
    p = _run("decision_latency.py", "--time", 2.5, "--callgrind", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    n = int(p.stdout.split()[0])
    assert n > 0 and "functools.reduce" in p.stdout, p.stdout


def test_decision_latency_example_times_the_parts(tmp_path):
    p = _run("decision_latency.py", "--time", 2.5, "--parts", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    ms = {}
    for line in p.stdout.splitlines()[1:]:
        label, value = line.split("  (")[0].rsplit(maxsplit=1)
        ms[label.strip()] = float(value)
    assert {"candidates (make_candidates)", "choice (policy.choose)", "policies.reward",
            "candidates.leg_ik"} <= set(ms), p.stdout
    assert ms["policies.reward"] < ms["choice (policy.choose)"], \
        f"the reward is part of the choice, so it must take less than the choice: {ms}"
    assert ms["candidates.leg_ik"] < ms["candidates (make_candidates)"], ms


def test_decision_latency_example_times_the_gaps(tmp_path):
    p = _run("decision_latency.py", "--time", 2.5, "--gaps", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = {}
    for line in p.stdout.splitlines()[1:]:
        label, ms, ratio = line.rsplit(maxsplit=2)
        rows[label.strip()] = (float(ms), float(ratio))
    expected = {"back to back", "after a step of physics", "after 50 ms asleep",
                "after 2 ms of a busy loop", "after 10 ms of a busy loop",
                "after 50 ms of a busy loop"}
    if len(os.sched_getaffinity(0)) >= 2:
        expected.add("physics here, decision on an idle CPU")
    assert set(rows) == expected, p.stdout
    assert rows["back to back"][1] == 1.0, f"the ratios are to back to back: {rows}"
    assert all(0.0 < ms < 100.0 for ms, _ in rows.values()), f"implausible times: {rows}"


def test_decision_latency_example_times_three_grids_in_the_walk(tmp_path):
    p = _run("decision_latency.py", "--time", 2.5, "--grids", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.splitlines()
    sizes, medians = [], []
    for line in lines[1:-1]:
        words = line.split()
        sizes.append(int(words[4]))
        medians.append(float(words[6]))
        assert int(words[7].strip("(")) > 0, f"each grid makes decisions in its walks: {line}"
    assert sizes == [15, 135, 273], f"the three grids, smallest first: {p.stdout}"
    assert all(0.0 < m < 100.0 for m in medians), f"implausible times: {p.stdout}"
    assert lines[-1].split()[:3] == ["per", "added", "candidate:"], p.stdout


def test_stuck_stances_example_refuses_a_bad_config_in_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("recovery_turn: x\n")
    p = _run("stuck_stances.py", "--config", bad, cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "recovery_turn" in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_stuck_falls_example_splits_the_falls(tmp_path, cliff_terrain):
    # At the cliff's edge every fall is a stuck re-placement; flat ground has none.
    terrain = cliff_terrain
    p = _run("stuck_falls.py", "--terrains", terrain, "flat", "--policies", "nominal",
             "--runs", 1, "--max-sim-time", 4, "--jobs", 1, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = {line.split()[0]: line.split()[1:] for line in p.stdout.splitlines()[2:4]}
    falls, stuck, tips = (int(w.strip("/")) for w in rows[str(terrain)][:5:2])
    assert falls >= 1 and stuck == falls and tips == 0, f"cliff: {p.stdout}"
    assert [int(w.strip("/")) for w in rows["flat"][:5:2]] == [0, 0, 0], p.stdout


def test_trace_failures_example_traces_each_fall(tmp_path, cliff_terrain):
    # The cliff's stuck robot is re-placed within 4 s: a fall the trace must describe,
    # with the step the planner had chosen and the joints' torques.
    p = _run("trace_failures.py", "--terrain", cliff_terrain, "--policy", "nominal",
             "--max-sim-time", "5", "--falls", "1", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "cliff / nominal / seed 0" in p.stdout and "fall at t = " in p.stdout, p.stdout
    assert "joints: " in p.stdout and "N m" in p.stdout, p.stdout
    assert p.stdout.count("fall at t = ") == 1, "--falls 1 describes one fall"
    assert "  step " in p.stdout and "  step before " in p.stdout, \
        f"the step in flight and the one before it are described: {p.stdout}"


def test_stuck_stances_example_diagnoses_the_stances(tmp_path, cliff_terrain):
    # At the cliff's edge the robot gets stuck within 4 s.
    p = _run("stuck_stances.py", "--terrains", cliff_terrain, "--policy", "nominal",
             "--seed", 0, "--max-sim-time", 4, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.splitlines()
    n = int(lines[0].split()[0])
    assert n >= 1 and sum(ln.startswith("  ") for ln in lines) == n, \
        f"one diagnosis line per stuck stance expected: {p.stdout}"
    freed = [ln for ln in lines if ": frees " in ln]
    assert len(freed) == 10 and all(
        0 <= int(ln.split(": frees ")[1].split()[0]) <= n for ln in freed), p.stdout


def test_made_up_terrains_example_writes_the_same_readable_files(tmp_path):
    from footdrake.terrain.io import load_terrain

    p = _run("made_up_terrains.py", "--out", "a", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    files = sorted((tmp_path / "a").glob("*.json"))
    assert len(files) == 14, f"expected the 14 terrain files, got {[f.name for f in files]}"
    terrains = {f.stem: load_terrain(f) for f in files}
    assert {t.name for t in terrains.values()} == set(terrains), "file stems must be the names"
    assert len(terrains["grid"].boxes) > 30 and len(terrains["wall"].boxes) == 1
    assert _run("made_up_terrains.py", "--out", "b", cwd=tmp_path).returncode == 0
    assert all(f.read_bytes() == (tmp_path / "b" / f.name).read_bytes() for f in files), \
        "the same seed must write the same files"
    low = _run("made_up_terrains.py", "--out", "low", "--max-height", 0.04, cwd=tmp_path)
    assert low.returncode == 0, low.stderr[-2000:]
    for name, t in terrains.items():
        t_low = load_terrain(tmp_path / "low" / f"{name}.json")
        if name.startswith("rand"):
            assert max(b.size[2] for b in t_low.boxes) <= 0.04 < max(b.size[2] for b in t.boxes)
            assert [b.size[:2] for b in t_low.boxes] == [b.size[:2] for b in t.boxes], \
                "--max-height must change the random boxes' heights only"
        else:
            assert t_low.boxes == t.boxes, f"{name}: --max-height must leave it alone"
    bad = _run("made_up_terrains.py", "--out", "c", "--max-height", 0, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert "--max-height" in bad.stderr and not (tmp_path / "c").exists(), bad.stderr
    (tmp_path / "plain").write_text("x")
    bad = _run("made_up_terrains.py", "--out", "plain", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "plain" in bad.stderr, \
        bad.stderr


def test_missed_footholds_example_counts_every_step(tmp_path):
    p = _run("missed_footholds.py", "--terrains", "flat", "--max-sim-time", 4, "--jobs", 1,
             cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    first = p.stdout.splitlines()[0].split()
    steps, missed = int(first[0]), int(first[first.index("walks,") + 1])
    assert steps >= 4 and missed == 0, f"flat ground: every step should land: {p.stdout}"
    assert f"on one level 0 of {steps}" in p.stdout, p.stdout
    assert f"swing apex out of reach: 0 of {steps} steps" in p.stdout, \
        f"flat ground: every swing apex is within reach: {p.stdout}"
    assert f"predicted leg strikes (knee or shank below the perceived map): 0 of {steps}" \
        in p.stdout, f"flat ground: no leg strikes the map: {p.stdout}"
    assert "cleared by a higher apex: +1 cm 0, +2 cm 0, +3 cm 0" in p.stdout, p.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("ik_fallback: freeze\n")
    p = _run("missed_footholds.py", "--config", bad, cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "ik_fallback" in p.stderr and "Traceback" not in p.stderr, p.stderr


SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py")
                 if "def main" in p.read_text())
"""The examples that are scripts (the others are policy plugins, with no command line)."""


def test_climb_feasibility_example_finds_the_4cm_climb_and_not_the_8cm_one(tmp_path):
    # The body-pose program behind a riser: at 4 cm some placements of the second hind
    # foot give a pose from which it lifts clear (the robot climbs 4 cm steps); at 8 cm none
    # does (docs/limitations.md).
    # The grid search (--search) agrees.
    p = _run("climb_feasibility.py", "--heights", 0.04, 0.08, "--search", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [line.split() for line in p.stdout.splitlines()[1:]]
    lifts = {h: sum(int(r[-2]) for r in rows if r[0] == h) for h in ("4", "8")}
    grid = {h: sum(int(r[-1]) for r in rows if r[0] == h) for h in ("4", "8")}
    assert len(rows) == 16 and lifts["4"] > 0 and lifts["8"] == 0, p.stdout
    assert grid["4"] > 0 and grid["8"] == 0, p.stdout


def test_fall_causes_example_counts_the_steps_and_the_falls(tmp_path):
    # One walk of nominal over 2 cm stairs: no fall, and every swing can rise over what it
    # crosses.
    p = _run("fall_causes.py", "--kinds", "stairs", "--height", 0.02, "--runs", 1,
             "--policies", "nominal", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.splitlines()
    walks, steps, falls = (int(lines[0].split()[i]) for i in (0, 2, 4))
    assert walks == 1 and steps >= 20 and falls == 0, p.stdout
    assert lines[1].startswith(f"all steps: {steps}; crossing an obstacle"), p.stdout
    assert "the foot unable to rise over it 0 (0 %)" in lines[1], p.stdout
    assert lines[2].startswith("the step in flight at a fall: 0;"), p.stdout
    assert lines[3].startswith("the step before it: 0;"), p.stdout


def test_choice_spread_example_finds_nominal_at_the_grid_centre(tmp_path):
    # One walk of nominal over 2 cm stairs: it takes the grid's centre, the nominal
    # foothold, wherever that is reachable, so few of its choices lie on the outer ring.
    p = _run("choice_spread.py", "--kinds", "stairs", "--height", 0.02, "--runs", 1,
             "--policies", "nominal", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    head, along, across = p.stdout.splitlines()
    n = int(head.split()[1])
    ring = float(head.split("outer ring ")[1].split(" %")[0])
    assert n >= 20 and ring < 15, p.stdout
    counts = [int(c) for c in along.split(": ")[1].split()]
    assert len(counts) == 15 and sum(counts) == n and counts[7] > n / 2, along
    assert len(across.split(": ")[1].split()) == 9, across


def test_walk_round_example_sees_a_walk_beside_a_narrow_mesa_and_not_the_ladders(tmp_path):
    # Nominal on the 6 cm mesa of terrain seed 1006 with the walk's seed 6, the ladder's
    # run 6: heading round the step, it passes the end of the 1 m wide mesa (its body more
    # than 1 m off the centre line); the ladder's 3 m wide one leaves no way round.
    for half_width, beside in ((0.5, True), (1.5, False)):
        p = _run("walk_round.py", "--kinds", "mesa", "--runs", 1, "--seed", 6,
                 "--policies", "nominal", "--half-width", half_width, cwd=tmp_path)
        assert p.returncode == 0, p.stderr[-2000:]
        walk, summary = p.stdout.splitlines()
        y = float(walk.split("body up to ")[1].split(" m")[0])
        assert (y > half_width) == beside and ("beside the obstacles" in walk) == beside, walk
        assert summary.startswith("nominal: ") and "successes of 1 walks" in summary, summary
        if beside:
            assert "success True" in walk and "which reach 0.50 m" in walk and \
                summary == "nominal: 1 successes of 1 walks, 1 of them beside the obstacles", \
                p.stdout


def test_lift_reach_example_lifts_highest_before_and_behind_the_hip(tmp_path):
    p = _run("lift_reach.py", "--legs", "RF", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = {line.split(" cm ")[0].strip(): [float(x) for x in line.split(" cm ")[1].split()]
            for line in p.stdout.splitlines() if line.strip().startswith("dy")}
    on_line = rows["dy +0"]
    assert min(on_line) == on_line[3] < 6.0 and max(on_line) > 8.5, on_line  # dx 0: the least
    assert max(rows["dy +3"]) <= 5.5, "3 cm out of the hip's line the foot lifts little"


def test_python_budget_example_prints_the_three_rates(tmp_path):
    # Short walks: the bare plant and the walk with and without the monitor's samples, each
    # row a real-time factor, its ratio to the bare plant, and the wall time per sim second.
    p = _run("python_budget.py", "--repeats", 1, "--time", 0.4, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [line.rsplit(None, 3) for line in p.stdout.splitlines()[1:]]
    assert sorted(r[0] for r in rows) == ["bare plant standing", "walk",
                                          "walk, monitor every 0.5 s"], p.stdout
    assert len(rows) == 3 and all(float(x) > 0 for r in rows for x in r[1:]), p.stdout
    assert float(rows[0][2]) == 1.0, "the bare plant's own ratio is 1"


def test_peak_torques_example_writes_one_row_per_walk(tmp_path):
    # Two short walks on flat ground (nominal, seeds 0 and 1): one csv row each, below the
    # URDF's 4 N m, and the table's one cell.
    import csv

    p = _run("peak_torques.py", "--out", tmp_path / "t", "--terrains", "flat", "--policies",
             "nominal", "--runs", 2, "--jobs", 1, "--max-sim-time", 1.5, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    with open(tmp_path / "t" / "torques.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["terrain"], r["seed"]) for r in rows] == [("flat", "0"), ("flat", "1")], rows
    for r in rows:
        assert 0.0 < float(r["peak_before_fall_nm"]) <= 4.0, r
        assert float(r["peak_nm"]) >= float(r["peak_before_fall_nm"]), r
    table = (tmp_path / "t" / "torques.md").read_text()
    assert "| flat | nominal | 2 |" in table and table in p.stdout, table


def test_every_example_script_refuses_bad_input_in_one_line(tmp_path):
    # Bad input to an example gets what it gets from `footdrake`: one line on stderr and
    # status 2 (DESIGN.md section 3), before anything is simulated or written.
    assert len(SCRIPTS) >= 7, f"the example scripts were not found: {SCRIPTS}"
    bad = {name: [("--no-such-option",)] for name in SCRIPTS}
    bad["walk_terrain.py"] += [("--terrain", tmp_path / "missing.json"),
                               ("--max-sim-time", -1), ("--policy", "nope")]
    bad["decision_latency.py"] += [("--time", 0)]
    bad["missed_footholds.py"] += [("--seeds", -1), ("--config", tmp_path / "missing.yaml"),
                                   ("--raise", 0)]
    bad["stuck_falls.py"] += [("--runs", 0), ("--jobs", "two")]
    bad["trace_failures.py"] += [("--height", 0.5), ("--kind", "lava"), ("--falls", 0)]
    bad["climb_feasibility.py"] += [("--heights", 0), ("--lift", "jump"), ("--yaw", 80),
                                    ("--front", 0.5), ("--front", 0)]
    bad["lift_reach.py"] += [("--legs", "XX"), ("--body-height", 0)]
    bad["fall_causes.py"] += [("--height", 0.5), ("--kinds", "lava"), ("--policies", "nope"),
                              ("--runs", 0)]
    bad["choice_spread.py"] += [("--height", 0.5), ("--kinds", "lava"), ("--policies", "nope"),
                                ("--runs", 0), ("--config", tmp_path / "missing.yaml")]
    bad["walk_round.py"] += [("--half-width", 0.3), ("--half-width", 0), ("--kinds", "lava"),
                             ("--runs", 0), ("--terrains", "nope"),
                             ("--terrains", tmp_path / "missing.json")]
    bad["peak_torques.py"] += [("--out", tmp_path / "t", "--terrains", "nope"),
                               ("--out", tmp_path / "t", "--ladder-heights", 0.5),
                               ("--out", tmp_path / "t", "--policies", "nope")]
    bad["robustness.py"] += [("--out", tmp_path / "r", "--runs", 0),
                             ("--out", tmp_path / "r", "--conditions", "nope")]
    for name, cases in bad.items():
        for args in cases:
            p = _run(name, *args, cwd=tmp_path)
            assert p.returncode == 2 and p.stderr.count("\n") == 1, \
                f"{name} {args}: one line and status 2 expected, got {p.returncode}: {p.stderr}"
            assert p.stderr.startswith("footdrake: error: ") and "Traceback" not in p.stderr, \
                f"{name} {args}: the commands' error format expected: {p.stderr}"
    assert not any(tmp_path.iterdir()), "a refused example must not write anything"


@pytest.mark.integration
def test_fuzzed_terrain_files_are_refused_in_one_line_or_walked(tmp_path):
    # Seeded random terrain files, some damaged on purpose, each walked from the command
    # line: one line and status 2, or a valid record; never a traceback.
    p = _run("fuzz_terrains.py", "--files", 6, "--seed", 3, "--walk-time", 2,
             "--out", tmp_path / "fuzz", cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.strip().endswith("0 failed"), p.stdout
    assert len(list((tmp_path / "fuzz").glob("fuzz_?.json"))) == 6
