"""The experiment harness: statistics, tables, figures and the evaluate grid.

Pure tests use hand-written run records; the evaluate orchestration is tested with a
stand-in simulator module injected for the test only; tests marked ``integration`` run
the real simulator (short runs on ``flat``) and are skipped until it exists.
"""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import types
import warnings
from pathlib import Path

import pytest

from footdrake.errors import InputError
from footdrake.experiment import evaluate as ev
from footdrake.experiment.summary import (
    RECORD_KEYS,
    ROW_KEYS,
    decrement,
    plot_counts,
    summarize,
    tables_markdown,
    write_runs_csv,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
HAVE_SIM = Path(__file__).resolve().parents[1].joinpath("footdrake/sim/walk.py").exists()


def rec(terrain, policy, seed, *, collisions=0, falls=0, footholds=20, success=None,
        reached_goal=True):
    """A hand-written run record with exactly DESIGN.md's keys."""
    if success is None:
        success = reached_goal and falls == 0
    return {
        "terrain": terrain, "policy": policy, "seed": seed,
        "reached_goal": reached_goal, "success": success, "falls": falls,
        "collisions": collisions, "footholds": footholds, "failed_actions": 0,
        "distance_m": 2.0, "sim_time_s": 100.0, "wall_time_s": 12.5,
        "realtime_factor": 8.0, "mean_speed_m_s": 0.02, "gave_up": False,
    }


def paper_records():
    """10 runs per terrain and policy whose means are the paper's tables 2 and 3."""
    collisions = {"proposed": [0, 7, 8, 7], "lee2006": [4, 9, 13, 9]}  # totals over 10 runs
    falls = {"proposed": [0, 1, 7, 3], "lee2006": [11, 6, 15, 7]}
    out = []
    for t in range(4):
        for policy in ("proposed", "lee2006"):
            c, f = collisions[policy][t], falls[policy][t]
            for k in range(10):
                # spread the totals over the runs: run k gets floor share plus remainder
                ck = c // 10 + (1 if k < c % 10 else 0)
                fk = f // 10 + (1 if k < f % 10 else 0)
                out.append(rec(f"terrain{t + 1}", policy, k, collisions=ck, falls=fk))
    return out


# ---------------------------------------------------------------- summarize


def test_summarize_known_answer():
    records = [
        rec("t1", "proposed", 0, collisions=2, footholds=10),              # success
        rec("t1", "proposed", 1, collisions=1, footholds=30),              # success
        rec("t1", "proposed", 2, collisions=9, falls=1, footholds=40),     # fell: excluded
        rec("t1", "proposed", 3, collisions=5, reached_goal=False),        # no goal: excluded
        rec("t1", "lee2006", 0, collisions=3, falls=2, footholds=25),      # none succeeded
        rec("t1", "lee2006", 1, collisions=0, falls=1, footholds=25),
    ]
    rows = summarize(records)
    assert [tuple(r) for r in rows] == [ROW_KEYS] * 2, "rows must have exactly ROW_KEYS"
    p, lee = rows
    assert (p["terrain"], p["policy"], p["runs"]) == ("t1", "proposed", 4)
    assert p["success_rate"] == pytest.approx(0.5, abs=1e-12)
    assert p["mean_collisions"] == pytest.approx(17 / 4, abs=1e-12)
    assert p["mean_falls"] == pytest.approx(1 / 4, abs=1e-12)
    # (2 + 1) collisions / (10 + 30) footholds over the two successful runs only
    assert p["collisions_per_foothold_successful"] == pytest.approx(3 / 40, abs=1e-12), \
        "collisions per foothold must count successful runs only"
    assert lee["success_rate"] == 0.0
    assert lee["collisions_per_foothold_successful"] is None, "no success -> None (null)"
    assert lee["mean_falls"] == pytest.approx(1.5, abs=1e-12)


def test_summarize_zero_footholds_is_none_and_success_field_is_used():
    # The success flag is taken from the record, not recomputed.
    rows = summarize([rec("flat", "nominal", 0, footholds=0, success=True)])
    assert rows[0]["collisions_per_foothold_successful"] is None, "0 footholds -> None"
    rows = summarize([rec("flat", "nominal", 0, success=False)])
    assert rows[0]["success_rate"] == 0.0


def test_summarize_order_terrain_then_policy_in_input_order():
    records = [rec("b", "lee2006", 1), rec("a", "proposed", 0), rec("b", "proposed", 0),
               rec("a", "lee2006", 0), rec("b", "lee2006", 0)]
    order = [(r["terrain"], r["policy"], r["runs"]) for r in summarize(records)]
    assert order == [("b", "lee2006", 2), ("b", "proposed", 1), ("a", "lee2006", 1),
                     ("a", "proposed", 1)], f"wrong row order {order}"


def test_summarize_rejects_incomplete_record():
    bad = rec("t", "p", 0)
    del bad["footholds"]
    with pytest.raises(ValueError, match="footholds"):
        summarize([bad])


# ---------------------------------------------------------------- tables


def test_decrement_values():
    assert decrement(0.7, 0.9) == pytest.approx(22.2222, abs=1e-3)
    assert decrement(0.0, 0.4) == pytest.approx(100.0, abs=1e-12)
    assert decrement(1.0, 0.5) == pytest.approx(-100.0, abs=1e-12), "worse -> negative"
    assert decrement(0.0, 0.0) is None, "lee2006 = 0: undefined"
    assert decrement(None, 0.5) is None and decrement(0.5, None) is None


def _table(md: str, number: int) -> list[list[str]]:
    """The cells of table ``number`` in tables.md (header row first)."""
    lines = md.splitlines()
    start = next(i for i, s in enumerate(lines) if s.startswith(f"## Table {number}."))
    rows = []
    for s in lines[start + 2:]:
        if not s.startswith("|"):
            break
        if set(s) <= set("|-: "):
            continue
        rows.append([c.strip() for c in s.strip("|").split("|")])
    return rows


def test_tables_reproduce_paper_tables_2_and_3():
    md = tables_markdown(summarize(paper_records()))
    for n in (2, 3, 4, 5):
        assert f"## Table {n}." in md, f"table {n} missing"
    t2, t3 = _table(md, 2), _table(md, 3)
    assert t2[0] == ["Terrain", "proposed", "lee2006 [2]", "Decrement"], t2[0]
    assert [r[1:] for r in t2[1:]] == [
        ["0", "0.4", "100%"], ["0.7", "0.9", "22.22%"], ["0.8", "1.3", "38.46%"],
        ["0.7", "0.9", "22.22%"]], f"table 2 differs from the paper: {t2}"
    assert [r[1:] for r in t3[1:]] == [
        ["0", "1.1", "100%"], ["0.1", "0.6", "83.33%"], ["0.7", "1.5", "53.33%"],
        ["0.3", "0.7", "57.14%"]], f"table 3 differs from the paper: {t3}"
    assert [r[0] for r in t2[1:]] == ["terrain1", "terrain2", "terrain3", "terrain4"]


def test_tables_4_and_5_values_and_na():
    records = [
        rec("t1", "proposed", 0, collisions=1, footholds=30),
        rec("t1", "proposed", 1, collisions=0, footholds=30),
        rec("t1", "lee2006", 0, falls=1),
        rec("t1", "lee2006", 1, reached_goal=False),
        rec("t2", "proposed", 0, collisions=0, footholds=30),
        rec("t2", "proposed", 1, collisions=0, footholds=30),
        rec("t2", "lee2006", 0, collisions=0),
        rec("t2", "lee2006", 1, collisions=0),
    ]
    md = tables_markdown(summarize(records))
    t4, t5 = _table(md, 4), _table(md, 5)
    assert t4[0] == ["Terrain", "proposed", "lee2006 [2]"], "table 4 has no Decrement (paper)"
    assert t4[1][1:] == ["1.67e-02", "n/a"], f"1/60 and no successful run: {t4}"
    assert t4[2][1:] == ["0", "0"], t4
    assert [r[1:] for r in t5[1:]] == [["100%", "0%"], ["100%", "100%"]], t5
    assert "(out of 2 runs)" in md
    # lee2006 has 0 collisions on t2: decrement undefined
    assert _table(md, 2)[2][-1] == "n/a"


def test_tables_without_both_policies_have_no_decrement_and_missing_cells_are_na():
    records = [rec("t1", "nominal", 0), rec("t1", "expert", 0), rec("t2", "nominal", 0)]
    md = tables_markdown(summarize(records))
    t2 = _table(md, 2)
    assert "Decrement" not in md
    assert t2[0] == ["Terrain", "nominal", "expert (oracle)"]
    assert t2[2] == ["t2", "0", "n/a"], f"policy not run on t2 must read n/a: {t2}"


# ---------------------------------------------------------------- files


def test_write_runs_csv_columns_exactly_design(tmp_path):
    path = tmp_path / "runs.csv"
    records = [rec("t1", "proposed", 0, collisions=2), rec("t1", "proposed", 1, falls=1)]
    write_runs_csv(records, path)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == RECORD_KEYS, "CSV columns must be DESIGN.md's keys in order"
    assert rows[0]["collisions"] == "2" and rows[1]["success"] == "false"
    assert float(rows[0]["mean_speed_m_s"]) == pytest.approx(0.02, abs=1e-15)
    assert [p.name for p in tmp_path.iterdir()] == ["runs.csv"], "temporary file left"


@pytest.mark.parametrize("metric", ["collisions", "falls"])
def test_plot_counts_writes_png(tmp_path, metric):
    path = tmp_path / f"{metric}.png"
    plot_counts(paper_records(), metric, path)
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE), "not a PNG"
    assert len(data) > 20_000, f"suspiciously small figure ({len(data)} bytes)"
    assert [p.name for p in tmp_path.iterdir()] == [path.name], "temporary file left"


def test_plot_counts_rejects_unknown_metric(tmp_path):
    with pytest.raises(ValueError, match="metric"):
        plot_counts([rec("t", "p", 0)], "speed", tmp_path / "x.png")


# ---------------------------------------------------------------- evaluate (stand-in sim)


@pytest.fixture
def fake_sim(monkeypatch):
    """A stand-in footdrake.sim.walk for testing the orchestration only (jobs=1 runs in
    this process); the calls it received are in the returned list."""
    calls = []

    def run_walk(config):
        calls.append(config)
        if config.html:
            Path(config.html).write_text("<html></html>")
        k = config.seed
        return rec(config.terrain, config.policy, k, collisions=k % 3, falls=int(k == 2),
                   footholds=10 + k)

    from footdrake.sim.walk import WalkConfig  # the real config; only run_walk stands in

    module = types.ModuleType("footdrake.sim.walk")
    module.WalkConfig = WalkConfig
    module.run_walk = run_walk
    monkeypatch.setitem(sys.modules, "footdrake.sim.walk", module)
    return calls


def _eval(out, **kw):
    args = {"model": None, "terrains": ["flat"], "policies": ["nominal", "expert"], "runs": 3,
            "seed": 0, "jobs": 1, "html_dir": None, "out_dir": out, "max_sim_time": 2.0,
            "progress": False}
    args.update(kw)
    return ev.evaluate(**args)


def _check_outputs(out: Path, policies, runs, seed=0, terrain="flat"):
    for name in ev.OUTPUT_FILES:
        assert (out / name).is_file(), f"{name} missing"
    runs_json = json.loads((out / "runs.json").read_text())
    assert isinstance(runs_json, list) and len(runs_json) == len(policies) * runs
    assert all(tuple(r) == RECORD_KEYS for r in runs_json), "runs.json keys != DESIGN's"
    assert [(r["policy"], r["seed"]) for r in runs_json] == [
        (p, seed + k) for p in policies for k in range(runs)], "runs.json order"
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"config", "rows"}, "summary.json keys != DESIGN's"
    assert all(tuple(r) == ROW_KEYS for r in summary["rows"]), "row keys != DESIGN's"
    assert [r["policy"] for r in summary["rows"]] == list(policies)
    cfg = summary["config"]
    assert (cfg["terrains"], cfg["policies"], cfg["runs"], cfg["seed"]) == (
        [terrain], list(policies), runs, seed)
    assert "wall" not in json.dumps(summary), "summary must not hold wall times"
    with open(out / "runs.csv", newline="") as f:
        assert tuple(next(csv.reader(f))) == RECORD_KEYS
    for png in ("collisions.png", "falls.png"):
        assert (out / png).read_bytes().startswith(PNG_SIGNATURE)
    md = (out / "tables.md").read_text()
    assert all(f"## Table {n}." in md for n in (2, 3, 4, 5))
    return summary


def test_evaluate_grid_outputs_and_seeds(tmp_path, fake_sim):
    out = tmp_path / "out"
    summary = _eval(out, seed=5)
    assert sorted((c.policy, c.seed) for c in fake_sim) == sorted(
        (p, 5 + k) for p in ("nominal", "expert") for k in range(3)), "run k uses seed+k"
    assert all(c.max_sim_time == 2.0 and c.terrain == "flat" and not c.progress
               for c in fake_sim)
    assert summary == _check_outputs(out, ["nominal", "expert"], 3, seed=5)
    names = sorted(p.name for p in (out / "runs").iterdir())
    assert names == sorted(f"flat__{p}__seed{5 + k}.json"
                           for p in ("nominal", "expert") for k in range(3))
    doc = json.loads((out / "runs" / "flat__expert__seed6.json").read_text())
    assert doc["format"] == ev.RUN_FORMAT and tuple(doc["record"]) == RECORD_KEYS


def test_evaluate_resumes_and_refuses_other_config(tmp_path, fake_sim):
    out = tmp_path / "out"
    first = _eval(out)
    assert len(fake_sim) == 6
    (out / "runs" / "flat__expert__seed1.json").unlink()
    fake_sim.clear()
    again = _eval(out)
    assert [(c.policy, c.seed) for c in fake_sim] == [("expert", 1)], \
        "a rerun must redo only the missing run"
    assert again == first
    fake_sim.clear()
    _eval(out)
    assert fake_sim == [], "a complete evaluation must not rerun anything"
    with pytest.raises(InputError, match="max_sim_time"):
        _eval(out, max_sim_time=3.0)
    model = tmp_path / "model.json"
    model.write_text("{}")
    with pytest.raises(InputError, match="model_sha256"):
        _eval(out, model=str(model))
    assert fake_sim == []


def test_evaluate_refuses_records_of_another_robot(tmp_path, fake_sim, monkeypatch):
    from footdrake.robot.variants import hind_knees_back

    out = tmp_path / "out"
    _eval(out)
    run = out / "runs" / "flat__expert__seed1.json"
    doc = json.loads(run.read_text())
    assert doc["config"]["robot_sha256"] == ev.file_sha256(ev.bundled_urdf_path())
    # A record from before the robot was recorded was walked by the bundled robot.
    del doc["config"]["robot_sha256"]
    run.write_text(json.dumps(doc))
    fake_sim.clear()
    _eval(out)
    assert fake_sim == [], "a record without the robot's hash is the bundled robot's"
    robot = tmp_path / "knees_back.urdf"
    robot.write_text(hind_knees_back(ev.bundled_urdf_path().read_text()))
    monkeypatch.setattr(ev, "urdf_path", lambda: robot)  # as $FOOTDRAKE_URDF would
    with pytest.raises(InputError, match="config.robot_sha256"):
        _eval(out)
    assert fake_sim == []


def test_evaluate_passes_its_sim_config_and_refuses_records_of_another(tmp_path, fake_sim):
    from dataclasses import asdict, replace

    from footdrake.planning.heading import AvoidConfig
    from footdrake.sim.config import GiveUpConfig, SimConfig

    sim = SimConfig(crawl=replace(SimConfig().crawl, stride=0.1))
    out = tmp_path / "out"
    summary = _eval(out, sim=sim)
    assert fake_sim and all(c.sim == sim for c in fake_sim), "every run walks --config's sim"
    assert summary["config"]["sim"] == asdict(sim), "summary.json records the SimConfig"
    with pytest.raises(InputError, match=r"config\.sim: recorded crawl\.stride = 0\.1 but "
                                         r"this evaluation has 0\.12"):
        _eval(out)
    # Records written before the SimConfig was recorded were made with the defaults of
    # their day: without the lower body of recovery_body_drop, the turns of recovery_turn,
    # the stance's heading of recovery_stance_heading, ik_fallback's nearest pose,
    # body_start's measured pose, avoid's heading around high steps and give_up's early
    # end, whose defaults came later.
    out2 = tmp_path / "out2"
    _eval(out2)

    def rewrite_records(edit):
        for path in (out2 / "runs").glob("*.json"):
            doc = json.loads(path.read_text())
            edit(doc["config"])
            path.write_text(json.dumps(doc))

    rewrite_records(lambda c: c.pop("sim"))
    fake_sim.clear()
    _eval(out2, sim=SimConfig(recovery_body_drop=0.0, recovery_turn=0.0,
                              recovery_stance_heading=False, ik_fallback="hold",
                              body_start="planned", avoid=AvoidConfig(step_height=0.0),
                              give_up=GiveUpConfig(replacements=0)))
    assert fake_sim == [], "an old record without 'sim' counts as made with the defaults"
    for other in (sim, SimConfig()):
        with pytest.raises(InputError, match="config.sim"):
            _eval(out2, sim=other)
    # So do records written before a setting existed: it counts as its default.
    today = asdict(SimConfig())
    del today["recovery_spacing_scale"], today["crawl"]["stride"]
    rewrite_records(lambda c: c.update(sim=today))
    _eval(out2)
    assert fake_sim == [], "a record lacking a newer setting counts as made with its default"
    with pytest.raises(InputError, match=r"recovery_spacing_scale = 1\.0 but this evaluation "
                                         r"has 2\.0"):
        _eval(out2, sim=SimConfig(recovery_spacing_scale=2.0))
    # A record from before recovery_other_legs existed was made without it: its default.
    rewrite_records(lambda c: c["sim"].pop("recovery_other_legs"))
    with pytest.raises(InputError, match=r"recovery_other_legs = False but this evaluation "
                                         r"has True"):
        _eval(out2, sim=SimConfig(recovery_other_legs=True))
    _eval(out2)
    assert fake_sim == [], "a record from before the other legs resumes with them off"
    # Except a setting whose default changed after it was added: a record from before
    # recovery_body_drop existed was made without the lower body, not with today's 2 cm;
    # and so on, each setting popped on top of the ones before.
    legacy = {}
    for name, was, now, what in (("recovery_body_drop", 0.0, 0.02, "the lower body off"),
                                 ("recovery_turn", 0.0, 0.16, "the turns off"),
                                 ("recovery_stance_heading", False, True,
                                  "the stance heading off"),
                                 ("ik_fallback", "hold", "nearest", "the IK's 'hold'"),
                                 ("body_start", "planned", "measured",
                                  "the planned body pose")):
        rewrite_records(lambda c, name=name: c["sim"].pop(name))
        with pytest.raises(InputError, match=re.escape(
                f"{name} = {was!r} but this evaluation has {now!r}")):
            _eval(out2, sim=SimConfig(**legacy))
        legacy[name] = was
        _eval(out2, sim=SimConfig(**legacy))
        assert fake_sim == [], f"a record from before {name} resumes with {what}"


def test_evaluate_html_dir_one_recording_per_run(tmp_path, fake_sim):
    html = tmp_path / "html"
    _eval(tmp_path / "out", html_dir=html, runs=2)
    assert sorted(p.name for p in html.iterdir()) == sorted(
        f"flat__{p}__seed{k}.html" for p in ("nominal", "expert") for k in range(2))
    assert all(c.html and Path(c.html).parent == html for c in fake_sim)
    # a run whose recording is missing is redone when --html-dir asks for recordings
    (html / "flat__nominal__seed0.html").unlink()
    fake_sim.clear()
    _eval(tmp_path / "out", html_dir=html, runs=2)
    assert [(c.policy, c.seed) for c in fake_sim] == [("nominal", 0)]


@pytest.mark.parametrize("kw, field", [
    ({"policies": ["nominal", "nominal"]}, "--policies"),
    ({"policies": ["bogus"]}, "--policies"),
    ({"terrains": ["flat", "flat"]}, "--terrains"),
    ({"terrains": ["a/flat.json", "b/flat.json"]}, "--terrains"),
    ({"runs": 0}, "--runs"),
    ({"jobs": 0}, "--jobs"),
    ({"model": "no/such/model.json"}, "--model"),
])
def test_evaluate_bad_input(tmp_path, fake_sim, kw, field):
    with pytest.raises(InputError) as e:
        _eval(tmp_path / "out", **kw)
    assert e.value.source == field, str(e.value)
    assert fake_sim == [], "nothing may run on bad input"
    assert not (tmp_path / "out" / "summary.json").exists()


def test_evaluate_checks_the_model_before_any_run(tmp_path, fake_sim):
    model = tmp_path / "model.json"
    model.write_text('{"format": "footdrake-model/1"}')
    with pytest.raises(InputError) as e:
        _eval(tmp_path / "out", model=str(model), policies=["nominal", "lee2006"])
    assert e.value.source == str(model), str(e.value)
    assert fake_sim == [], "a malformed model must fail before the first run"
    assert not (tmp_path / "out" / "summary.json").exists()


def test_evaluate_rejects_record_with_wrong_keys(tmp_path, monkeypatch, fake_sim):
    walk = sys.modules["footdrake.sim.walk"]
    good = walk.run_walk
    monkeypatch.setattr(walk, "run_walk", lambda c: {**good(c), "extra": 1})
    with pytest.raises(RuntimeError, match="extra"):
        _eval(tmp_path / "out")
    saved = [p for p in (tmp_path / "out").rglob("*") if p.is_file()]
    assert saved == [], f"no record saved for a bad result: {saved}"


@pytest.mark.parametrize("key, value", [
    ("falls", -1), ("falls", 1e308), ("collisions", 2.5), ("footholds", True),
    ("success", 3), ("distance_m", None), ("sim_time_s", -3.0), ("terrain", "terrain2"),
    ("realtime_factor", "fast"),
])
def test_evaluate_refuses_a_damaged_record_when_resuming(tmp_path, fake_sim, key, value):
    out = tmp_path / "out"
    _eval(out)
    path = out / "runs" / "flat__nominal__seed1.json"
    doc = json.loads(path.read_text())
    doc["record"][key] = value
    path.write_text(json.dumps(doc))
    fake_sim.clear()
    with pytest.raises(InputError) as e:
        _eval(out)
    assert e.value.source == str(path), e.value
    assert e.value.field == f"record.{key}", f"named {e.value.field!r}: {e.value}"
    assert fake_sim == [], "nothing may run before the damaged record is reported"


def test_terrain_labels():
    assert ev.terrain_label("terrain3") == "terrain3"
    assert ev.terrain_label("some/dir/my stairs.json") == "my_stairs"
    assert ev.is_terrain_file("x.json") and not ev.is_terrain_file("flat")


# ---------------------------------------------------------------- integration (real sim)

with warnings.catch_warnings():
    # Until pyproject.toml registers the "integration" marker (select with -m integration).
    warnings.simplefilter("ignore", pytest.PytestUnknownMarkWarning)
    _integration_mark = pytest.mark.integration
_needs_sim = pytest.mark.skipif(not HAVE_SIM, reason="footdrake/sim/walk.py not written yet")


def integration(test):
    """Marks a test that runs the real simulator (skipped until it exists)."""
    return _integration_mark(_needs_sim(test))


SHORT = 3.0  # simulated seconds per run: enough for a few footholds on flat ground


def _cli(*args, check=True):
    p = subprocess.run([sys.executable, "-m", "footdrake", *args], capture_output=True,
                       text=True, timeout=300)
    if check:
        assert p.returncode == 0, f"footdrake {' '.join(args)} failed:\n{p.stderr}"
    return p


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    """2 policies x flat x 2 short runs, --jobs 1, through the command line."""
    out = tmp_path_factory.mktemp("eval") / "out"
    _cli("evaluate", "--terrains", "flat", "--policies", "nominal", "expert", "--runs", "2",
         "--jobs", "1", "--max-sim-time", str(SHORT), "--no-progress", "--out", str(out))
    return out


@integration
def test_integration_outputs(evaluated):
    summary = _check_outputs(evaluated, ["nominal", "expert"], 2)
    assert summary["config"]["max_sim_time"] == SHORT
    for r in json.loads((evaluated / "runs.json").read_text()):
        assert 0 < r["sim_time_s"] <= SHORT + 0.5, f"run not cut at max_sim_time: {r}"


@integration
def test_integration_resume_redoes_only_missing_run(evaluated):
    runs = evaluated / "runs"
    removed = runs / "flat__expert__seed1.json"
    before = {p.name: p.stat().st_mtime_ns for p in runs.iterdir() if p != removed}
    summary_before = (evaluated / "summary.json").read_text()
    removed.unlink()
    _cli("evaluate", "--terrains", "flat", "--policies", "nominal", "expert", "--runs", "2",
         "--jobs", "1", "--max-sim-time", str(SHORT), "--no-progress",
         "--out", str(evaluated))
    after = {p.name: p.stat().st_mtime_ns for p in runs.iterdir() if p != removed}
    assert removed.exists(), "the missing run was not redone"
    assert after == before, "finished runs were redone"
    assert (evaluated / "summary.json").read_text() == summary_before, "not deterministic"
    p = _cli("evaluate", "--terrains", "flat", "--policies", "nominal", "expert", "--runs",
             "2", "--max-sim-time", "4", "--no-progress", "--out", str(evaluated),
             check=False)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith("footdrake: error: ") and "max_sim_time" in p.stderr


@integration
def test_integration_jobs_1_and_2_identical_summary(evaluated, tmp_path):
    out2 = tmp_path / "out2"
    ev.evaluate(terrains=["flat"], policies=["nominal", "expert"], runs=2, jobs=2,
                out_dir=out2, max_sim_time=SHORT)
    a = (evaluated / "summary.json").read_text()
    b = (out2 / "summary.json").read_text()
    assert a == b, "summary.json differs between --jobs 1 and --jobs 2"
    strip = [{k: v for k, v in r.items() if k not in ("wall_time_s", "realtime_factor")}
             for r in json.loads((out2 / "runs.json").read_text())]
    ref = [{k: v for k, v in r.items() if k not in ("wall_time_s", "realtime_factor")}
           for r in json.loads((evaluated / "runs.json").read_text())]
    assert strip == ref, "run records (besides wall times) differ between job counts"



# ---------------------------------------------------------------- reproduce (wiring)


def test_reproduce_protocol_wiring(tmp_path, monkeypatch, capsys):
    """The protocol's constants and file flow, with every stage stubbed (the stages
    themselves are tested in their own files)."""
    import footdrake.experiment.commands as cmd
    import footdrake.experts.collect as collect
    import footdrake.experts.io as eio
    import footdrake.learning.model as lm
    from footdrake.terrain.builtin import training_terrain_names

    calls = {}

    def fake_collect(terrains, count, seed, **kw):
        calls["collect"] = ([t.name for t in terrains], count, seed)
        return ["demo"] * count

    def fake_save(obj, path):
        Path(path).write_text(json.dumps({"stub": len(obj) if isinstance(obj, list) else 1}))

    def fake_evaluate(**kw):
        calls["evaluate"] = kw
        Path(kw["out_dir"], "tables.md").write_text("tables\n")
        return {"config": {}, "rows": []}

    monkeypatch.setattr(collect, "collect_oracle_demonstrations", fake_collect)
    monkeypatch.setattr(eio, "save_demos", fake_save)
    monkeypatch.setattr(eio, "load_demos", lambda p: _stub_demos())
    monkeypatch.setattr(lm, "train", lambda demos, config, source=None: "model")
    monkeypatch.setattr(lm, "save_model", fake_save)
    monkeypatch.setattr(lm, "load_model", lambda p: _stub_model())
    monkeypatch.setattr("footdrake.learning.commands.summary_lines", lambda m: ["stub"])
    monkeypatch.setattr(cmd, "evaluate", fake_evaluate)

    out = tmp_path / "rep"
    args = types.SimpleNamespace(out=str(out), jobs=2, runs=3, no_progress=True)
    assert cmd.run_reproduce_command(args) == 0
    names, count, seed = calls["collect"]
    assert names == list(training_terrain_names()) and count == 29 and seed == 0
    unseen = ["terrain1", "terrain2", "terrain3", "terrain4", "rough1", "rough2", "rough3",
              "rough4"]
    assert not set(names) & set(unseen), "demonstrations never come from a test terrain"
    kw = calls["evaluate"]
    assert list(kw["policies"]) == ["proposed", "lee2006", "ranking", "expert", "nominal"]
    assert list(kw["terrains"]) == unseen, "the paper's four, then the rough set beside them"
    assert (kw["runs"], kw["seed"], kw["jobs"], kw["max_sim_time"]) == (3, 0, 2, None)
    assert kw["model"] == str(out / "model.json") and Path(kw["out_dir"]) == out
    assert (out / "demos.json").is_file() and (out / "model.json").is_file()
    text = capsys.readouterr().out
    assert "[1/3]" in text and "[2/3]" in text and "[3/3]" in text and "wall time" in text
    # a rerun reuses the demonstrations and the model
    calls.clear()
    assert cmd.run_reproduce_command(args) == 0
    assert "collect" not in calls and "evaluate" in calls
    assert "reusing" in capsys.readouterr().out


def _stub_demos(sim=None):
    """29 stand-in demonstrations that record the settings of ``sim`` (default: defaults)."""
    from footdrake.sim.config import SimConfig

    class Demos(types.SimpleNamespace):
        def __len__(self):
            return 29

    sim = sim or SimConfig()
    return Demos(crawl=sim.crawl, candidates=sim.candidates, perception=sim.perception)


def _stub_model(sim=None, train=None):
    """A stand-in model recording the settings it was made with, as a trained one does."""
    from footdrake.learning.model import TrainConfig
    from footdrake.sim.config import SimConfig

    sim, cfg = sim or SimConfig(), train or TrainConfig()
    scalars = {k: getattr(cfg, k) for k in ("ranking_C", "gamma", "alpha", "beta",
                                            "n_suboptimal", "seed", "solver")}
    return types.SimpleNamespace(crawl=sim.crawl, candidates=sim.candidates,
                                 perception=sim.perception, template_config=cfg.templates,
                                 feature_config=cfg.features, reward_weights=cfg.reward,
                                 gamma=cfg.gamma, info={"train_config": scalars})


def test_reproduce_config_reaches_every_stage_and_guards_what_it_reuses(tmp_path, monkeypatch):
    """--config and --train-config go to the demonstrations, the training and the runs; a
    rerun into the same --out with other settings is refused, naming the file and field."""
    import footdrake.experiment.commands as cmd
    import footdrake.experts.collect as collect
    import footdrake.experts.io as eio
    import footdrake.learning.model as lm
    from footdrake.io import config_from_yaml
    from footdrake.learning.model import TrainConfig
    from footdrake.sim.config import SimConfig

    sim_yaml, train_yaml = tmp_path / "sim.yaml", tmp_path / "train.yaml"
    sim_yaml.write_text("crawl: {stride: 0.08}\ncandidates: {grid_x: 11}\n")
    train_yaml.write_text("alpha: 0.01\n")
    sim = config_from_yaml(SimConfig, sim_yaml)
    calls = {}

    def fake_collect(terrains, count, seed, **kw):
        calls["collect"] = kw
        return "demos"

    def fake_train(demos, config, source=None):
        calls["train"] = config
        return "model"

    def fake_evaluate(**kw):
        calls["evaluate"] = kw
        Path(kw["out_dir"], "tables.md").write_text("tables\n")
        return {"config": {}, "rows": []}

    def touch(obj, path):
        Path(path).write_text("{}")

    monkeypatch.setattr(collect, "collect_oracle_demonstrations", fake_collect)
    monkeypatch.setattr(eio, "save_demos", touch)
    monkeypatch.setattr(lm, "train", fake_train)
    monkeypatch.setattr(lm, "save_model", touch)
    monkeypatch.setattr("footdrake.learning.commands.summary_lines", lambda m: [])
    monkeypatch.setattr(cmd, "evaluate", fake_evaluate)
    out = tmp_path / "rep"
    args = types.SimpleNamespace(out=str(out), jobs=1, runs=1, no_progress=True,
                                 config=str(sim_yaml), train_config=str(train_yaml))
    assert cmd.run_reproduce_command(args) == 0
    assert calls["collect"]["crawl"].stride == 0.08, "the oracle did not get --config's crawl"
    assert calls["collect"]["candidate_config"].grid_x == 11
    assert calls["train"].alpha == 0.01, "training did not get --train-config"
    assert calls["evaluate"]["sim"] == sim, "the runs did not get --config"

    # Rerun: the files on disk now say what they were made with.
    monkeypatch.setattr(eio, "load_demos", lambda p: _stub_demos(sim))
    monkeypatch.setattr(lm, "load_model",
                        lambda p: _stub_model(sim, config_from_yaml(TrainConfig, train_yaml)))
    calls.clear()
    assert cmd.run_reproduce_command(args) == 0
    assert "collect" not in calls and "train" not in calls, "same settings: files reused"
    for change, path, field in [({"config": None}, "demos.json", "candidates.grid_x"),
                                ({"train_config": None}, "model.json", "alpha")]:
        with pytest.raises(InputError) as e:
            cmd.run_reproduce_command(types.SimpleNamespace(**{**vars(args), **change}))
        assert e.value.source == str(out / path) and e.value.field == field, \
            f"expected {path}: {field}, got {e.value}"
        assert "use another --out" in e.value.message


def test_reproduce_cli_refuses_a_bad_config_before_any_work(run_cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("crawl: {strid: 0.1}\n")
    out = tmp_path / "rep"
    for option in ("--config", "--train-config"):
        p = run_cli("reproduce", "--out", out, option, bad, "--no-progress")
        assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
        assert f"{bad}: crawl" in p.stderr and "unknown key" in p.stderr, p.stderr
        assert not out.exists(), "a refused reproduce made its --out folder"


def test_evaluate_cli_config_reaches_the_runs_and_the_summary(run_cli, tmp_path):
    cfg = tmp_path / "sim.yaml"
    cfg.write_text("crawl: {stride: 0.1}\nperception: {noise_std: 0.0}\n")
    out = tmp_path / "out"
    args = ("evaluate", "--terrains", "flat", "--policies", "nominal", "--runs", "1",
            "--max-sim-time", "1", "--out", out, "--no-progress")
    p = run_cli(*args, "--config", cfg)
    assert p.returncode == 0, p.stderr
    sim = json.loads((out / "summary.json").read_text())["config"]["sim"]
    assert sim["crawl"]["stride"] == 0.1 and sim["perception"]["noise_std"] == 0.0, sim
    run = json.loads((out / "runs" / "flat__nominal__seed0.json").read_text())
    assert run["config"]["sim"] == sim, "each run records the SimConfig it walked"
    p = run_cli(*args)  # the defaults now: refused, not mixed in
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "config.sim: recorded crawl.stride = 0.1 but this evaluation has 0.12" in p.stderr
