"""Which way the crawl heads: toward the goal, and around steps too high to climb.

Beyond the paper, whose robot always heads for the goal.  The static crawl climbs steps of
up to about 4 cm between neighbouring heights (the built-in terrains' limit), but a box 5
or 6 cm higher than the ground around it defeats every policy, the oracle too
(docs/limitations.md): choosing footholds cannot help where the step itself is too high.
So where the perceived map shows such a step, the planner
finds the shortest way to the goal that keeps ``half_width`` from every such step
(distance_to_goal: a navigation function, computed once per map by Dijkstra's algorithm
over the map's cells) and heads down it: of the headings within ``max_offset`` of the
goal's direction, the one whose point ``lookahead`` ahead is nearest the goal along that
way.  Where the goal's own direction is as good, or no way to the goal is left, the
heading is the goal's, exactly as without avoidance: on terrains whose steps are all
lower than ``step_height`` nothing changes, bit for bit.  (A first version turned only
when a step lay in the corridor ahead, toward the nearest clear direction; it led robots
into dead ends between boxes near the goal.)  The oracle's own lookahead
(experts/oracle.py) still rolls its search out toward the goal; only the walk's heading
goes around.

A step is too high where two neighbouring cells of the perceived map, median-filtered over
3 x 3 cells, differ by more than ``step_height``.  The filter keeps the perception noise
(2 mm per cell) from making a 4 cm step look higher: over 30 seeds of every built-in
terrain the largest such difference is 4.3 cm, so the default 5 cm leaves 7 mm to spare.
"""

# No ``from __future__ import annotations``: Drake's yaml_load_typed reads AvoidConfig's
# field types, which that would turn into strings.
import math
from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
from footdrake.terrain.heightmap import HeightMap


def angle_difference(a: float, b: float) -> float:
    """a - b wrapped to [-pi, pi) [rad] (the planner's turns: planning/step_planner.py)."""
    return float((a - b + np.pi) % (2 * np.pi) - np.pi)


@dataclass
class AvoidConfig:
    """Heading around steps too high to climb (SimConfig.avoid)."""

    step_height: float = 0.05
    """A jump between neighbouring cells of the median-filtered perceived map higher than
    this blocks the way [m]; 0 turns avoidance off (as walks were before 2026-12-17's
    evening; the built-in terrains have no such step, so their walks are the same)."""
    lookahead: float = 0.3
    """How far ahead of the feet's centroid the headings are compared [m]."""
    half_width: float = 0.16
    """How far the robot's centre keeps from a step too high [m]: its feet stand about
    0.12 m to either side of the body's centre line, plus 4 cm."""
    max_offset: float = 1.0
    """The farthest from the goal's direction the robot heads to get around [rad]."""
    offset_step: float = 0.1
    """The spacing of the headings tried, on both sides of the goal's direction [rad]."""

    def __post_init__(self):
        check_ranges(self, {"step_height": (0, 1), "lookahead": (0, 5, "open"),
                            "half_width": (0, 1), "max_offset": (0, math.pi),
                            "offset_step": (0, 1, "open")})

    @property
    def enabled(self) -> bool:
        return self.step_height > 0


def median_filtered(height_map: HeightMap) -> np.ndarray:
    """(ny, nx) the perceived map's heights median-filtered over 3 x 3 cells, so that
    perception noise does not make a step (computed once per map; read-only)."""

    def build(hm: HeightMap) -> np.ndarray:
        from scipy.ndimage import median_filter

        h = median_filter(np.asarray(hm.heights, float), size=3, mode="nearest")
        h.setflags(write=False)
        return h

    return height_map.derived(("median_filtered",), build)


def blocked_cells(height_map: HeightMap, step_height: float) -> np.ndarray:
    """(ny, nx) bool: the cells on either side of a jump higher than ``step_height``
    between neighbouring cells of the median-filtered map (computed once per map and
    height)."""

    def build(hm: HeightMap) -> np.ndarray:
        h = median_filtered(hm)
        blocked = np.zeros(h.shape, bool)
        for axis in (0, 1):
            jump = np.abs(np.diff(h, axis=axis)) > step_height
            lo = [slice(None)] * 2
            hi = [slice(None)] * 2
            lo[axis], hi[axis] = slice(None, -1), slice(1, None)
            blocked[tuple(lo)] |= jump
            blocked[tuple(hi)] |= jump
        blocked.setflags(write=False)
        return blocked

    return height_map.derived(("blocked_cells", float(step_height)), build)


def distance_to_goal(height_map: HeightMap, goal_xy: np.ndarray,
                     config: AvoidConfig) -> np.ndarray:
    """(ny, nx) the length of the shortest way from each cell to the goal [m] that keeps
    ``config.half_width`` from every blocked cell (blocked_cells), moving between
    neighbouring cells (8-connected); inf where no such way is, and everywhere when the
    goal itself is that close to a blocked cell.  Computed once per map, goal and
    setting (Dijkstra's algorithm, scipy.sparse.csgraph)."""
    return _distance_layer(height_map, goal_xy, config)[1:-1, 1:-1]


def _distance_layer(height_map: HeightMap, goal_xy: np.ndarray,
                    config: AvoidConfig) -> np.ndarray:
    """distance_to_goal inside a ring of inf, the padded grid's shape: read through
    HeightMap.padded_index, as the map's other layers are, so that a point off the map
    finds no way."""
    goal = (float(goal_xy[0]), float(goal_xy[1]))

    def build(hm: HeightMap) -> np.ndarray:
        from scipy import sparse
        from scipy.ndimage import binary_dilation
        from scipy.sparse.csgraph import dijkstra

        blocked = blocked_cells(hm, config.step_height)
        r = int(math.ceil(config.half_width / hm.resolution))
        yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
        free = ~binary_dilation(blocked, xx * xx + yy * yy <= r * r) if r > 0 else ~blocked
        ny, nx = free.shape
        index = np.arange(ny * nx).reshape(ny, nx)
        rows, cols, weights = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = index[:ny - dy, max(-dx, 0):nx - max(dx, 0)].ravel()
            b = index[dy:, max(dx, 0):nx + min(dx, 0)].ravel()
            ok = free.ravel()[a] & free.ravel()[b]
            rows.append(a[ok])
            cols.append(b[ok])
            weights.append(np.full(int(ok.sum()), math.hypot(dx, dy) * hm.resolution))
        graph = sparse.csr_matrix((np.concatenate(weights),
                                   (np.concatenate(rows), np.concatenate(cols))),
                                  shape=(ny * nx, ny * nx))
        d = np.full((ny + 2, nx + 2), np.inf)
        gx, gy = hm.cell_index(np.array([goal])).astype(int)[0]
        if 0 <= gx < nx and 0 <= gy < ny and free[gy, gx]:
            d[1:-1, 1:-1] = dijkstra(graph, directed=False, indices=[int(index[gy, gx])],
                                     min_only=True).reshape(ny, nx)
        d.setflags(write=False)
        return d

    key = ("distance_to_goal", goal, config.step_height, config.half_width)
    return height_map.derived(key, build)


def prepare_heading(height_map: HeightMap, goal_xy: np.ndarray,
                    config: AvoidConfig | None) -> None:
    """Computes the map layers avoiding_heading reads (the FootholdPlanner calls it when it
    is built, so that no step pays for them): the blocked cells and, where there are
    any, the distance to the goal."""
    if config is not None and config.enabled and \
            blocked_cells(height_map, config.step_height).any():
        distance_to_goal(height_map, goal_xy, config)


def avoiding_heading(height_map: HeightMap, goal_xy: np.ndarray, p_xy: np.ndarray,
                     yaw_now: float, config: AvoidConfig | None) -> float | None:
    """The heading down the shortest way to the goal around steps too high to climb
    [rad], or None to head for the goal: avoidance is off, the map has no such step, no
    way to the goal is left, or the goal's own direction is as good as any (within one
    cell).

    The headings tried are the goal's direction and offsets from it of ``offset_step``,
    twice that, ... up to ``config.max_offset``, at each offset first on the side nearer
    ``yaw_now`` (the way the robot already turns): ties go to the smaller offset and to
    that side, so that the robot does not swing from one side of an obstacle to the
    other.  Each is scored by distance_to_goal at the point ``config.lookahead`` ahead of
    ``p_xy`` along it.
    """
    if config is None or not config.enabled:
        return None
    if not blocked_cells(height_map, config.step_height).any():
        return None
    p = np.asarray(p_xy, float)[:2]
    d = np.asarray(goal_xy, float) - p
    goal = math.atan2(d[1], d[0])
    side = 1.0 if angle_difference(yaw_now, goal) >= 0 else -1.0
    n = int(config.max_offset / config.offset_step + 1e-9)
    headings = np.array([goal] + [goal + sign * k * config.offset_step
                                  for k in range(1, n + 1) for sign in (side, -side)])
    ahead = p + config.lookahead * np.stack([np.cos(headings), np.sin(headings)], -1)
    ix, iy = height_map.cell_index(ahead).T
    score = _distance_layer(height_map, goal_xy, config).ravel()[
        height_map.padded_index(ix, iy)]
    best = int(np.argmin(score))  # the first of equal scores: the smaller offset
    if not np.isfinite(score[best]) or score[0] <= score[best] + height_map.resolution:
        return None
    return float(headings[best])
