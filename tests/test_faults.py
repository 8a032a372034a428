"""Faults as configuration (sim/faults.py, sim/fault_systems.py): each one reaches the
plant or the map, and none is there by default."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from footdrake.errors import ConfigRangeError
from footdrake.sim.config import PlantConfig, SimConfig
from footdrake.sim.faults import FaultConfig, biased, leg_gain_scale, push_active
from footdrake.terrain.builtin import get_builtin


def test_the_defaults_are_no_fault():
    f = FaultConfig()
    assert f.payload_mass == 0 and f.leg_gain_scale == [1.0] * 4 and f.perception_bias == 0
    assert not f.pushes and not push_active(6.0, f)


@pytest.mark.parametrize("changes, field", [
    ({"payload_offset": [0.0, 0.0]}, "payload_offset"),
    ({"leg_gain_scale": [1.0, 1.0, -0.5, 1.0]}, "leg_gain_scale"),
    ({"push_force": [0.0, 500.0, 0.0]}, "push_force"),
    ({"push_period": 0.1, "push_duration": 0.2}, "push_duration"),
    ({"payload_mass": -1.0}, "payload_mass")])
def test_bad_faults_name_their_field(changes, field):
    with pytest.raises(ConfigRangeError) as err:
        FaultConfig(**changes)
    assert err.value.field == field


def test_pushes_act_for_their_duration_every_period():
    f = FaultConfig(push_force=[0.0, 5.0, 0.0], push_period=5.0, push_duration=0.2,
                    push_start=5.0)
    acts = [t for t in np.arange(0.0, 16.0, 0.05) if push_active(float(t), f)]
    assert np.allclose(acts, [5.0, 5.05, 5.1, 5.15, 10.0, 10.05, 10.1, 10.15, 15.0, 15.05,
                              15.1, 15.15]), acts


def test_perception_bias_shifts_every_cell_and_weak_legs_name_theirs():
    hm = SimConfig().perception.perceive(get_builtin("terrain1"), 0)
    shifted = biased(hm, FaultConfig(perception_bias=0.01))
    assert np.allclose(shifted.heights - hm.heights, 0.01) and shifted.origin is hm.origin
    assert biased(hm, FaultConfig()) is hm
    f = FaultConfig(leg_gain_scale=[0.5, 1.0, 1.0, 2.0])
    assert [leg_gain_scale(f, j) for j in ("LF_knee", "RF_hip_roll", "RH_hip_pitch")] == \
        [0.5, 1.0, 2.0]


def test_payload_gains_and_friction_reach_the_plant():
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from footdrake.sim.diagram import AddQuadruped
    from footdrake.terrain.scene import AddTerrain

    def build(faults, friction=1.0):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.002)
        ids = AddTerrain(plant, get_builtin("flat"), friction)
        model = AddQuadruped(plant, PlantConfig(), faults)
        plant.Finalize()
        return plant, scene_graph, model, ids

    plant, _, model, _ = build(FaultConfig())
    plain_mass = plant.CalcTotalMass(plant.CreateDefaultContext(), [model])
    plant, scene_graph, model, ids = build(
        FaultConfig(payload_mass=0.9, leg_gain_scale=[0.5, 1, 1, 1]), friction=0.4)
    mass = plant.CalcTotalMass(plant.CreateDefaultContext(), [model])
    assert mass == pytest.approx(plain_mass + 0.9, abs=1e-9), "the payload adds its mass"
    gains = {plant.get_joint_actuator(i).joint().name():
             plant.get_joint_actuator(i).get_controller_gains().p
             for i in plant.GetJointActuatorIndices()}
    kp = PlantConfig().kp
    assert gains["LF_knee"] == pytest.approx(0.5 * kp) and gains["RH_knee"] == pytest.approx(kp)
    mu = scene_graph.model_inspector().GetProximityProperties(ids[0]).GetProperty(
        "material", "coulomb_friction").static_friction()
    assert 2 * 1.0 * mu / (1.0 + mu) == pytest.approx(0.4), "robot-terrain friction is 0.4"


@pytest.mark.integration
def test_a_push_moves_a_standing_robot_and_a_payload_lowers_it(stand):
    base = SimConfig()
    walk, ctx, _ = stand(base, 1.0)
    body = walk.plant.GetBodyByName("body")
    p0 = walk.plant.EvalBodyPoseInWorld(ctx, body).translation()
    push = dataclasses.replace(base, faults=FaultConfig(push_force=[0.0, 20.0, 0.0],
                                                        push_start=0.5, push_period=5.0,
                                                        push_duration=0.2))
    walk, ctx, _ = stand(push, 1.0)
    p1 = walk.plant.EvalBodyPoseInWorld(ctx, walk.plant.GetBodyByName("body")).translation()
    assert p1[1] - p0[1] > 0.001, f"a 20 N push along +y moved the body {p1 - p0} m"
    heavy = dataclasses.replace(base, faults=FaultConfig(payload_mass=1.8))
    walk, ctx, _ = stand(heavy, 1.0)
    p2 = walk.plant.EvalBodyPoseInWorld(ctx, walk.plant.GetBodyByName("body")).translation()
    assert p0[2] - p2[2] > 0.0005, f"twice the body's mass sagged {1e3 * (p0[2] - p2[2]):.2f} mm"
