"""``footdrake bench --quick`` runs and writes every DESIGN.md key with a positive value.

No timing assertions: these machines are shared and noisy.
"""

import json

BENCH_KEYS = {"realtime_factor", "plant_only_realtime_factor", "decision_latency_ms",
              "n_candidates", "ik_solve_ms", "qp_solve_ms", "train_s", "eval_runs_per_min",
              "eval_runs_per_min_jobs2"}


def test_bench_quick_writes_every_key(run_cli, tmp_path):
    out = tmp_path / "bench.json"
    p = run_cli("bench", "--quick", "--json", out)
    assert p.returncode == 0, p.stderr[-2000:]
    result = json.loads(out.read_text())
    missing = BENCH_KEYS - set(result)
    assert not missing, f"bench --json lacks {missing}"
    for k in BENCH_KEYS:
        assert result[k] > 0, f"{k} should be positive, got {result[k]}"
    assert result["n_candidates"] >= 100
    assert "closed-loop real-time factor" in p.stdout, "the readable table is printed"
    assert set(result["details"]["decision_latency_ms_by_candidates"]) == {"25", "100", "135"}
    machine = result["details"]["machine"]
    assert machine["cpu_model"] and machine["cpu_count"] >= 1 and machine["drake"][0].isdigit(), \
        f"a bench file must say which machine it was measured on: {machine}"
    assert f"measured on {machine['cpu_model']}" in p.stdout, "the table says the machine"
    replay = result["details"]["replay_over_plant"]
    assert replay["median"] > 0 and "walking replay / bare plant" in p.stdout, \
        "the physics floor of the closed loop is measured and printed"
    # The dispatch of a Python update doing nothing: noisy at the quick bench's 2 s (it can
    # come out below zero), so only measured and printed.
    event = result["details"]["python_event_us"]
    assert event["n"] == 1 and abs(event["median"]) < 1e5, f"python_event_us: {event}"
    assert "one Python update doing nothing" in p.stdout


def test_bench_rejects_an_output_in_a_missing_folder(run_cli, tmp_path):
    p = run_cli("bench", "--quick", "--json", tmp_path / "no" / "b.json")
    assert p.returncode == 2 and p.stderr.startswith("footdrake: error: --json")
