"""Which way the crawl crosses a high step: at an angle to its riser, not head on.

Beyond the paper.  A static crawl that meets a riser head on climbs it with both hind legs
side by side, and the second of them is the hardest moment of the climb: three feet stand on
top, the centre of mass must stay inside their triangle, and that puts the swinging leg's hip
at the edge and its knee, which points forward on this robot's hind legs, in the riser.  From
6 cm up no body pose lets that leg lift off and travel clear (docs/limitations.md,
``examples/climb_feasibility.py --search``).  Met at an angle, the legs reach the riser one
at a time, the support triangles turn with the body, and the same search finds clear poses
at 6 cm (``--yaw``).  So where the perceived map shows a step higher than ``step_height`` in
a corridor around the feet, along the way to the goal, and rises toward the goal, the
planner heads ``angle`` off the riser's normal, on the side the robot already turns to (else
the goal's side), until the corridor is clear of such steps.  A heading already that far
off the normal (the goal lies that way) is kept as it is.  Steps down are met head on: on
their own they are walked at every angle (a 6 cm step down, three runs each of nominal and
the oracle: 4 of 6 without a fall head on, 5 and 6 of 6 at 30 and 45 degrees), and every
crossing at an angle carries the robot sideways.

The riser's normal is the principal direction of the perceived map's gradient over the
corridor's step cells that rise toward the goal (its structure tensor: a step down ahead on a
short top, or the far side of a gap, is left out), the map median-filtered over 3 x 3 cells as
planning/heading.blocked_cells filters it, so that perception noise does not make a step,
then smoothed over a few cells.
"""

# No ``from __future__ import annotations``: Drake's yaml_load_typed reads CrossConfig's
# field types, which that would turn into strings.
import math
from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
from footdrake.planning.heading import angle_difference, blocked_cells, median_filtered
from footdrake.terrain.heightmap import HeightMap


@dataclass
class CrossConfig:
    """Crossing high steps at an angle (SimConfig.cross); off by default."""

    step_height: float = 0.0
    """A jump between neighbouring cells of the median-filtered perceived map higher than
    this is a riser to cross at an angle [m]; 0 (the default) heads for the goal."""
    angle: float = 1.0
    """How far off the riser's normal the robot heads while crossing it [rad] (on the
    ladder's development seeds 0.6 gained nothing, 0.8 some, 1.0 and 1.2 the most;
    docs/findings.md)."""
    ahead: float = 0.35
    """How far ahead of the feet's centroid, toward the goal, a riser starts the crossing
    [m]: the crawl turns by at most 0.08 rad a step, so it needs several steps to turn."""
    behind: float = 0.2
    """How far behind the feet's centroid a riser still holds the crossing [m]: until the
    hind feet are past it (they stand about 0.12 m behind)."""
    half_width: float = 0.15
    """Half the corridor's width [m]: the feet stand about 0.1 m to either side."""
    side_hold: float = 0.1
    """A heading more than this off the riser's normal keeps its side [rad]: the robot
    does not swing from one side to the other as it drifts across the goal's line."""

    def __post_init__(self):
        check_ranges(self, {"step_height": (0, 1), "angle": (0, 1.4),
                            "ahead": (0, 2), "behind": (0, 2), "half_width": (0, 1, "open"),
                            "side_hold": (0, 1)})

    @property
    def enabled(self) -> bool:
        return self.step_height > 0


def smoothed_gradient(height_map: HeightMap) -> np.ndarray:
    """(ny, nx, 2) the gradient of the median-filtered perceived map smoothed over 2 cells
    (a gaussian), [dh/dx, dh/dy]; computed once per map."""

    def build(hm: HeightMap):
        from scipy.ndimage import gaussian_filter

        # Smoothed over a few cells: a riser at an angle to the grid is a staircase of
        # cells, whose raw gradient points along the grid's axes.
        h = gaussian_filter(median_filtered(hm), sigma=2.0, mode="nearest")
        gy, gx = np.gradient(h, hm.resolution)
        g = np.stack([gx, gy], -1)
        g.setflags(write=False)
        return g

    return height_map.derived(("smoothed_gradient",), build)


def riser_normal(height_map: HeightMap, cells: np.ndarray) -> np.ndarray | None:
    """The unit xy normal (2,) of the risers at ``cells`` ((ny, nx) bool) of the perceived
    map, pointing up them: the principal eigenvector of the structure tensor of its
    smoothed gradient there, of the sign the map rises along; None where the gradient
    vanishes."""

    g = smoothed_gradient(height_map)[cells]
    if not len(g):
        return None
    tensor = g.T @ g
    if np.trace(tensor) <= 0:
        return None
    w, v = np.linalg.eigh(tensor)
    n = v[:, int(np.argmax(w))]
    # Of the two signs, the one the map rises along.
    return n if float(np.sum(g @ n)) >= 0 else -n


def corridor_cells(height_map: HeightMap, p_xy: np.ndarray, direction: float,
                   config: CrossConfig) -> np.ndarray:
    """(ny, nx) bool: the map's cells from ``config.behind`` behind to ``config.ahead``
    ahead of ``p_xy`` along ``direction`` [rad], within ``config.half_width`` of that line."""
    ny, nx = height_map.heights.shape
    res = height_map.resolution
    x = height_map.origin[0] + np.arange(nx) * res - p_xy[0]  # cell centres
    y = height_map.origin[1] + np.arange(ny) * res - p_xy[1]
    c, s = math.cos(direction), math.sin(direction)
    along = c * x[None, :] + s * y[:, None]
    across = -s * x[None, :] + c * y[:, None]
    return (along >= -config.behind) & (along <= config.ahead) & \
        (np.abs(across) <= config.half_width)


def crossing_heading(height_map: HeightMap, goal_xy: np.ndarray, p_xy: np.ndarray,
                     yaw_now: float, config: CrossConfig | None) -> float | None:
    """The heading that crosses the riser ahead at ``config.angle`` to its normal [rad], or
    None to head for the goal: crossing is off, no step higher than ``config.step_height``
    that rises toward the goal lies in the corridor along the way to the goal
    (corridor_cells; steps down are met head on), or the goal's own direction is already
    that far off the riser's normal.

    The side is the one ``yaw_now`` lies on when it is more than ``config.side_hold`` off
    the normal, else the goal's side of it (the positive side when the goal is straight
    across).
    """
    if config is None or not config.enabled:
        return None
    steps = blocked_cells(height_map, config.step_height)
    if not steps.any():
        return None
    p = np.asarray(p_xy, float)[:2]
    d = np.asarray(goal_xy, float)[:2] - p
    goal = math.atan2(d[1], d[0])
    cells = steps & corridor_cells(height_map, p, goal, config)
    # Only the risers that rise toward the goal: on a short top (a mesa, the gaps'
    # platforms) the step down ahead enters the corridor while the hind feet still climb
    # the step up behind, and both together would give a normal of either sign.
    rising = cells.copy()
    rising[cells] = smoothed_gradient(height_map)[cells] @ np.array([math.cos(goal),
                                                                      math.sin(goal)]) > 0
    n = riser_normal(height_map, rising)
    if n is None:
        return None
    normal = math.atan2(n[1], n[0])
    off_goal = angle_difference(goal, normal)
    if abs(off_goal) >= config.angle:
        return None
    off_now = angle_difference(yaw_now, normal)
    if abs(off_now) > config.side_hold:
        side = math.copysign(1.0, off_now)
    else:
        side = math.copysign(1.0, off_goal) if off_goal != 0 else 1.0
    return angle_difference(normal + side * config.angle, 0.0)
