"""The walking diagram: one factory (MakeWalkDiagram) built from AddX helpers.

    terrain ─► plant geometry          height map ─► FootholdPlanner ─► CrawlGait
    CrawlGait ─► FootIK ─► plant desired state (built-in PD actuators)
    plant contact results + body poses ─► ContactMonitor ◄─ CrawlGait contact_allowed
    SceneGraph ─► MeshcatVisualizer (optional recording)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import DiagramBuilder

from footdrake.control.ik_system import AddFootIK, FootIK, set_joint_command
from footdrake.gait.crawl import CRAWL_ORDER, body_pose_for_step, standing_feet_xy
from footdrake.gait.gait_system import CrawlGait
from footdrake.monitor.contact_monitor import ContactMonitor
from footdrake.planning.planner_system import FootholdPlanner
from footdrake.planning.policy import FootholdPolicy
from footdrake.planning.step_planner import PlannerState, PlanningProblem, standing_plan
from footdrake.robot.kinematics import feet_in_body, rpy_to_matrix
from footdrake.robot.model import (
    BODY_NAME,
    BODY_SIZE,
    JOINT_NAMES,
    body_bottom_points,
    legs_inverse_kinematics,
    urdf_path,
)
from footdrake.sim.config import PlantConfig, SimConfig
from footdrake.sim.fault_systems import AddBodyPush, add_payload
from footdrake.sim.faults import FaultConfig, leg_gain_scale
from footdrake.terrain.heightmap import HeightMap
from footdrake.terrain.scene import AddTerrain
from footdrake.terrain.terrain import Terrain


def AddWalkPlant(builder, config: PlantConfig):
    """Adds the walk's MultibodyPlant and SceneGraph (``config``'s time step and contact
    model) to ``builder``; returns (plant, scene_graph).

    The plant's output ports are computed from its current state, not sampled at each step
    (``use_sampled_output_ports=False``): with samples, every plant step is an unrestricted
    update, after which Drake's Simulator asks every system for its witness functions, a
    call into Python for each Python system of the diagram.  That cost about 11 us a plant
    step for the first Python system (docs/performance.md).  The dynamics are the same; the
    contact results a system reads at time t are then those of the step from t, where the
    samples held those of the step to t."""
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=config.time_step,
                             discrete_contact_approximation=config.discrete_contact_approximation,
                             contact_model=config.contact_model,
                             use_sampled_output_ports=False), builder)
    plant.set_name("plant")
    return plant, scene_graph


def AddQuadruped(plant, config: PlantConfig, faults: FaultConfig | None = None):
    """Adds models/quadruped.urdf with PD gains on every actuator, and the payload and weak
    legs of ``faults`` if any; returns the model."""
    faults = faults or FaultConfig()
    (model,) = Parser(plant).AddModels(str(urdf_path()))
    # Gains must be set before Finalize, iterating all actuators (DESIGN.md section 6).
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        k = leg_gain_scale(faults, actuator.joint().name())
        actuator.set_controller_gains(PdControllerGains(p=k * config.kp, d=k * config.kd))
    add_payload(plant, model, faults)
    return model


@dataclass(frozen=True)
class StandingPose:
    """A standing configuration: body pose, footholds and the joint angles between them."""

    p_WB: np.ndarray
    rpy_WB: np.ndarray
    p_WF: np.ndarray
    q_joints: np.ndarray  # (12,) JOINT_NAMES order


def standing_pose(terrain: Terrain, xy: np.ndarray, yaw: float, config: SimConfig) -> StandingPose:
    """The standing pose at ``xy`` facing ``yaw``: feet on the true terrain under the
    standing stance, body where the gait wants it before the first swing."""
    feet_xy = standing_feet_xy(np.asarray(xy, float), yaw, config.crawl)
    p_WF = np.concatenate([feet_xy, terrain.height_at(feet_xy)[:, None]], -1)
    p_step, rpy = body_pose_for_step(p_WF, CRAWL_ORDER[0], yaw, config.crawl)
    # Stand centred over the feet (no shift yet); the first step shifts the body.
    p_WB = np.concatenate([p_WF[:, :2].mean(0), [p_step[2]]])
    q, _ = legs_inverse_kinematics(feet_in_body(p_WF, p_WB, rpy))
    return StandingPose(p_WB, rpy, p_WF, q.reshape(12))


REPLACE_CLEARANCE = 0.02
"""How far around its footprint a re-placed body box must be clear of the terrain [m]:
a body flush against a wall's face touches it."""

# The body box's bottom face grown by REPLACE_CLEARANCE on every side, sampled every
# centimetre, in the body frame.
_BODY_BOTTOM_B = body_bottom_points(
    *(int(round((BODY_SIZE[i] + 2 * REPLACE_CLEARANCE) / 0.01)) + 1 for i in range(2)),
    grow=REPLACE_CLEARANCE)


def body_clear_of_terrain(terrain: Terrain, pose: StandingPose) -> bool:
    """Whether the body box of ``pose`` is clear of the true terrain: every point of its
    bottom face, grown by REPLACE_CLEARANCE and sampled every centimetre, above the
    terrain under it.  A box the body would stand in or against (a wall it walked into)
    covers some of them."""
    p_W = pose.p_WB + _BODY_BOTTOM_B @ rpy_to_matrix(pose.rpy_WB).T
    return bool((p_W[:, 2] > terrain.height_at(p_W[:, :2])).all())


REPLACE_BACKOFF = 0.30
"""The farthest a re-placed robot is moved back to clear its body of the terrain [m]."""


def replacement_pose(terrain: Terrain, xy: np.ndarray, yaw: float,
                     config: SimConfig) -> StandingPose:
    """Where a fallen or stuck robot is re-placed: standing at ``xy`` facing ``yaw``
    (DESIGN.md section 5), or, where its body box would stand in the terrain there (it
    walked into an obstacle too high to step over), as little behind ``xy`` as clears it,
    in 1 cm steps up to REPLACE_BACKOFF.  Re-placed into the obstacle, the body would
    touch it at once and count a new fall every check of the run loop."""
    xy = np.asarray(xy, float)
    here = standing_pose(terrain, xy, yaw, config)
    back = -np.array([np.cos(yaw), np.sin(yaw)])
    for k in range(int(round(REPLACE_BACKOFF / 0.01)) + 1):
        pose = here if k == 0 else standing_pose(terrain, xy + 0.01 * k * back, yaw, config)
        if body_clear_of_terrain(terrain, pose):
            return pose
    return here  # no clear spot behind: where it was


def set_walk_pose(walk, root_context, pose: StandingPose) -> None:
    """Puts the robot in ``pose`` at rest and makes the joint command hold it."""
    set_robot_pose(walk.plant, walk.plant.GetMyMutableContextFromRoot(root_context), walk.model,
                   pose)
    set_joint_command(walk.joint_command.GetMyMutableContextFromRoot(root_context),
                      pose.q_joints)
    walk.ik.reset(walk.ik.GetMyMutableContextFromRoot(root_context))


def set_robot_pose(plant, plant_context, model, pose: StandingPose) -> None:
    """Puts the robot in ``pose`` at rest."""
    body = plant.GetBodyByName(BODY_NAME, model)
    plant.SetFreeBodyPose(plant_context, body,
                          RigidTransform(RollPitchYaw(pose.rpy_WB), pose.p_WB))
    for name, angle in zip(JOINT_NAMES, pose.q_joints, strict=True):
        plant.GetJointByName(name, model).set_angle(plant_context, float(angle))
    plant.SetVelocities(plant_context, model, np.zeros(plant.num_velocities(model)))


@dataclass
class WalkDiagram:
    """The built diagram and handles to its systems."""

    diagram: object
    plant: object
    scene_graph: object
    model: object
    planner: FootholdPlanner
    gait: CrawlGait
    ik: FootIK
    joint_command: object  # the DiscreteTimeIntegrator holding the PD's desired positions
    monitor: ContactMonitor
    visualizer: object | None
    terrain: Terrain
    config: SimConfig

    def initial_planner_state(self, pose: StandingPose, t: float, duration: float) -> PlannerState:
        return PlannerState(standing_plan(pose.p_WF, pose.p_WB, pose.rpy_WB, t, duration))


_PYDRAKE_PEERS = "_pydrake_internal_ref_cycle_peers"
"""Where pydrake (1.51) keeps the Python references that tie a diagram, its builder and its
systems together (bindings/pydrake/common/ref_cycle_pybind)."""


def release_walk_diagram(walk: WalkDiagram) -> None:
    """Frees a finished walk's diagram, which pydrake would otherwise keep for good.

    A Python LeafSystem's callbacks are bound methods held by its own C++ part, a cycle the
    garbage collector cannot see, and pydrake ties every system of a diagram to the diagram
    and its builder: so a diagram with a Python system is never freed (drake issues #22515
    and #23161), about 4.4 MB a walk here, which a worker running hundreds of walks would
    accumulate (joblib's workers were restarted for it, with a warning).  This drops the
    diagram's and its systems' pydrake ties and empties footdrake's Python systems, after
    which the diagram, its plant and its scene graph are freed once nothing else holds
    them; the emptied Python systems stay behind (about 0.45 MB a walk in all).  The walk's
    systems must not be used afterwards.  tests/test_walk.py checks that the plant is
    freed, so a pydrake that changes this bookkeeping is noticed."""
    for system in [walk.diagram, *walk.diagram.GetSystems()]:
        attributes = getattr(system, "__dict__", {})
        if type(system).__module__.startswith("footdrake."):
            attributes.clear()  # one of ours: its ports, solver, policy and map too
        elif _PYDRAKE_PEERS in attributes:
            attributes[_PYDRAKE_PEERS].clear()


def MakeWalkDiagram(config: SimConfig, terrain: Terrain, policy: FootholdPolicy,
                    height_map: HeightMap, goal_xy: np.ndarray, pose: StandingPose,
                    meshcat=None) -> WalkDiagram:
    """Builds the closed-loop walking diagram for one run.

    Args:
      config: plant, gait, candidate, perception and monitor settings.
      terrain: the true terrain (becomes plant geometry).
      policy: the foothold policy the planner asks.
      height_map: the perceived terrain, all the planner knows.
      goal_xy: where the robot walks to.
      pose: the initial standing pose (the planner starts from its footholds).
      meshcat: if given, a MeshcatVisualizer is added (for recordings).
    """
    builder = DiagramBuilder()
    pc = config.plant
    plant, scene_graph = AddWalkPlant(builder, pc)
    terrain_ids = AddTerrain(plant, terrain, pc.friction)
    model = AddQuadruped(plant, pc, config.faults)
    plant.Finalize()
    AddBodyPush(builder, plant, model, config.faults)
    problem = PlanningProblem.for_walk(config, height_map, goal_xy)
    planner = builder.AddNamedSystem(
        "foothold_planner",
        FootholdPlanner(plant, model, policy, problem,
                        PlannerState(standing_plan(pose.p_WF, pose.p_WB, pose.rpy_WB, 0.0,
                                                   config.settle_time)),
                        period=config.crawl.step_duration, offset=config.settle_time,
                        liftoff=config.liftoff))
    gait = builder.AddNamedSystem("crawl_gait",
                                  CrawlGait(config.crawl, knot_period=config.ik_period))
    ik, hold, desired_state = AddFootIK(builder, config.ik_period, pc.time_step,
                                        config.ik_solver, config.ik_fallback)
    monitor = builder.AddNamedSystem(
        "contact_monitor", ContactMonitor(plant, scene_graph, model, terrain_ids, config.monitor))
    builder.Connect(plant.get_body_poses_output_port(), planner.body_poses_input)
    builder.Connect(planner.step_plan_output, gait.step_plan_input)
    builder.Connect(gait.knot_targets_output, ik.knot_targets_input)
    builder.Connect(desired_state, plant.get_desired_state_input_port(model))
    builder.Connect(plant.get_contact_results_output_port(), monitor.contact_results_input)
    builder.Connect(plant.get_state_output_port(), monitor.plant_state_input)
    builder.Connect(gait.contact_allowed_output, monitor.contact_allowed_input)
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    diagram = builder.Build()
    diagram.set_name("footdrake_walk")
    return WalkDiagram(diagram, plant, scene_graph, model, planner, gait, ik, hold, monitor,
                       visualizer, terrain, config)
