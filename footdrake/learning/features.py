"""Hand-designed features (section III.D): state features phi(s) and foothold features x(f).

Two families, both vectorised over candidates (no Python loop per candidate):

* ``linear_features(batch, goal_xy, height_map)``: features of a planning state, the
  "linear features" of the value function (eq. 5).  The paper lists "measures relating to
  robot's progress towards the goal, stability margins, body orientation and difference
  between maximum and minimum heights of the feet"; ``LINEAR_FEATURE_NAMES`` spells out
  the ones used here.  There is no constant (bias) feature: the margin constraints of
  eq. 7 and the argmax of eq. 4 compare values of states reached from the *same* state,
  where a constant cancels.  Only the Bellman residual of eq. 7 sees a constant, as
  (1 - gamma) * b; the value-function estimator fits that intercept itself, unpenalised
  (learning/value_function.py), so no feature needs to imitate it.
* ``foothold_features(p_WF, p_nominal, height_map)``: terrain features of a candidate
  foothold (slope, roughness, step edges, relative height, distance from the nominal
  stride), used with the terrain templates by the eq. 6 ranking.

``step_edge_distance`` (distance to the nearest height jump of the perceived map) is
shared with the reward of section III.A (planning/reward.py).
"""


import math
from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
from footdrake.fastmath import reduce_last
from footdrake.planning.state import StateBatch
from footdrake.robot.kinematics import rpy_to_matrix
from footdrake.robot.model import (
    SHANK_LENGTH,
    THIGH_LENGTH,
    body_bottom_points,
    p_BH,
)
from footdrake.terrain.heightmap import HeightMap

LINEAR_FEATURE_NAMES: tuple[str, ...] = (
    "feet_goal_progress",
    "body_goal_progress",
    "stability_margin",
    "abs_roll",
    "abs_pitch",
    "foot_height_range",
    "body_clearance",
    "leg_extension",
    "foot_hip_offset",
)
"""Names of the columns of ``linear_features``:

- ``feet_goal_progress``: minus the mean distance (xy) from the four feet to the goal [m].
- ``body_goal_progress``: minus the distance (xy) from the body centre to the goal [m].
- ``stability_margin``: signed distance of the body centre (xy) inside the support
  triangle of the three stance feet of the state's swing leg (positive inside) [m].
- ``abs_roll``, ``abs_pitch``: |body roll|, |body pitch| [rad].
- ``foot_height_range``: highest minus lowest foothold height [m].
- ``body_clearance``: lowest height of the body's bottom face above the perceived terrain
  under it (a 5 x 3 grid over the face), saturated at ``BODY_CLEARANCE_CAP`` [m]; the body
  touching terrain is a fall-over (DESIGN.md section 5).
- ``leg_extension``: the largest hip-to-foot distance of the four legs as a fraction of the
  leg length (1 = fully stretched) at the state's body pose: the kinematic margin left to
  the next steps.
- ``foot_hip_offset``: mean squared horizontal offset of the feet from their hips, in the
  body frame [m^2]: how far the stance is from the neutral posture.  Together with the
  progress features it lets a linear V prefer a stride length (the reward alone prefers the
  longest step).  The last two are kinematic stability margins added to the paper's list.
"""

FOOTHOLD_FEATURE_NAMES: tuple[str, ...] = (
    "slope",
    "roughness",
    "edge_distance",
    "height_rel_mean",
    "height_rel_max",
    "nominal_distance",
)
"""Names of the columns of ``foothold_features``:

- ``slope``: angle of the least-squares plane through the medium patch [rad].
- ``roughness``: standard deviation of the medium patch's heights [m].
- ``edge_distance``: distance (xy) from the foothold to the nearest step edge (a jump of
  more than ``edge_threshold`` between neighbouring cells of the height map) within the
  large patch; half the large patch size when there is none [m].
- ``height_rel_mean``, ``height_rel_max``: foothold height minus the mean / the maximum of
  the large patch [m] (negative at the foot of a step).
- ``nominal_distance``: distance (xy) from the nominal foothold [m].
"""

BODY_CLEARANCE_CAP = 0.05
"""Saturation of the body-clearance feature [m]: beyond it the terrain is irrelevant."""


@dataclass
class FeatureConfig:
    """Patch sizes and the step-edge threshold of the foothold features."""

    medium_size: float = 0.06
    """Side of the square patch for slope and roughness [m] (the medium template scale)."""
    large_size: float = 0.12
    """Side of the square patch searched for step edges and relative height [m]."""
    samples: int = 7
    """Samples per side of both patches."""
    edge_threshold: float = 0.012
    """Height jump between neighbouring cells that counts as a step edge [m].  About 1 cm;
    slightly above it so that perception noise (2 mm std per cell, so 2.8 mm std per
    difference) almost never fakes an edge (p < 1e-4 per cell pair)."""

    def __post_init__(self):
        check_ranges(self, {"medium_size": (0, 1, "open"), "large_size": (0, 1, "open"),
                            "samples": (1, 50), "edge_threshold": (0, 1, "open")})


# ----------------------------------------------------------------------------- sampling

# ----------------------------------------------------------------------------- features

def linear_features(batch: StateBatch, goal_xy: np.ndarray, height_map: HeightMap) -> np.ndarray:
    """phi(s) for each state of ``batch``: (n, len(LINEAR_FEATURE_NAMES)).

    See LINEAR_FEATURE_NAMES for the columns.  The stability margin uses the batch's body
    xy and the support triangle of its swing leg (gait.crawl.stance_triangle): the margin
    the state keeps while its next leg swings.
    """
    goal = np.asarray(goal_xy, float)[:2]
    p_WF = np.asarray(batch.p_WF, float)
    p_WB = np.asarray(batch.p_WB, float)
    rpy = np.asarray(batch.rpy_WB, float)
    feet_d = batch.feet_goal_distance(goal)
    body_d = np.hypot(p_WB[:, 0] - goal[0], p_WB[:, 1] - goal[1])
    margin = batch.support_margin
    z = p_WF[..., 2]
    R = batch.R_WB  # (n, 3, 3), shared with the body clearance
    off = batch.p_BF - p_BH  # (n, 4, 3) hip to foot-sphere centre
    sq = off * off
    ext = np.sqrt(reduce_last(np.maximum, reduce_last(np.add, sq))) / (THIGH_LENGTH + SHANK_LENGTH)
    hip_off = reduce_last(np.add, sq[..., 0] + sq[..., 1]) * 0.25
    phi = np.empty((len(p_WB), len(LINEAR_FEATURE_NAMES)))
    phi[:, 0] = -feet_d
    phi[:, 1] = -body_d
    phi[:, 2] = margin
    phi[:, 3] = np.abs(rpy[:, 0])
    phi[:, 4] = np.abs(rpy[:, 1])
    phi[:, 5] = reduce_last(np.maximum, z) - reduce_last(np.minimum, z)
    phi[:, 6] = _body_clearance(p_WB, R, height_map)
    phi[:, 7] = ext
    phi[:, 8] = hip_off
    return phi


def feet_goal_distance(p_WF: np.ndarray, goal_xy: np.ndarray) -> np.ndarray:
    """(...,) mean xy distance of the feet p_WF (..., 4, 3) to the goal (2,)."""
    # One coordinate at a time, and a sum over the four feet: about three times faster on
    # a decision's batch than a (..., 2) difference and a mean.
    return reduce_last(np.add, np.hypot(p_WF[..., 0] - goal_xy[0],
                                        p_WF[..., 1] - goal_xy[1])) * 0.25


# Bottom face of the body: a 5 x 3 grid in the body frame.
_P_B_BOTTOM = body_bottom_points(5, 3)


def body_clearance(p_WB: np.ndarray, rpy_WB: np.ndarray, height_map: HeightMap) -> np.ndarray:
    """(n,) lowest height of the body's bottom face above the perceived terrain, capped at
    BODY_CLEARANCE_CAP."""
    return _body_clearance(np.asarray(p_WB, float), rpy_to_matrix(rpy_WB), height_map)


def _body_clearance(p_WB: np.ndarray, R: np.ndarray, height_map: HeightMap) -> np.ndarray:
    # R p_B for every bottom point of every state in one (3n x 3) @ (3 x 15) product (a
    # batch of n 3 x 3 products costs three times more): (n, 3, 15), coordinates apart.
    pts = (R.reshape(-1, 3) @ _P_B_BOTTOM.T).reshape(len(p_WB), 3, -1) + p_WB[:, :, None]
    gap = pts[:, 2] - height_map.heights_at(pts[:, 0], pts[:, 1])
    return np.minimum(reduce_last(np.minimum, gap), BODY_CLEARANCE_CAP)


def step_edge_distance(height_map: HeightMap, xy: np.ndarray, radius: float,
                       threshold: float) -> np.ndarray:
    """(n,) xy distance from each point to the nearest step edge of the height map, capped
    at ``radius`` (also the value when no edge lies within ``radius``).

    A step edge is the boundary between two neighbouring cells whose heights differ by more
    than ``threshold``; the distance is measured to that cell-boundary segment, so on the
    rasterised map it is exact.  The map's jumps, and the cells no edge comes within
    ``radius`` of, are found once per map (HeightMap.derived); points in such cells get
    ``radius`` at once (on flat stretches, every candidate).  For the others, vectorised
    over points: when they are close together (a candidate grid) the edge segments around
    all of them are gathered once and the distances to them computed for every point; for
    scattered points a window of cells around each point is examined instead.
    """
    xy = np.asarray(xy, float).reshape(-1, 2)
    n = len(xy)
    d = np.empty(n)
    d[:] = radius
    if n == 0:
        return d
    c = height_map.cell_index(xy).astype(np.int64)  # (n, 2) each point's cell
    # Outside the padded grid no edge lies, so the nearest padded cell is as near to every
    # edge as the point itself (up to a cell, which _near_step_edges allows for).
    near = _near_step_edges(height_map, threshold, radius).ravel()[
        height_map.padded_index(c[:, 0], c[:, 1])]
    idx = near.nonzero()[0]
    if idx.size == 0:
        return d
    if idx.size < n:
        xy, c = xy[idx], c[idx]
    res = height_map.resolution
    k = math.ceil(radius / res) + 1
    lo = c.min(0) - k
    hi = c.max(0) + k
    if (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) <= max(4096, len(xy) * (2 * k + 1) ** 2):
        ex, ey = _edge_segments(height_map, lo, hi, threshold)
        near_d = _distance_to_segments(xy, ex, ey, res)
    else:
        near_d = _edge_distance_windows(height_map, xy, c, k, threshold)
    d[idx] = np.minimum(near_d, radius)
    return d


def prepare_step_edges(height_map: HeightMap, radius: float, threshold: float) -> None:
    """Builds the per-map layers step_edge_distance reads for this radius and threshold."""
    _near_step_edges(height_map, threshold, radius)


def _step_jumps(height_map: HeightMap, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Where the padded grid's height jumps by more than ``threshold`` (made once per map):
    between columns, (ny + 2, nx + 1), and between rows, (ny + 1, nx + 2)."""
    def build(hm):
        H = hm.padded_heights
        return np.abs(H[:, 1:] - H[:, :-1]) > threshold, np.abs(H[1:] - H[:-1]) > threshold
    return height_map.derived(("step_jumps", float(threshold)), build)


def _near_step_edges(height_map: HeightMap, threshold: float, radius: float) -> np.ndarray:
    """(ny + 2, nx + 2) bool over the padded grid, False for the cells that no step edge
    comes within ``radius`` of (made once per map).

    A point of a cell is within res / sqrt(2) of the cell's centre, and a point of an edge
    segment within res / sqrt(2) of the centres of the two cells it separates: so where no
    such cell's centre is within radius + sqrt(2) res, no edge is within ``radius``."""
    def build(hm):
        from scipy import ndimage

        jx, jy = _step_jumps(hm, threshold)
        beside = np.zeros(hm.padded_heights.shape, bool)
        beside[:, 1:] |= jx
        beside[:, :-1] |= jx
        beside[1:] |= jy
        beside[:-1] |= jy
        reach = hm.disc_footprint(radius + np.sqrt(2.0) * hm.resolution)
        return ndimage.binary_dilation(beside, structure=reach)
    return height_map.derived(("near_step_edges", float(threshold), float(radius)), build)


def _edge_distance_windows(height_map: HeightMap, xy: np.ndarray, c: np.ndarray, k: int,
                           threshold: float) -> np.ndarray:
    """step_edge_distance for scattered points: the (2k+1)^2 cells around each point's cell
    ``c`` (n, 2), vectorised over points."""
    res = height_map.resolution
    half = 0.5 * res
    offs = np.arange(-k, k + 1)
    cx = height_map.origin[0] + (c[:, 0:1] + offs) * res  # (n, m) cell-centre x
    cy = height_map.origin[1] + (c[:, 1:2] + offs) * res  # (n, m) cell-centre y
    H = height_map.height_at(np.stack(np.broadcast_arrays(cx[:, None, :], cy[:, :, None]),
                                            -1))
    ox = cx - xy[:, 0:1]
    oy = cy - xy[:, 1:2]
    # Boundaries between columns j, j+1 of row i (x = cx_j + res/2) and rows i, i+1 of
    # column j (y = cy_i + res/2).
    d_x = np.hypot(np.abs(ox[:, :-1] + half)[:, None, :],
                   np.maximum(np.abs(oy) - half, 0.0)[:, :, None])
    d_y = np.hypot(np.maximum(np.abs(ox) - half, 0.0)[:, None, :],
                   np.abs(oy[:, :-1] + half)[:, :, None])
    jump_x = np.abs(H[:, :, 1:] - H[:, :, :-1]) > threshold
    jump_y = np.abs(H[:, 1:, :] - H[:, :-1, :]) > threshold
    n = len(xy)
    return np.minimum(np.where(jump_x, d_x, np.inf).reshape(n, -1).min(-1),
                      np.where(jump_y, d_y, np.inf).reshape(n, -1).min(-1))


def _edge_segments(height_map: HeightMap, lo: np.ndarray, hi: np.ndarray, threshold: float):
    """Step-edge segments among the cells lo ... hi (cell indices (ix, iy), inclusive):
    (vertical (e, 2), horizontal (e, 2)), each the world xy of the segment's midpoint;
    segments are one cell long, vertical ones parallel to y, horizontal ones parallel to x.
    Read from the map's jumps (_step_jumps): beyond the padded grid there are none."""
    ny, nx = height_map.heights.shape
    res = height_map.resolution
    ix = np.arange(max(lo[0], -1), min(hi[0], nx) + 1)
    iy = np.arange(max(lo[1], -1), min(hi[1], ny) + 1)
    if ix.size == 0 or iy.size == 0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    x = height_map.origin[0] + ix * res
    y = height_map.origin[1] + iy * res
    jx, jy = _step_jumps(height_map, threshold)
    r, j = jx[iy[0] + 1:iy[-1] + 2, ix[0] + 1:ix[-1] + 1].nonzero()
    vertical = np.empty((len(r), 2))
    vertical[:, 0] = x[j] + 0.5 * res
    vertical[:, 1] = y[r]
    r, j = jy[iy[0] + 1:iy[-1] + 1, ix[0] + 1:ix[-1] + 2].nonzero()
    horizontal = np.empty((len(r), 2))
    horizontal[:, 0] = x[j]
    horizontal[:, 1] = y[r] + 0.5 * res
    return vertical, horizontal


def _distance_to_segments(xy: np.ndarray, vertical: np.ndarray, horizontal: np.ndarray,
                          res: float) -> np.ndarray:
    """(n,) distance from points to the nearest of the unit-cell segments (inf if none)."""
    half = 0.5 * res
    best = np.empty(len(xy))
    best[:] = np.inf
    if len(vertical):
        dx = np.abs(xy[:, None, 0] - vertical[None, :, 0])
        dy = np.maximum(np.abs(xy[:, None, 1] - vertical[None, :, 1]) - half, 0.0)
        best = np.minimum(best, np.sqrt(dx * dx + dy * dy).min(-1))
    if len(horizontal):
        dx = np.maximum(np.abs(xy[:, None, 0] - horizontal[None, :, 0]) - half, 0.0)
        dy = np.abs(xy[:, None, 1] - horizontal[None, :, 1])
        best = np.minimum(best, np.sqrt(dx * dx + dy * dy).min(-1))
    return best


def _plane_fit_matrix(size: float, n: int) -> np.ndarray:
    """(3, n*n) least-squares map from a patch (flattened, rows along y) to (a, b, c) of
    z = a x + b y + c."""
    offs = (np.arange(n) - (n - 1) / 2) * (size / max(n - 1, 1))
    OX, OY = np.meshgrid(offs, offs)
    A = np.stack([OX.ravel(), OY.ravel(), np.ones(n * n)], -1)
    return np.linalg.pinv(A)


_PLANE_CACHE: dict[tuple[float, int], np.ndarray] = {}


def foothold_features(p_WF: np.ndarray, p_nominal: np.ndarray, height_map: HeightMap,
                      config: FeatureConfig | None = None,
                      patches: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """x(f) terrain features of candidate footholds ``p_WF`` (n, 3): (n, 6), columns as in
    FOOTHOLD_FEATURE_NAMES.  ``p_nominal`` (3,) is the nominal foothold.

    ``patches`` may pass the medium and large patches already extracted for the templates
    (templates.extract_patches: heights relative to ``p_WF[:, 2]``, (n, samples^2) each);
    they must have the config's sizes and sample count.  Otherwise they are sampled here.
    """
    cfg = config or FeatureConfig()
    p = np.atleast_2d(np.asarray(p_WF, float))
    n = len(p)
    key = (float(cfg.medium_size), int(cfg.samples))
    if key not in _PLANE_CACHE:
        _PLANE_CACHE[key] = _plane_fit_matrix(*key)
    if patches is None:
        med = height_map.patch(p[:, :2], cfg.medium_size, cfg.samples).reshape(n, -1)
        large = height_map.patch(p[:, :2], cfg.large_size, cfg.samples).reshape(n, -1)
        med = med - p[:, 2:3]
        large = large - p[:, 2:3]
    else:
        med, large = patches["medium"], patches["large"]
    # On relative heights: the plane's slope and the spread do not depend on the offset.
    coef = med @ _PLANE_CACHE[key].T
    slope = np.arctan(np.hypot(coef[:, 0], coef[:, 1]))
    rough = med.std(-1)
    edge = step_edge_distance(height_map, p[:, :2], 0.5 * cfg.large_size, cfg.edge_threshold)
    rel_mean = -large.mean(-1)
    rel_max = -large.max(-1)
    nom = np.linalg.norm(p[:, :2] - np.asarray(p_nominal, float)[:2], axis=-1)
    return np.stack([slope, rough, edge, rel_mean, rel_max, nom], -1)
