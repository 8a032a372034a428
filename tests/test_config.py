"""Configuration is typed dataclasses that Drake's yaml_load_typed reads; unknown keys fail."""

import pytest
from pydrake.common.yaml import yaml_load_typed

from footdrake.learning.model import TrainConfig
from footdrake.sim.config import SimConfig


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
