"""``footdrake ladder``: planning the grid, its statistics and outputs (stand-in runs), and
one real cell end to end from the command line."""

from __future__ import annotations

import csv
import json
import math
import sys
import types

import pytest

from footdrake.errors import InputError
from footdrake.experiment import ladder as la
from footdrake.terrain.families import LADDER_SEED_BASE
from footdrake.terrain.io import load_terrain

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def fake_walks(monkeypatch):
    """A stand-in footdrake.sim.walk: run k succeeds unless its terrain is 8 cm or more and
    k is odd, so each cell's success rate is known; the calls are returned."""
    calls = []

    def run_walk(config):
        calls.append(config)
        terrain = load_terrain(config.terrain)
        high = max(b.top for b in terrain.boxes) >= 0.08 - 1e-9
        fail = high and config.seed % 2 == 1
        return {"terrain": terrain.name, "policy": config.policy, "seed": config.seed,
                "reached_goal": True, "success": not fail, "falls": int(fail),
                "collisions": 2 if high else 1, "footholds": 30, "failed_actions": 0,
                "distance_m": 1.6, "sim_time_s": 30.0, "wall_time_s": 3.0,
                "realtime_factor": 10.0, "mean_speed_m_s": 0.05, "gave_up": False}

    from footdrake.sim.walk import WalkConfig

    module = types.ModuleType("footdrake.sim.walk")
    module.WalkConfig = WalkConfig
    module.run_walk = run_walk
    monkeypatch.setitem(sys.modules, "footdrake.sim.walk", module)
    return calls


def _ladder(out, **kw):
    args = {"policies": ["nominal", "expert"], "kinds": ["mesa", "gaps"],
            "heights": [0.04, 0.08], "runs": 2, "seed": 3, "jobs": 1, "max_sim_time": 2.0}
    args.update(kw)
    return la.ladder(out, **args)


def test_plan_ladder_pairs_policies_on_the_same_terrains_and_seeds(tmp_path):
    cells = la.plan_ladder(tmp_path, ["nominal", "expert"], ["mesa"], [0.06], 3, 5)
    assert [(c.spec.policy, c.spec.seed, c.terrain_seed) for c in cells] == [
        (p, 5 + k, LADDER_SEED_BASE + 5 + k) for k in range(3) for p in ("nominal", "expert")]
    assert len({c.spec.terrain for c in cells}) == 3, "run k of every policy walks terrain k"
    assert all(c.spec.terrain.startswith(str(tmp_path / "terrains")) for c in cells)


@pytest.mark.parametrize("kw, source", [
    ({"kinds": ["lava"]}, "--kinds"), ({"heights": [0.0]}, "--heights"),
    ({"heights": [0.2]}, "--heights"), ({"heights": [0.04, 0.04]}, "--heights"),
    ({"policies": ["nominal", "nominal"]}, "--policies"), ({"policies": ["x"]}, "--policies"),
    ({"runs": 0}, "--runs"), ({"kinds": []}, "--kinds")])
def test_plan_ladder_refuses_bad_options(tmp_path, kw, source):
    args = {"policies": ["nominal"], "kinds": ["mesa"], "heights": [0.04], "runs": 1, "seed": 0}
    args.update(kw)
    with pytest.raises(InputError) as err:
        la.plan_ladder(tmp_path, **args)
    assert err.value.source == source, err.value


def test_ladder_outputs_rates_and_resume(tmp_path, fake_walks):
    out = tmp_path / "L"
    summary = _ladder(out)
    assert len(fake_walks) == 2 * 2 * 2 * 2
    for name in la.OUTPUT_FILES:
        assert (out / name).is_file(), f"{name} missing"
    assert (out / "ladder.png").read_bytes().startswith(PNG_SIGNATURE)
    assert summary == json.loads((out / "ladder.json").read_text())
    assert summary["format"] == la.LADDER_FORMAT
    rows = {(r["policy"], r["kind"], r["height_m"]): r for r in summary["rows"]}
    assert all(tuple(r) == la.ROW_KEYS for r in summary["rows"])
    # Seeds 3 and 4: run 1 (seed 4) is even, so only... seed 3 fails at 8 cm.
    for p in ("nominal", "expert"):
        for kind in ("mesa", "gaps", la.POOLED):
            assert rows[(p, kind, 0.04)]["success_rate"] == 1.0
            r8 = rows[(p, kind, 0.08)]
            assert r8["success_rate"] == 0.5 and r8["mean_falls"] == 0.5
            assert r8["success_se"] == pytest.approx(math.sqrt(0.25 / r8["runs"]))
        assert rows[(p, la.POOLED, 0.08)]["runs"] == 4, "the pool counts every kind's runs"
    with open(out / "ladder.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 16 and {r["kind"] for r in table} == {"mesa", "gaps"}
    assert {float(r["height_m"]) for r in table} == {0.04, 0.08}
    md = (out / "ladder.md").read_text()
    assert "## Kind: mesa" in md and "## All kinds pooled" in md and "| 8 cm |" in md
    # Resuming: only the missing run is walked again, and the outputs are the same.
    victim = next((out / "runs").glob("gaps_8cm_*__expert__seed4.json"))
    victim.unlink()
    fake_walks.clear()
    assert _ladder(out) == summary
    assert [(c.policy, c.seed) for c in fake_walks] == [("expert", 4)]
    # Another configuration is refused rather than mixed in.
    with pytest.raises(InputError):
        _ladder(out, max_sim_time=3.0)


@pytest.mark.integration
def test_ladder_cli_one_real_cell_end_to_end(run_cli, tmp_path):
    out = tmp_path / "L"
    args = ("ladder", "--policies", "nominal", "--kinds", "mesa", "--heights", "0.02",
            "--runs", "1", "--max-sim-time", "4", "--out", out)
    r = run_cli(*args)
    assert r.returncode == 0, r.stderr
    assert "All kinds pooled" in r.stdout and "| 2 cm |" in r.stdout, r.stdout
    record = json.loads(next((out / "runs").glob("*.json")).read_text())["record"]
    assert record["terrain"] == f"mesa_2cm_s{LADDER_SEED_BASE}" and record["footholds"] > 0
    assert 0 < record["sim_time_s"] <= 4.1, "the run is a real, short walk"
    before = (out / "ladder.json").read_text()
    r = run_cli(*args)  # resumes: nothing left to walk, the same outputs
    assert r.returncode == 0 and (out / "ladder.json").read_text() == before
    for bad in (["--heights", "0.5"], ["--kinds", "lava"], ["--runs", "0"],
                ["--policies", "nope"]):
        r = run_cli("ladder", *bad, "--out", tmp_path / "bad")
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, \
            f"{bad}: {r.stderr}"
        assert not (tmp_path / "bad" / "ladder.json").exists()


def test_a_plugin_policy_climbs_the_ladder_as_in_evaluate(tmp_path, fake_walks):
    from pathlib import Path

    plugin = str(Path(__file__).resolve().parents[1] / "examples" / "edge_avoiding_policy.py")
    summary = _ladder(tmp_path / "L", policies=[f"{plugin}:EdgeAvoidingPolicy", "nominal"],
                      kinds=["mesa"], heights=[0.04], runs=1)
    assert {r["policy"] for r in summary["rows"]} == {f"{plugin}:EdgeAvoidingPolicy", "nominal"}
    names = sorted(p.name for p in (tmp_path / "L" / "runs").glob("*.json"))
    assert any("edge_avoiding_policy.EdgeAvoidingPolicy" in n for n in names), names
    assert "edge_avoiding_policy.EdgeAvoidingPolicy" in (tmp_path / "L" / "ladder.md").read_text()
