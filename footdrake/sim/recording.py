"""Meshcat scenes and recordings saved as self-contained HTML (Meshcat.StaticHtml)."""

from __future__ import annotations

import numpy as np

from footdrake.io import atomic_write_text
from footdrake.terrain.terrain import Terrain


def new_meshcat():
    """A headless Meshcat server on any free port, started quietly: it only builds the
    recording's HTML, so Drake's "Meshcat listening for connections" line (its logger
    "drake", at INFO) would only clutter stderr, which carries a command's errors."""
    import logging

    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.port = 0
    log = logging.getLogger("drake")
    level = log.level
    log.setLevel(max(level, logging.WARNING))
    try:
        return Meshcat(params)
    finally:
        log.setLevel(level)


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


UNREACHABLE_RGB = (70, 70, 70)
"""A candidate the robot cannot reach: dark grey."""
UNSCORED_RGB = (215, 215, 215)
"""A reachable candidate the policy gave no score (or has no scores): light grey."""
CHOSEN_RGBA = (0.15, 0.35, 1.0, 1.0)
"""The chosen foothold's marker: blue."""


def score_colors(scores: np.ndarray | None, reachable: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 colours of a decision's candidates: the reachable ones from red (the
    lowest score among them) through yellow to green (the highest), on a linear scale of
    the score; UNREACHABLE_RGB and UNSCORED_RGB for the others.  ``scores`` (n,), nan
    where not scored, or None."""
    reachable = np.asarray(reachable, bool)
    rgb = np.empty((len(reachable), 3), np.uint8)
    rgb[:] = UNSCORED_RGB
    rgb[~reachable] = UNREACHABLE_RGB
    if scores is None:
        return rgb
    s = np.asarray(scores, float)
    scored = reachable & np.isfinite(s)
    if not scored.any():
        return rgb
    lo, hi = s[scored].min(), s[scored].max()
    u = (s[scored] - lo) / (hi - lo) if hi > lo else np.ones(int(scored.sum()))
    rgb[scored, 0] = np.round(255 * np.minimum(1.0, 2 * (1 - u)))
    rgb[scored, 1] = np.round(255 * np.minimum(1.0, 2 * u))
    rgb[scored, 2] = 40
    return rgb


def decision_path(i: int) -> str:
    """The Meshcat path of the i-th decision's drawing."""
    return f"/footdrake/decisions/{i:03d}"


def decision_frames(decisions: list, frame) -> list[tuple[int, int]]:
    """(shown, hidden) animation frames of each decision: from its step's start until its
    step ends or the next decision's step starts, whichever comes first (a fall's
    re-placement cuts a step short), at least one frame, and never frame 0, where every
    decision starts hidden.  ``frame`` maps a time [s] to a frame (MeshcatAnimation.frame)."""
    out = []
    for i, d in enumerate(decisions):
        shown = max(frame(d.t_start), 1)
        end = d.t_end if i + 1 == len(decisions) else min(d.t_end, decisions[i + 1].t_start)
        out.append((shown, max(frame(end), shown + 1)))
    return out


def draw_decisions(meshcat, animation, decisions: list) -> None:
    """Draws each decision (planning/decision_log.Decision) into ``meshcat`` and makes
    ``animation`` (a recording) show it while its step lasts: the candidates as points
    coloured by score_colors, 2 mm above the perceived surface, and the chosen foothold as
    a blue ball of the foot's size.  Meshcat's scene tree lists them under
    footdrake/decisions, one per step, to show or hide."""
    from pydrake.geometry import Rgba, Sphere
    from pydrake.math import RigidTransform
    from pydrake.perception import BaseField, Fields, PointCloud

    from footdrake.robot.model import FOOT_RADIUS

    frames = decision_frames(decisions, animation.frame)
    for i, d in enumerate(decisions):
        path = decision_path(i)
        cloud = PointCloud(len(d.p_WF), Fields(BaseField.kXYZs | BaseField.kRGBs))
        cloud.mutable_xyzs()[:] = (np.asarray(d.p_WF, float) + [0.0, 0.0, 0.002]).T
        cloud.mutable_rgbs()[:] = score_colors(d.scores, d.reachable).T
        meshcat.SetObject(f"{path}/candidates", cloud, point_size=0.004)
        meshcat.SetObject(f"{path}/chosen", Sphere(FOOT_RADIUS), Rgba(*CHOSEN_RGBA))
        meshcat.SetTransform(f"{path}/chosen",
                             RigidTransform(np.asarray(d.p_WF[d.chosen], float)
                                            + [0.0, 0.0, FOOT_RADIUS]))
        meshcat.SetProperty(path, "visible", False)
        shown, hidden = frames[i]
        animation.SetProperty(0, path, "visible", False)
        animation.SetProperty(shown, path, "visible", True)
        animation.SetProperty(hidden, path, "visible", False)


def save_html(meshcat, path: str) -> None:
    """Writes the Meshcat scene (with its published animation) as one offline HTML file."""
    atomic_write_text(path, meshcat.StaticHtml())
