"""Where the robot starts: the standing stance must be on flat ground (DESIGN.md section 2).

The robot starts standing at ``start``, facing the goal.  Its standing stance, the feet,
the legs and the body box, covers the body's footprint (0.30 m x 0.18 m) grown by
START_CLEARANCE on every side, about the start and turned toward the goal; with the
default crawl the feet stand within it (at most 0.175 m ahead of or behind the start and
0.11 m to the side, the foot sphere included).  That region must be flat: no box may rise
within it, unless one box covers all of it (a start on a platform's top is flat too).
"""

from __future__ import annotations

import numpy as np

from footdrake.errors import InputError
from footdrake.robot.model import BODY_SIZE
from footdrake.terrain.terrain import Box, Terrain

START_CLEARANCE = 0.04
"""How far around the body's footprint the start region reaches [m]."""


def start_region(terrain: Terrain) -> np.ndarray:
    """(4, 2) corners of the start region in the world frame, counter-clockwise."""
    half = 0.5 * BODY_SIZE[:2] + START_CLEARANCE
    d = terrain.direction
    R = np.array([[d[0], -d[1]], [d[1], d[0]]])  # body x along start -> goal
    corners_B = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * half
    return np.asarray(terrain.start, float) + corners_B @ R.T


def _overlaps(box: Box, corners: np.ndarray) -> bool:
    """Whether a box's xy rectangle and a convex quadrilateral share area (separating
    axes: the box's two and the quadrilateral's two)."""
    lo, hi = box.lower_xy, box.upper_xy
    box_corners = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
    edges = np.diff(np.vstack([corners, corners[:1]]), axis=0)[:2]
    axes = [np.array([1.0, 0.0]), np.array([0.0, 1.0]),
            *(np.array([-e[1], e[0]]) / np.linalg.norm(e) for e in edges)]
    for a in axes:
        p, q = box_corners @ a, corners @ a
        if p.max() <= q.min() + 1e-9 or q.max() <= p.min() + 1e-9:
            return False
    return True


def _covers(box: Box, corners: np.ndarray) -> bool:
    return bool(np.all(corners >= box.lower_xy - 1e-9) and np.all(corners <= box.upper_xy + 1e-9))


def start_problem(terrain: Terrain) -> str | None:
    """What keeps the standing stance at ``start`` off flat ground, or None."""
    corners = start_region(terrain)
    under = [b for b in terrain.boxes if _overlaps(b, corners)]
    if not under:
        return None
    top = max(b.top for b in under)
    if any(_covers(b, corners) and b.top >= top - 1e-9 for b in under):
        return None
    worst = max(under, key=lambda b: b.top)
    return (f"the robot standing at {tuple(round(v, 4) for v in terrain.start)} facing the "
            f"goal would stand in or on a box (centre {worst.center}, {worst.top * 100:.1f} cm "
            f"high): the ground must be flat within {START_CLEARANCE * 100:.0f} cm of the "
            f"body's footprint")


def check_start(terrain: Terrain, source: str) -> None:
    """Raises InputError(source, "start", ...) unless the start stance is on flat ground."""
    problem = start_problem(terrain)
    if problem is not None:
        raise InputError(source, "start", problem)
