"""Configuration is typed dataclasses that Drake's yaml_load_typed reads; unknown keys fail."""

import pytest
from pydrake.common.yaml import yaml_load_typed

from footdrake.gait.crawl import CrawlConfig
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
                        (lambda: RewardWeights(fall_margin=0.0), "fall_margin")]:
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
