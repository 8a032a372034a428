"""The static crawl: leg order, where the body goes for each step, and step timing.

A step of leg i has two phases: a *shift*, during which all four feet stand and the body
moves to a point inside the support triangle of the other three feet, and a *swing*, in
which leg i lifts, travels over the terrain and touches down on its foothold.  These
functions are pure numpy so that the planner's transition model F(s, a) and the gait
that the robot actually executes share one definition.
"""


import math
from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
from footdrake.fastmath import clip_inplace, reduce_last, select
from footdrake.robot.model import LEGS, p_BH

# Crawl sequence: each hind leg is followed by the front leg on the same side, which keeps
# the centre of mass inside a wide support triangle (McGhee & Frank's creeping gait).
CRAWL_ORDER: tuple[int, ...] = (LEGS.index("LH"), LEGS.index("LF"), LEGS.index("RH"),
                                LEGS.index("RF"))


@dataclass
class CrawlConfig:
    """Parameters of the static crawl (loadable with yaml_load_typed)."""

    stride: float = 0.12
    """Nominal forward advance of a foot per step [m]."""
    body_height: float = 0.105
    """Body-centre height above the mean foothold height [m]."""
    stance_width: float = 0.10
    """Nominal lateral distance of a foot from the body's centre line [m]."""
    shift_duration: float = 0.20
    swing_duration: float = 0.24
    step_clearance: float = 0.025
    """Swing apex above the highest perceived terrain under the swing path [m].  3.5 cm
    walked the training terrains much worse, 1.5-2 cm no better beyond the noise
    (docs/findings.md)."""
    stability_margin: float = 0.03
    """How far inside the support triangle the body centre stays during a swing [m]."""
    max_body_tilt: float = 0.35
    """Bound on the body pitch and roll that follow the terrain under the feet [rad]."""
    settle_height: float = 0.0
    """A swing whose foothold lies more than this above or below its start waits one more
    step period after the shift, standing with the body at its swing pose, before it
    lifts [m]; 0: never.  A whole period keeps the planner's ticks and the IK knots on the
    phase boundaries."""

    def __post_init__(self):
        # Lengths for a 13 cm leg; the recovery loop sets stability_margin to 0.
        check_ranges(self, {"stride": (0, 0.5, "open"), "body_height": (0, 0.5, "open"),
                            "stance_width": (0, 0.5, "open"),
                            "shift_duration": (0, 10, "open"), "swing_duration": (0, 10, "open"),
                            "step_clearance": (0, 0.2), "stability_margin": (0, 0.2),
                            "max_body_tilt": (0, 1.5), "settle_height": (0, 0.5)})

    @property
    def step_duration(self) -> float:
        return self.shift_duration + self.swing_duration


def step_duration_for(cfg: CrawlConfig, rise: float) -> float:
    """How long a step whose foothold lies ``rise`` above its start lasts [s]: the crawl's
    step duration, twice that where ``settle_height`` asks the body to settle first."""
    if 0 < cfg.settle_height < abs(rise):
        return 2 * cfg.step_duration
    return cfg.step_duration


def shift_time(duration: float, cfg: CrawlConfig) -> float:
    """When the swing of a step lasting ``duration`` starts, from the step's start [s]: the
    swing takes the step's last ``swing_duration`` (written so that a step of the crawl's
    own duration gives exactly ``shift_duration``)."""
    return cfg.shift_duration + (duration - cfg.step_duration)


_AFTER = {leg: CRAWL_ORDER[(k + 1) % 4] for k, leg in enumerate(CRAWL_ORDER)}


def next_swing_leg(leg) -> np.ndarray | int:
    """The leg that swings after ``leg`` in CRAWL_ORDER (vectorised)."""
    if isinstance(leg, int | np.integer):
        return _AFTER[int(leg)]
    order = np.array(CRAWL_ORDER)
    pos = np.argsort(order)[np.asarray(leg)]
    out = order[(pos + 1) % 4]
    return int(out) if np.ndim(out) == 0 else out


def previous_swing_leg(leg) -> np.ndarray | int:
    """The leg that swings before ``leg`` in CRAWL_ORDER (vectorised)."""
    order = np.array(CRAWL_ORDER)
    pos = np.argsort(order)[np.asarray(leg)]
    out = order[(pos - 1) % 4]
    return int(out) if np.ndim(out) == 0 else out


def rotation_z(yaw) -> np.ndarray:
    """(..., 2, 2) planar rotation matrices."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


# The triangle helpers below treat the three edges at once: edge i runs from vertex i to
# vertex _NEXT[i].  A decision evaluates them for every candidate, and one numpy operation
# over (..., 3, 2) costs about as much as one over (..., 2): three times fewer calls.
_NEXT = np.array([1, 2, 0])


def _edges(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edge vectors (..., 3, 2) of triangles tri (..., 3, 2) and their lengths (..., 3)."""
    e = tri[..., _NEXT, :] - tri
    return e, np.sqrt(_sq(e))


def _sq(v: np.ndarray) -> np.ndarray:
    """Squared norms over the last axis (faster than np.linalg.norm on small arrays)."""
    return reduce_last(np.add, v * v)


def _twice_signed_area(e: np.ndarray) -> np.ndarray:
    """Twice the signed area of triangles from their edge vectors e (..., 3, 2): positive
    for counter-clockwise ones."""
    return e[..., 0, 0] * e[..., 1, 1] - e[..., 0, 1] * e[..., 1, 0]


def _inward_cross(e: np.ndarray, r: np.ndarray, area2: np.ndarray | None = None) -> np.ndarray:
    """(..., 3) cross products of each edge e with the vector r from its start vertex to a
    point, signed so that they are positive when the point lies inside the triangle
    (degenerate triangles count as counter-clockwise); ``area2``, if given, is
    _twice_signed_area(e), already computed."""
    if area2 is None:
        area2 = _twice_signed_area(e)
    orient = 1.0 - 2.0 * (area2 < 0)  # -1 clockwise, +1 otherwise
    return orient[..., None] * (e[..., 0] * r[..., 1] - e[..., 1] * r[..., 0])


def triangle_incenter(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Incentre and inradius of triangles tri (..., 3, 2): the point of largest margin."""
    e, length = _edges(tri)
    # Each vertex is weighted by the length of the side opposite it (edge i + 1).
    p = np.maximum(reduce_last(np.add, length), 1e-12)
    center = reduce_last(np.add, (length[..., _NEXT, None] * tri).swapaxes(-1, -2)) / p[..., None]
    return center, np.abs(_twice_signed_area(e)) / p


def support_margin(p_xy: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Signed distance of points (..., 2) inside triangles (..., 3, 2): positive inside,
    the distance to the nearest edge (the static stability margin)."""
    e, length = _edges(tri)
    r = np.asarray(p_xy, float)[..., None, :] - tri  # vertex i to the point
    return reduce_last(np.minimum, _inward_cross(e, r) / np.maximum(length, 1e-12))


def stance_triangle(p_WF: np.ndarray, swing_leg) -> np.ndarray:
    """(..., 3, 2) xy of the three stance feet when ``swing_leg`` lifts (p_WF (..., 4, 3))."""
    p_WF = np.asarray(p_WF, float)
    swing_leg = np.asarray(swing_leg)
    if swing_leg.ndim == 0 or (swing_leg.size and (swing_leg == swing_leg.flat[0]).all()):
        # One leg for the whole batch (every candidate of a decision): plain slicing.
        return p_WF[..., _STANCE[int(swing_leg.flat[0]) if swing_leg.size else 0], :2]
    swing_leg = np.broadcast_to(swing_leg, p_WF.shape[:-2])
    return np.take_along_axis(p_WF[..., :2], _STANCE[swing_leg][..., None], axis=-2)


_STANCE = np.array([[j for j in range(4) if j != i] for i in range(4)])
"""_STANCE[i]: the legs that stand while leg i swings."""


def closest_point_in_triangle(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """The point of triangles tri (..., 3, 2) closest to points p (..., 2) (vectorised).
    A degenerate triangle (a segment or a point) has no inside: the nearest point of its
    edges is returned."""
    p = np.asarray(p, float)
    e = tri[..., _NEXT, :] - tri
    r = p[..., None, :] - tri
    area2 = _twice_signed_area(e)
    inside = reduce_last(np.logical_and, _inward_cross(e, r, area2) >= 0) & (area2 != 0)
    # The nearest point of each edge, then the nearest edge (the first one on ties).
    t = clip_inplace(reduce_last(np.add, r * e) / np.maximum(_sq(e), 1e-12), 0, 1)
    q = tri + t[..., None] * e
    k = _sq(p[..., None, :] - q).argmin(-1)
    q = q.reshape(-1, 3, 2)
    best = q[np.arange(len(q)), k.ravel()].reshape(k.shape + (2,))
    if p.shape != best.shape:
        p = np.broadcast_to(p, best.shape)
    return select(inside, p, best)


def body_xy_in_support(p_WF: np.ndarray, swing_leg, margin: float) -> np.ndarray:
    """Body xy while ``swing_leg`` swings: the centroid of the four feet, moved the least
    distance that puts it ``margin`` inside the other three feet's support triangle.

    The triangle shrunk by ``margin`` is the original scaled about its incentre by
    (r - margin) / r; when the inradius r is below the margin the incentre is used.
    """
    p_WF = np.asarray(p_WF, float)
    tri = stance_triangle(p_WF, swing_leg)
    # The four feet's centroid, summed in order (as .sum(-2), without its per-row loops).
    centroid = reduce_last(np.add, p_WF[..., :2].swapaxes(-1, -2)) * 0.25
    if tri.ndim == 2:
        return _body_xy_in_support_one(tri, centroid, margin)
    return closest_point_in_triangle(centroid, shrink_triangle(tri, margin))


def shrink_triangle(tri: np.ndarray, margin: float) -> np.ndarray:
    """Triangles tri (..., 3, 2) shrunk by ``margin``: the points ``margin`` or more inside
    them, which are the triangle scaled about its incentre by (r - margin) / r (the
    incentre alone where the inradius r is below the margin)."""
    center, r = triangle_incenter(tri)
    scale = clip_inplace((r - margin) / np.maximum(r, 1e-9), 0.0, 1.0)
    return center[..., None, :] + scale[..., None, None] * (tri - center[..., None, :])


def _body_xy_in_support_one(tri: np.ndarray, centroid: np.ndarray, margin: float) -> np.ndarray:
    """body_xy_in_support for one state, in plain floats: the planner's state before each
    decision (the batch code's array calls cost ten times more on one triangle)."""
    v = tri.tolist()
    e = [(v[(i + 1) % 3][0] - v[i][0], v[(i + 1) % 3][1] - v[i][1]) for i in range(3)]
    length = [math.hypot(*ei) for ei in e]
    per = max(sum(length), 1e-12)
    # The incentre weights each vertex by the side opposite it (edge i + 1).
    c = [sum(length[(i + 1) % 3] * v[i][j] for i in range(3)) / per for j in range(2)]
    area2 = e[0][0] * e[1][1] - e[0][1] * e[1][0]
    r = abs(area2) / per
    scale = min(max((r - margin) / max(r, 1e-9), 0.0), 1.0)
    v = [(c[0] + scale * (x - c[0]), c[1] + scale * (y - c[1])) for x, y in v]
    e = [(scale * ex, scale * ey) for ex, ey in e]
    px, py = float(centroid[0]), float(centroid[1])
    orient = -1.0 if area2 < 0 else 1.0
    sides = list(zip(e, v, strict=True))  # (edge vector, start vertex)
    if scale > 0 and area2 != 0 and all(
            orient * (ex * (py - y) - ey * (px - x)) >= 0 for (ex, ey), (x, y) in sides):
        return np.array([px, py])
    best, best_d2 = None, math.inf
    for (ex, ey), (x, y) in sides:
        t = min(max(((px - x) * ex + (py - y) * ey) / max(ex * ex + ey * ey, 1e-12), 0.0), 1.0)
        qx, qy = x + t * ex, y + t * ey
        d2 = (px - qx) ** 2 + (py - qy) ** 2
        if d2 < best_d2:
            best, best_d2 = (qx, qy), d2
    return np.array(best)


def body_height_and_tilt(p_WF: np.ndarray, yaw, cfg: CrawlConfig):
    """The body's height and attitude over footholds p_WF (..., 4, 3): ``body_height``
    above the mean foothold height, pitch and roll following the front-hind and left-right
    height differences of the feet (bounded by ``max_body_tilt``), yaw the heading.

    Returns (z (...,), rpy_WB (..., 3)).
    """
    h = np.asarray(p_WF, float)[..., 2]
    # One product gives the mean height and the front-hind and left-right differences.
    m = h @ _HEIGHT_MIX
    z = m[..., 0] + cfg.body_height
    rpy = np.empty(z.shape + (3,))
    rpy[..., 0] = np.arctan2(m[..., 2], 2 * cfg.stance_width)
    rpy[..., 1] = np.arctan2(m[..., 1], 2 * p_BH[0, 0])
    rpy[..., :2] = clip_inplace(rpy[..., :2], -cfg.max_body_tilt, cfg.max_body_tilt)
    rpy[..., 2] = yaw
    return z, rpy


# Columns: mean of the four heights; hind minus front (pitch is positive nose down, so the
# pitch angle is arctan(-(front - hind) / length)); left minus right.  Legs LF RF LH RH.
_HEIGHT_MIX = np.array([[0.25, -0.5, 0.5], [0.25, -0.5, -0.5], [0.25, 0.5, 0.5],
                        [0.25, 0.5, -0.5]])


def body_pose_for_step(p_WF: np.ndarray, swing_leg, yaw, cfg: CrawlConfig):
    """Where the gait puts the body while ``swing_leg`` swings (vectorised).

    The body's xy comes from body_xy_in_support (centroid of the feet, kept
    ``stability_margin`` inside the support triangle), its height and attitude from
    body_height_and_tilt.

    Returns (p_WB (..., 3), rpy_WB (..., 3)).
    """
    p_WF = np.asarray(p_WF, float)
    xy = body_xy_in_support(p_WF, swing_leg, cfg.stability_margin)
    z, rpy = body_height_and_tilt(p_WF, yaw, cfg)
    p_WB = np.empty(z.shape + (3,))
    p_WB[..., :2] = xy
    p_WB[..., 2] = z
    return p_WB, rpy


def nominal_foothold_xy(p_WF: np.ndarray, yaw, leg, cfg: CrawlConfig) -> np.ndarray:
    """Nominal xy of ``leg``'s next foothold (vectorised over leading dimensions).

    Relative to the centroid c of the four feet before the step, a foot lands at its hip's
    offset plus 5/8 of a stride ahead.  In a steady crawl the centroid advances a quarter
    stride per step, so every foot then stays within +-3/8 stride of its hip.
    """
    c = np.asarray(p_WF, float)[..., :2].sum(-2) * 0.25  # centroid of the four feet
    if not isinstance(leg, np.ndarray) and not isinstance(yaw, np.ndarray):
        # One state (every planner decision): scalar arithmetic, no batch machinery.
        fx = float(p_BH[leg, 0]) + 0.625 * cfg.stride
        fy = math.copysign(cfg.stance_width, float(p_BH[leg, 1]))
        cy, sy = math.cos(yaw), math.sin(yaw)
        return c + np.array([cy * fx - sy * fy, sy * fx + cy * fy])
    leg = np.asarray(leg)
    p_B = np.stack([p_BH[leg, 0] + 0.625 * cfg.stride,
                    np.sign(p_BH[leg, 1]) * cfg.stance_width], -1)
    R = rotation_z(np.asarray(yaw, float))
    return c + np.einsum("...ij,...j->...i", R, p_B)


def standing_feet_xy(p_WB_xy: np.ndarray, yaw: float, cfg: CrawlConfig) -> np.ndarray:
    """(4, 2) xy of the feet in the standing pose: under the hips at ``stance_width``.

    Each foot starts at the offset it has in a steady crawl just before the first swing
    leg lifts, so the first steps are ordinary steps.
    """
    # Steady-state offsets relative to the centroid (see nominal_foothold_xy): the leg
    # that swings k-th from now was placed 4 - k steps ago.
    phase = {leg: k for k, leg in enumerate(CRAWL_ORDER)}
    offs = np.array([[p_BH[i, 0] + cfg.stride * (0.625 - 0.25 * (4 - phase[i])) + 0.0,
                      np.sign(p_BH[i, 1]) * cfg.stance_width] for i in range(4)])
    offs[:, 0] -= offs[:, 0].mean()
    R = rotation_z(yaw)
    return np.asarray(p_WB_xy, float)[:2] + offs @ R.T
