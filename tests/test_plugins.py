"""Your own policy: plugin policies named MODULE:FACTORY or FILE.py:FACTORY, from the
registry to a walk in the simulator and an evaluation on the command line."""

import dataclasses
import json
import pickle
import textwrap
from pathlib import Path

import numpy as np
import pytest

from footdrake.errors import InputError
from footdrake.planning.policy import NominalPolicy
from footdrake.planning.registry import (
    check_policy,
    make_policy,
    plugin_factory,
    policy_label,
    policy_source_sha256,
)
from footdrake.sim.config import SimConfig

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "edge_avoiding_policy.py"

COUNTING = textwrap.dedent('''
    import numpy as np


    class Counting:
        """Nominal choice; counts its calls and keeps what the factory was given."""

        name = "counting"
        calls = 0
        prepared = 0

        def __init__(self, model_path=None, sim=None):
            self.model_path, self.sim = model_path, sim

        def prepare(self, height_map):
            Counting.prepared += 1

        def choose(self, state, candidates, height_map, goal_xy):
            Counting.calls += 1
            return candidates.nominal_index


    def anything(**kw):
        obj = Counting()
        obj.kw = kw
        return obj


    def not_a_policy():
        return 42


    def refusing(model_path=None):
        raise FileNotFoundError(f"no model at {model_path}")


    class Returning:
        """Returns the same thing for every decision (a plugin bug when it is no index)."""

        def __init__(self, value):
            self.value = value

        def choose(self, state, candidates, height_map, goal_xy):
            return self.value


    def minus_one():
        return Returning(-1)


    def numpy_index():
        return Returning(np.int64(0))


    class ShortScores(Returning):
        def scores(self, state, candidates, height_map, goal_xy):
            return [0.0, 1.0]


    def short_scores():
        return ShortScores(0)
''')


@pytest.fixture
def plugin_file(tmp_path):
    path = tmp_path / "my_policies.py"
    path.write_text(COUNTING)
    return path


def test_builtin_names_and_both_plugin_forms_are_accepted(plugin_file):
    for name in ("nominal", "proposed", "expert"):
        check_policy(name)
    check_policy(f"{plugin_file}:Counting")
    check_policy("footdrake.planning.policy:NominalPolicy")
    policy = make_policy("footdrake.planning.policy:NominalPolicy", None, None, SimConfig())
    assert isinstance(policy, NominalPolicy), "MODULE:FACTORY builds the factory's policy"


def test_the_factory_gets_the_keywords_it_takes(plugin_file):
    sim = SimConfig()
    p = make_policy(f"{plugin_file}:Counting", None, "m.json", sim)
    assert (p.model_path, p.sim) == ("m.json", sim)
    p = make_policy(f"{plugin_file}:anything", None, None, sim)
    assert p.kw == {"model_path": None, "sim": sim}, "a **kwargs factory gets both"
    p = make_policy(str(EXAMPLE) + ":EdgeAvoidingPolicy", None, "m.json", sim)
    assert p.clearance == 0.03, "a factory taking neither is called bare"
    assert plugin_factory(f"{plugin_file}:Counting") is plugin_factory(
        f"{plugin_file}:Counting"), "one file is loaded once"


@pytest.mark.parametrize("spec, words", [
    ("nope", "unknown policy"),
    ("missing_file.py:Make", "no such file"),
    ("footdrake.planning.policy:Nope", "no callable 'Nope'"),
    ("no_such_module_xyz:Make", "cannot import no_such_module_xyz"),
    ("x:1bad", "MODULE:FACTORY"),
])
def test_bad_policy_names_are_input_errors(spec, words):
    with pytest.raises(InputError) as e:
        check_policy(spec, "--policies")
    assert e.value.source == "--policies" and e.value.field == spec and words in str(e.value)


def test_a_broken_plugin_file_or_factory_is_an_input_error(tmp_path, plugin_file):
    broken = tmp_path / "broken.py"
    broken.write_text("def f(:\n")
    with pytest.raises(InputError, match="cannot load .*SyntaxError"):
        check_policy(f"{broken}:f")
    with pytest.raises(InputError, match="has no choose"):
        make_policy(f"{plugin_file}:not_a_policy", None, None, SimConfig())
    with pytest.raises(InputError, match="factory raised FileNotFoundError: no model at m.json"):
        make_policy(f"{plugin_file}:refusing", None, "m.json", SimConfig())


def test_labels_and_source_hashes(plugin_file):
    assert policy_label("lee2006") == "lee2006"
    assert policy_label("examples/edge_avoiding_policy.py:EdgeAvoidingPolicy") == \
        "edge_avoiding_policy.EdgeAvoidingPolicy"
    assert policy_label("pkg.sub.mod:Make") == "mod.Make"
    assert policy_source_sha256("proposed") is None
    before = policy_source_sha256(f"{plugin_file}:Counting")
    plugin_file.write_text(COUNTING + "\n# edited\n")
    assert policy_source_sha256(f"{plugin_file}:Counting") != before, \
        "an edited plugin must hash differently (evaluate refuses to mix its runs)"


@pytest.mark.integration
def test_a_plugin_decides_every_step_of_a_walk(plugin_file):
    from footdrake.sim.walk import WalkConfig, simulate_walk

    spec = f"{plugin_file}:Counting"
    out = simulate_walk(WalkConfig(terrain="flat", policy=spec, max_sim_time=2.0))
    counting = plugin_factory(spec)
    assert out.record["policy"] == spec
    assert counting.prepared == 1, "the planner prepares its policy once for its map"
    assert counting.calls == len(out.decision_latencies_s) > 0, \
        "every decision of the walk must come from the plugin"


def test_candidate_index_accepts_integers_in_range_only():
    from footdrake.planning.policy import PolicyChoiceError, candidate_index

    assert candidate_index(np.int64(3), 135) == 3 and candidate_index(134, 135) == 134
    for bad in (-1, 135, 2.5, "7", True, None, np.float64(1.0)):
        with pytest.raises(PolicyChoiceError, match="0-134"):
            candidate_index(bad, 135)
    with pytest.raises(PolicyChoiceError) as raised:
        candidate_index(-1, 135)
    e = pickle.loads(pickle.dumps(raised.value))
    assert str(e) == "choose() returned -1; a candidate index is an integer in 0-134", \
        "the error must survive the trip back from an evaluation's worker process"


@pytest.mark.integration
def test_a_plugin_returning_no_index_ends_the_walk_naming_it(plugin_file):
    from footdrake.sim.walk import WalkConfig, simulate_walk

    # -1 would silently take the last candidate; the walk must stop at the first decision.
    with pytest.raises(InputError) as e:
        simulate_walk(WalkConfig(terrain="flat", policy=f"{plugin_file}:minus_one",
                                 max_sim_time=2.0))
    assert (e.value.source, e.value.field) == (str(plugin_file), "minus_one: choose()"), e.value
    assert "returned -1" in e.value.message, e.value
    out = simulate_walk(WalkConfig(terrain="flat", policy=f"{plugin_file}:numpy_index",
                                   max_sim_time=1.0))
    assert out.record["footholds"] >= 0, "a numpy integer is an index like any other"


@pytest.mark.integration
def test_cli_reports_a_bad_choice_in_exactly_one_line(run_cli, plugin_file):
    # No --no-progress: stderr is a pipe here, so no progress bar may precede the error.
    p = run_cli("walk", "--terrain", "flat", "--policy", f"{plugin_file}:minus_one",
                "--max-sim-time", "2")
    assert p.returncode == 2, p.stderr[-2000:]
    assert p.stderr.splitlines() == [
        f"footdrake: error: {plugin_file}: minus_one: choose(): returned -1; a candidate "
        "index is an integer in 0-134"], repr(p.stderr[-2000:])
    assert p.stdout == "", "no record is printed for a run that failed"


@pytest.mark.integration
def test_cli_reports_bad_scores_of_a_recorded_walk_in_one_line(run_cli, plugin_file, tmp_path):
    # A recording colours the candidates by the policy's scores(): two numbers for 135
    # candidates is the plugin's broken contract, said in one line, with no file left.
    html = tmp_path / "w.html"
    p = run_cli("walk", "--terrain", "flat", "--policy", f"{plugin_file}:short_scores",
                "--max-sim-time", "1", "--html", html)
    assert p.returncode == 2, p.stderr[-2000:]
    assert p.stderr.splitlines() == [
        f"footdrake: error: {plugin_file}: short_scores: scores(): returned 2 values; "
        "expected 135, one per candidate"], repr(p.stderr[-2000:])
    assert not html.exists(), "no recording is left behind by a run that failed"


@pytest.mark.integration
def test_cli_walk_and_evaluate_with_the_example_plugin(run_cli, tmp_path):
    spec = f"{EXAMPLE}:EdgeAvoidingPolicy"
    p = run_cli("walk", "--terrain", "flat", "--policy", spec, "--max-sim-time", "1.5",
                "--no-progress", "--json", tmp_path / "w.json")
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads((tmp_path / "w.json").read_text())["policy"] == spec
    p = run_cli("walk", "--policy", "missing_file.py:Make")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "missing_file.py" in p.stderr
    out = tmp_path / "ev"
    p = run_cli("evaluate", "--terrains", "flat", "--policies", spec, "nominal", "--runs", "1",
                "--max-sim-time", "1.0", "--jobs", "2", "--no-progress", "--out", out)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [r["policy"] for r in rows] == [spec, "nominal"]
    assert (out / "runs" / "flat__edge_avoiding_policy.EdgeAvoidingPolicy__seed0.json").is_file()
    record = json.loads((out / "runs.json").read_text())[0]
    assert record["policy"] == spec and record["footholds"] > 0
    assert "| edge_avoiding_policy.EdgeAvoidingPolicy | nominal |" in \
        (out / "tables.md").read_text(), "a plugin's column is headed stem.FACTORY"


def test_evaluate_refuses_two_plugins_with_one_file_name(tmp_path):
    from footdrake.experiment.evaluate import plan_runs

    specs = []
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "my_policies.py").write_text(COUNTING)
        specs.append(f"{tmp_path / folder / 'my_policies.py'}:Counting")
    assert [s.name for s in plan_runs(["flat"], specs[:1], 1, 0)] == \
        ["flat__my_policies.Counting__seed0"]
    with pytest.raises(InputError, match="same file name"):
        plan_runs(["flat"], specs, 1, 0)


def test_dead_end_veto_example_skips_a_first_choice_that_leads_nowhere(monkeypatch):
    # The example ranks as eq. 4 does and takes the first candidate after which the next
    # leg still has a reachable foothold: made to see a dead end after the value policy's
    # own choice, it must take the runner-up; seeing none, the value policy's choice.
    from footdrake.planning.candidates import make_candidates
    from footdrake.planning.transition import initial_state
    from footdrake.sim.diagram import standing_pose
    from footdrake.terrain.builtin import get_builtin

    sim, terrain = SimConfig(), get_builtin("train_stairs_0")
    veto = plugin_factory(str(EXAMPLE.with_name("dead_end_veto_policy.py")) + ":Proposed",
                          "--policy")(sim=sim)
    hm = sim.perception.perceive(terrain, 0)
    pose = standing_pose(terrain, np.asarray(terrain.start, float), 0.0, sim)
    state = initial_state(pose.p_WF, 0.0, sim.crawl, 0)
    cands = make_candidates(state, hm, sim.crawl, sim.candidates)
    goal = np.asarray(terrain.goal, float)
    scores = veto.value_policy.scores(state, cands, hm, goal)
    ok = np.flatnonzero(cands.reachable)
    first, second = ok[np.argsort(-scores[ok], kind="stable")][:2]
    assert veto.choose(state, cands, hm, goal) == first == veto.value_policy.choose(
        state, cands, hm, goal), "no dead end ahead: the value policy's own choice"

    module = __import__("sys").modules[type(veto).__module__]
    real = module.candidates_for_some_leg

    def dead_end_after_first(feet, yaw, leg, problem):
        s, c = real(feet, yaw, leg, problem)
        if np.allclose(feet, cands.next_states[int(first)].p_WF):
            c = dataclasses.replace(c, reachable=np.zeros_like(c.reachable))
        return s, c

    monkeypatch.setattr(module, "candidates_for_some_leg", dead_end_after_first)
    assert veto.choose(state, cands, hm, goal) == second, "the dead end was not skipped"
    assert veto.vetoed == 1
