"""Paired comparisons of run records (``footdrake compare``): the statistics with known
answers, the pairing, the files it reads, and the command line."""

import json
import math

import pytest

from footdrake.cli import main
from footdrake.errors import InputError
from footdrake.experiment.compare import (
    COMPARE_FORMAT,
    compare_evaluations,
    compare_policies,
    load_records,
    paired_difference,
    run_labels,
)
from footdrake.experiment.summary import read_runs_csv, write_runs_csv


def record(terrain="t", policy="proposed", seed=0, collisions=0, falls=0, reached=True,
           footholds=60, failed=0):
    return {"terrain": terrain, "policy": policy, "seed": seed, "reached_goal": reached,
            "success": reached and falls == 0, "falls": falls, "collisions": collisions,
            "footholds": footholds, "failed_actions": failed, "distance_m": 2.0,
            "sim_time_s": 30.0, "wall_time_s": 5.0, "realtime_factor": 6.0,
            "mean_speed_m_s": 0.067, "gave_up": False}


def test_paired_difference_has_the_textbook_values():
    # d = (1, 3, 2): mean 2, sample sd 1, standard error 1 / sqrt(3).
    d = paired_difference([1.0, 2.0, 3.0], [2.0, 5.0, 5.0])
    assert (d.before, d.after, d.difference) == (2.0, 4.0, 2.0)
    assert math.isclose(d.standard_error, 1 / math.sqrt(3), rel_tol=1e-12), d
    assert paired_difference([4.0], [1.0]).standard_error is None, \
        "one pair has no standard error"
    with pytest.raises(ValueError):
        paired_difference([1.0, 2.0], [1.0])


def test_policies_pair_by_terrain_and_seed_only():
    runs = ([record("a", "lee2006", s, collisions=10 + s) for s in range(3)]
            + [record("a", "proposed", s, collisions=8 + s) for s in range(3)]
            + [record("a", "proposed", 7, collisions=100)])  # no lee2006 run with seed 7
    (row,) = compare_policies(runs, "lee2006")
    assert (row["policy"], row["against"], row["pairs"], row["unpaired"]) == \
        ("proposed", "lee2006", 3, 1), f"seed 7 has no partner and must be left out: {row}"
    c = row["metrics"]["collisions"]
    assert (c["before"], c["after"], c["difference"], c["standard_error"]) == (11, 9, -2, 0), c
    assert row["metrics"]["success"]["after"] == 100.0, "success is in percent"


def test_evaluations_pair_by_terrain_policy_and_seed_per_terrain():
    before = [record(t, "proposed", s, falls=0) for t in ("a", "b") for s in range(2)]
    after = [record(t, "proposed", s, falls=int(t == "b")) for t in ("a", "b") for s in range(2)]
    pooled = compare_evaluations(before, after)
    assert [r["pairs"] for r in pooled] == [4] and pooled[0]["terrain"] is None
    assert pooled[0]["metrics"]["success"]["difference"] == -50.0, pooled
    per = compare_evaluations(before, after, by_terrain=True)
    assert [(r["terrain"], r["metrics"]["falls"]["difference"]) for r in per] == \
        [("a", 0.0), ("b", 1.0)], per


def test_no_pairs_and_duplicates_are_bad_input():
    with pytest.raises(InputError, match="no run shares"):
        compare_evaluations([record(seed=0)], [record(seed=1)])
    with pytest.raises(InputError, match="second record"):
        compare_evaluations([record(), record()], [record()])
    with pytest.raises(InputError, match="--baseline"):
        compare_policies([record()], "lee2006")


def test_runs_csv_reads_back_what_evaluate_writes(tmp_path):
    runs = [record(seed=s, collisions=s) for s in range(3)]
    runs[1]["realtime_factor"] = None  # a wall time that rounds to 0
    write_runs_csv(runs, tmp_path / "runs.csv")
    assert read_runs_csv(tmp_path / "runs.csv") == runs
    assert load_records(tmp_path) == runs, "a folder with only runs.csv (as docs/results)"
    (tmp_path / "bad.csv").write_text("terrain,policy\nx,y\n")
    with pytest.raises(InputError, match="header"):
        read_runs_csv(tmp_path / "bad.csv")


def test_a_ladder_folder_compares_by_its_ladder_csv(tmp_path):
    # footdrake ladder writes ladder.csv (kind, height, terrain seed, then the record's
    # columns); compare reads a ladder's folder through it, the same records.
    from footdrake.experiment.evaluate import RunSpec
    from footdrake.experiment.ladder import LadderCell, write_ladder_csv

    recs = [record(terrain="mesa_6cm_s1100", seed=100, collisions=3),
            record(terrain="mesa_6cm_s1100", policy="nominal", seed=100, falls=1,
                   reached=False)]
    cells = [LadderCell("mesa", 0.06, 1100, RunSpec("x.json", r["terrain"], r["policy"],
                                                    r["seed"])) for r in recs]
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        write_ladder_csv(cells, recs, tmp_path / name / "ladder.csv")
    assert load_records(tmp_path / "a") == recs
    rows = compare_evaluations(load_records(tmp_path / "a"), load_records(tmp_path / "b"))
    assert [row["pairs"] for row in rows] == [1, 1], rows


def test_compare_command_prints_and_writes_json(tmp_path, capsys):
    runs = ([record("a", "lee2006", s, collisions=12) for s in range(4)]
            + [record("a", "proposed", s, collisions=6 + s % 2) for s in range(4)])
    (tmp_path / "runs.json").write_text(json.dumps(runs))
    out = tmp_path / "c.json"
    assert main(["compare", str(tmp_path), "--baseline", "lee2006", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "proposed against lee2006 (4 pairs)" in text and "-5.5 ± 0.3" in text, text
    doc = json.loads(out.read_text())
    assert doc["format"] == COMPARE_FORMAT and doc["rows"][0]["pairs"] == 4, doc


@pytest.mark.parametrize("args, field", [
    (["missing"], "--baseline"),                 # one evaluation needs a baseline
    (["A", "A", "--baseline", "lee2006"], "--baseline"),
    (["A", "A", "A"], "runs"),
    (["nowhere/runs.json", "--baseline", "x"], "no such file"),
    (["BAD", "--baseline", "lee2006"], "[0].collisions"),
])
def test_compare_command_refuses_bad_input_in_one_line(tmp_path, capsys, args, field):
    (tmp_path / "A.json").write_text(json.dumps([record()]))
    bad = record()
    bad["collisions"] = -1
    (tmp_path / "BAD.json").write_text(json.dumps([bad]))
    args = [str(tmp_path / f"{a}.json") if a in ("A", "BAD") else a for a in args]
    assert main(["compare", *args, "--json", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("footdrake: error: ") and field in err, err
    assert not (tmp_path / "out.json").exists(), "a refused comparison writes nothing"


def test_two_evaluations_are_labelled_by_their_folders(tmp_path):
    for d in ("old", "new"):
        (tmp_path / d).mkdir()
    assert run_labels(tmp_path / "old", tmp_path / "new") == ("old", "new")
    assert run_labels(tmp_path / "old" / "runs.json", tmp_path / "new" / "runs.csv") == \
        ("old", "new"), "a runs file stands for its folder"
    assert run_labels(tmp_path / "a.json", tmp_path / "b.json") == ("a", "b")
    assert run_labels(tmp_path / "old", tmp_path / "old") == ("before", "after"), \
        "the same name twice would not tell the columns apart"
