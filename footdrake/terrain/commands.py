"""``footdrake terrain list | export NAME --out FILE |
generate KIND [--height H] [--seed N] --out FILE | show NAME|FILE --html FILE``."""

from __future__ import annotations

import sys

import numpy as np

from footdrake.io import atomic_write_text, check_output_file, reported_as
from footdrake.terrain.builtin import (
    builtin_kind,
    builtin_names,
    generate_terrain,
    get_builtin,
    resolve_terrain,
    terrain_summary,
)
from footdrake.terrain.io import save_terrain
from footdrake.terrain.start import check_start
from footdrake.terrain.terrain import Terrain


def run_terrain_command(args) -> int:
    """Runs ``footdrake terrain ...`` for the parsed arguments; returns the exit status."""
    if args.terrain_command == "list":
        return _list(sys.stdout)
    if args.terrain_command == "export":
        check_output_file("--out", args.out)
        terrain = resolve_terrain(args.name, option="terrain export")
        with reported_as("--out", args.out):
            save_terrain(terrain, args.out)
        print(f"wrote {args.out} ({terrain.name}, {len(terrain.boxes)} boxes)")
        return 0
    if args.terrain_command == "generate":
        check_output_file("--out", args.out)
        terrain = generate_terrain(args.kind, getattr(args, "height", None), args.seed)
        check_start(terrain, f"terrain generate {args.kind}")  # as loading it will
        with reported_as("--out", args.out):
            save_terrain(terrain, args.out)
        s = terrain_summary(terrain)
        print(f"wrote {args.out} ({terrain.name}: {len(terrain.boxes)} boxes, max height "
              f"{s['max_height_m'] * 100:.1f} cm, max step {s['max_step_m'] * 100:.1f} cm)")
        return 0
    if args.terrain_command == "show":
        check_output_file("--html", args.html)
        terrain = resolve_terrain(args.name, option="terrain show")
        html = render_html(terrain)
        with reported_as("--html", args.html):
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


def render_html(terrain: Terrain) -> str:
    """The terrain and the robot standing at its start in Meshcat, as self-contained HTML
    (``Meshcat.StaticHtml()``)."""
    from pydrake.geometry import MeshcatVisualizer
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import AddQuadruped, set_robot_pose, standing_pose
    from footdrake.sim.recording import decorate_scene, new_meshcat
    from footdrake.terrain.scene import AddTerrain

    config = SimConfig()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=config.plant.time_step)
    AddTerrain(plant, terrain)
    model = AddQuadruped(plant, config.plant)
    plant.Finalize()
    meshcat = new_meshcat()
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    d = terrain.direction
    pose = standing_pose(terrain, np.asarray(terrain.start, float),
                         float(np.arctan2(d[1], d[0])), config)
    set_robot_pose(plant, plant.GetMyMutableContextFromRoot(context), model, pose)
    decorate_scene(meshcat, terrain)
    diagram.ForcedPublish(context)
    return meshcat.StaticHtml()
