"""``footdrake terrain list | export NAME --out FILE | show NAME|FILE --html FILE``."""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np

from footdrake.errors import InputError
from footdrake.io import atomic_write_text
from footdrake.terrain.builtin import (
    builtin_kind,
    builtin_names,
    get_builtin,
    resolve_terrain,
    terrain_summary,
)
from footdrake.terrain.io import save_terrain
from footdrake.terrain.terrain import Terrain


def run_terrain_command(args) -> int:
    """Runs ``footdrake terrain ...`` for the parsed arguments; returns the exit status."""
    if args.terrain_command == "list":
        return _list(sys.stdout)
    if args.terrain_command == "export":
        _check_output_path("--out", args.out)
        terrain = resolve_terrain(args.name, option="terrain export")
        with _reported_as("--out", args.out):
            save_terrain(terrain, args.out)
        print(f"wrote {args.out} ({terrain.name}, {len(terrain.boxes)} boxes)")
        return 0
    if args.terrain_command == "show":
        _check_output_path("--html", args.html)
        terrain = resolve_terrain(args.name, option="terrain show")
        html = render_html(terrain)
        with _reported_as("--html", args.html):
            atomic_write_text(args.html, html)
        print(f"wrote {args.html} ({len(html.encode('utf-8')) / 1e6:.1f} MB)")
        return 0
    raise AssertionError(args.terrain_command)


def _list(out) -> int:
    """One line per built-in terrain: name, kind, length, highest box top, tallest step
    between neighbouring points, box count."""
    for name in builtin_names():
        s = terrain_summary(get_builtin(name), builtin_kind(name))
        out.write(f"{s['name']:<18} {s['kind']:<5}  length {s['length_m']:.2f} m  "
                  f"max height {s['max_height_m'] * 100:4.1f} cm  "
                  f"max step {s['max_step_m'] * 100:4.1f} cm  {s['boxes']:3d} boxes\n")
    return 0


def _check_output_path(option: str, path: str) -> None:
    if os.path.isdir(path):
        raise InputError(option, path, "is a directory")


@contextlib.contextmanager
def _reported_as(option: str, path: str):
    """An output file that cannot be written is bad input (one line, exit 2), not a crash."""
    try:
        yield
    except OSError as e:
        raise InputError(option, path, f"cannot write: {e.strerror or e}") from None


def standing_pose(terrain: Terrain):
    """The robot standing at the terrain's start, facing the goal.

    Feet at ``standing_feet_xy`` on the terrain surface, the body level at
    ``CrawlConfig.body_height`` above their mean height; joint angles by closed-form IK.

    Returns:
      (p_WB (3,), yaw, q (4, 3) joint angles in LEGS x JOINTS_PER_LEG order).
    """
    from footdrake.gait.crawl import CrawlConfig, standing_feet_xy
    from footdrake.robot.kinematics import feet_in_body
    from footdrake.robot.model import legs_inverse_kinematics

    cfg = CrawlConfig()
    d = terrain.direction
    yaw = float(np.arctan2(d[1], d[0]))
    start = np.asarray(terrain.start, float)
    feet_xy = standing_feet_xy(start, yaw, cfg)
    p_WF = np.column_stack([feet_xy, terrain.height_at(feet_xy)])
    p_WB = np.array([start[0], start[1], p_WF[:, 2].mean() + cfg.body_height])
    p_BF = feet_in_body(p_WF, p_WB, np.array([0.0, 0.0, yaw]))
    q, _ = legs_inverse_kinematics(p_BF)
    return p_WB, yaw, q


def render_html(terrain: Terrain) -> str:
    """The terrain and the robot standing at its start in Meshcat, as self-contained HTML
    (``Meshcat.StaticHtml()``)."""
    from pydrake.geometry import Box as BoxShape
    from pydrake.geometry import MeshcatVisualizer, Rgba, StartMeshcat
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from footdrake.robot.model import BODY_NAME, JOINTS_PER_LEG, LEGS, urdf_path
    from footdrake.terrain.scene import AddTerrain

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.002)
    AddTerrain(plant, terrain)
    Parser(plant).AddModels(str(urdf_path()))
    plant.Finalize()
    meshcat = StartMeshcat()
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)

    p_WB, yaw, q = standing_pose(terrain)
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName(BODY_NAME),
                          RigidTransform(RollPitchYaw(0.0, 0.0, yaw), p_WB))
    for i, leg in enumerate(LEGS):
        for j, joint in enumerate(JOINTS_PER_LEG):
            plant.GetJointByName(f"{leg}_{joint}").set_angle(plant_context, float(q[i, j]))

    # The goal line: a thin green strip on the ground, across the walking direction.
    d = terrain.direction
    lo, hi = terrain.bounds_xy(margin=0.1)
    width = float(np.hypot(*(hi - lo)))
    goal = np.asarray(terrain.goal, float)
    meshcat.SetObject("/footdrake/goal_line", BoxShape(0.01, width, 0.002),
                      Rgba(0.1, 0.7, 0.2, 0.8))
    meshcat.SetTransform("/footdrake/goal_line", RigidTransform(
        RollPitchYaw(0.0, 0.0, float(np.arctan2(d[1], d[0]))), [goal[0], goal[1], 0.001]))

    # Meshcat's default grid and axes would cut through the ground and the robot.
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    diagram.ForcedPublish(context)
    middle = 0.5 * (np.asarray(terrain.start, float) + goal)
    target = np.array([middle[0], middle[1], 0.0])
    camera = target + np.array([-0.6 * terrain.length - 0.5, -1.2, 1.0])
    meshcat.SetCameraPose(camera, target)
    return meshcat.StaticHtml()
