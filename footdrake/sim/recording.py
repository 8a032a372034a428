"""Meshcat scenes and recordings saved as self-contained HTML (Meshcat.StaticHtml)."""

from __future__ import annotations

import numpy as np

from footdrake.io import atomic_write_text
from footdrake.terrain.terrain import Terrain


def new_meshcat():
    """A headless Meshcat server on any free port."""
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.port = 0
    return Meshcat(params)


def decorate_scene(meshcat, terrain: Terrain) -> None:
    """Draws the goal line, hides the grid and axes, and aims the camera at the terrain."""
    from pydrake.geometry import Box as BoxShape
    from pydrake.geometry import Rgba
    from pydrake.math import RigidTransform, RollPitchYaw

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
    middle = 0.5 * (np.asarray(terrain.start, float) + goal)
    target = np.array([middle[0], middle[1], 0.0])
    camera = target + np.array([-0.6 * terrain.length - 0.5, -1.2, 1.0])
    meshcat.SetCameraPose(camera, target)


def save_html(meshcat, path: str) -> None:
    """Writes the Meshcat scene (with its published animation) as one offline HTML file."""
    atomic_write_text(path, meshcat.StaticHtml())
