"""Configuration is typed dataclasses that Drake's yaml_load_typed reads; unknown keys fail."""

from pathlib import Path

import pytest
from pydrake.common.yaml import yaml_load_typed

from footdrake.errors import InputError
from footdrake.experts.oracle import OracleConfig
from footdrake.gait.crawl import CrawlConfig
from footdrake.io import config_from_yaml
from footdrake.learning.model import TrainConfig
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.reward import RewardWeights
from footdrake.sim.config import SimConfig
from footdrake.terrain.heightmap import PerceptionConfig


def test_sim_config_loads_from_yaml_with_nested_overrides():
    cfg = yaml_load_typed(schema=SimConfig, data="""
plant: {kp: 25.0}
crawl: {stride: 0.10, swing_duration: 0.28}
candidates: {grid_x: 11}
monitor: {max_tilt_deg: 40.0}
""")
    assert cfg.plant.kp == 25.0 and cfg.plant.time_step == 0.002, "unset keys keep defaults"
    assert cfg.crawl.stride == 0.10 and cfg.crawl.swing_duration == 0.28
    assert cfg.candidates.grid_x == 11 and cfg.monitor.max_tilt_deg == 40.0


def test_unknown_keys_fail():
    with pytest.raises(RuntimeError, match="stridee"):
        yaml_load_typed(schema=SimConfig, data="crawl: {stridee: 0.1}")
    with pytest.raises(RuntimeError, match="gama"):
        yaml_load_typed(schema=TrainConfig, data="gama: 0.5")


def test_check_ranges_closed_and_open_bounds_and_nan():
    from footdrake.errors import ConfigRangeError, check_ranges

    class C:
        a, b = 0.0, 1.0

    check_ranges(C, {"a": (0, 1), "b": (0, 1)})  # both closed bounds admit their ends
    with pytest.raises(ConfigRangeError) as e:
        check_ranges(C, {"a": (0, 1, "open")})
    assert e.value.field == "a" and "(0, 1]" in e.value.message, e.value
    C.b = float("nan")
    with pytest.raises(ConfigRangeError, match="got nan"):
        check_ranges(C, {"b": (None, None)})


def test_configs_check_their_ranges_where_they_are_made():
    from footdrake.errors import ConfigRangeError

    for make, field in [(lambda: CrawlConfig(stride=0.0), "stride"),
                        (lambda: CandidateConfig(grid_y=100), "grid_y"),
                        (lambda: PerceptionConfig(resolution=0.001), "resolution"),
                        (lambda: RewardWeights(fall_margin=0.0), "fall_margin"),
                        (lambda: OracleConfig(nominal_scale=0.0), "nominal_scale"),
                        (lambda: OracleConfig(w_edge=-1.0), "w_edge"),
                        (lambda: OracleConfig(branching=[8, 0]), "branching"),
                        (lambda: OracleConfig(branching=[]), "branching")]:
        with pytest.raises(ConfigRangeError) as e:
            make()
        assert e.value.field == field, f"named {e.value.field!r}, not {field!r}"
    # The recovery loop drops the stability margin to zero: that must stay allowed.
    assert CrawlConfig(stability_margin=0.0).stability_margin == 0.0


def test_check_config_catches_values_yaml_set_after_construction():
    from footdrake.errors import ConfigRangeError, check_config

    sim = yaml_load_typed(schema=SimConfig, data="crawl: {stride: -1.0}")
    with pytest.raises(ConfigRangeError) as e:
        check_config(sim)
    assert e.value.field == "crawl.stride", f"named {e.value.field!r}"
    check_config(SimConfig())  # the defaults pass
    for data, field in [("plant: {kp: -1.0}", "plant.kp"), ("ik_solver: ipopt", "ik_solver"),
                        ("monitor: {off_force: 5.0}", "monitor.off_force"),
                        ("start: {yaw_jitter_deg: 1000.0}", "start.yaw_jitter_deg")]:
        with pytest.raises(ConfigRangeError) as e:
            check_config(yaml_load_typed(schema=SimConfig, data=data))
        assert e.value.field == field, f"{data}: named {e.value.field!r}"
    train = yaml_load_typed(schema=TrainConfig, data="reward: {fall: -1.0}\ngamma: 0.5")
    with pytest.raises(ConfigRangeError, match="reward.fall"):
        check_config(train)


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("cls, name", [(SimConfig, "sim_config.yaml"),
                                       (TrainConfig, "train_config.yaml")])
def test_example_config_files_hold_the_defaults(cls, name):
    path = EXAMPLES / name
    assert config_from_yaml(cls, path) == cls(), f"{name} has drifted from {cls.__name__}()"
    assert yaml_load_typed(schema=cls, filename=str(path)) == cls(), \
        f"Drake's yaml_load_typed reads {name} differently"


def test_config_from_yaml_reads_what_yaml_load_typed_reads(tmp_path):
    text = ("plant: {kp: 2.5e1, contact_model: hydroelastic_with_fallback}\n"
            "crawl:\n  stride: 0.10\n  swing_duration: 1e-1\ncandidates: {grid_x: 11}\n"
            "ik_solver: snopt\n")
    path = tmp_path / "sim.yaml"
    path.write_text(text)
    ours = config_from_yaml(SimConfig, path)
    assert ours == yaml_load_typed(schema=SimConfig, data=text), "differs from Drake's reading"
    assert (ours.plant.kp, ours.crawl.swing_duration, ours.candidates.grid_x) == (25.0, 0.1, 11)
    assert isinstance(ours.crawl.swing_duration, float), "'1e-1' (YAML text) read as a float"
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing set\n")
    assert config_from_yaml(SimConfig, empty) == SimConfig(), "an empty file is the defaults"


@pytest.mark.parametrize("text, field, what", [
    ("crawl: {strid: 0.1}", "crawl.strid", "unknown key"),
    ("gait: {}", "gait", "unknown key"),
    ("crawl: {stride: abc}", "crawl.stride", "expected a number"),
    ("crawl: {stride: .nan}", "crawl.stride", "must be finite"),
    ("crawl: {stride: 1e400}", "crawl.stride", "must be finite"),
    ("crawl: {stride: -1}", "crawl.stride", "must be in (0, 0.5]"),
    ("crawl: [1, 2]", "crawl", "expected an object"),
    ("candidates: {grid_x: 2.5}", "candidates.grid_x", "expected an integer"),
    ("candidates: {grid_x: true}", "candidates.grid_x", "expected an integer"),
    ("ik_solver: 3", "ik_solver", "expected a string"),
    ("ik_solver: ipopt", "ik_solver", "must be one of"),
    ("ik_fallback: freeze", "ik_fallback", "must be one of"),
    ("plant: {discrete_contact_approximation: tamsi}", "plant.discrete_contact_approximation",
     "must be one of"),
    ("plant: {contact_model: hydroelastic}", "plant.contact_model", "must be one of"),
    ("monitor: {on_force: 0.1}", "monitor.off_force", "must be <= on_force"),
    ("- 1", "(top level)", "expected an object"),
    ("crawl:\n  stride: 0.1\n bad", "line 3, column 2", "not valid YAML"),
    ("1: 2", "(top level)", "keys must be names"),
    ("crawl: {stride: 2024-01-01}", "crawl.stride", "expected a number"),
])
def test_config_from_yaml_bad_files_name_the_file_and_field(tmp_path, text, field, what):
    path = tmp_path / "sim.yaml"
    path.write_text(text + "\n")
    with pytest.raises(InputError) as e:
        config_from_yaml(SimConfig, path)
    assert (e.value.source, e.value.field) == (str(path), field), e.value
    assert what in e.value.message, e.value
    assert "\n" not in str(e.value), "one line"


def test_train_config_from_yaml_checks_its_sections_and_solver(tmp_path):
    path = tmp_path / "train.yaml"
    path.write_text("reward: {fall: -1}\n")
    with pytest.raises(InputError, match="reward.fall: must be in"):
        config_from_yaml(TrainConfig, path)
    path.write_text("solver: gurobi\n")
    with pytest.raises(InputError, match="solver: must be one of 'clarabel', 'osqp'"):
        config_from_yaml(TrainConfig, path)
    path.write_text("alpha: 1e-2\nreward: {edge_clearance: 0.03}\n")
    cfg = config_from_yaml(TrainConfig, path)
    assert (cfg.alpha, cfg.reward.edge_clearance) == (0.01, 0.03)
    with pytest.raises(InputError, match="file: no such file"):
        config_from_yaml(TrainConfig, tmp_path / "missing.yaml")
