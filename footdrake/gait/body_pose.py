"""The body pose that follows the terrain: one optimisation over the floating base and the
twelve joints (Drake InverseKinematics).

The crawl's default body pose (crawl.body_pose_for_step) is a formula: the feet's centroid
pulled into the support triangle, a fixed height above the mean foothold height, pitch and
roll from the feet's height differences.  It knows nothing of the terrain between the feet,
so on a step the hind knees (which point forward) stand in the riser and the body sinks
toward the edge (docs/limitations.md).  BodyPoseOptimizer instead solves, for the pose the
body holds while one leg swings,

    min  w_xy |p_xy - p_xy*|^2 + w_z (z - z*)^2 + w_R (1 - cos angle(R, R*)) + w_q |q - q0|^2
    s.t. stance feet and the swing foot's lift-off point on their footholds,
         the swing foot's target within the leg's reach,
         the centre of mass inside the stance triangle by ``com_margin``,
         Table 1's limits narrowed by ``limits_margin``,
         knees, shank middles and the body's bottom clear of the perceived map by
         ``clearance``,

where z* and R* follow a plane fitted to the perceived support under the hips and a little
ahead of and behind them (terrain_following_target): going up a step the body rises and
pitches as the front hips reach it, before the hind legs have to push it up.  The map is
what the planner perceives, never the true terrain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
from footdrake.gait.crawl import triangle_incenter
from footdrake.robot.kinematics import rpy_to_matrix
from footdrake.robot.model import (
    ALL_LEGS,
    BODY_SIZE,
    FOOT_RADIUS,
    SHANK_LENGTH,
    THIGH_LENGTH,
    leg_forward_kinematics,
    p_BH,
)


@dataclass
class BodyPoseConfig:
    """Settings of the optimised body pose (SimConfig.body_pose)."""

    enabled: bool = False
    """Whether each swing's body pose comes from BodyPoseOptimizer (False: the crawl's
    formula, crawl.body_pose_for_step)."""
    com_margin: float = 0.025
    """How far inside the stance triangle the centre of mass stays [m] (at most 80 % of
    the triangle's inradius)."""
    limits_margin: float = 0.1
    """How far inside Table 1's limits every joint stays [rad]."""
    clearance: float = 0.015
    """How far knees, shank middles and the body's bottom stay above the perceived map [m]."""
    reach_margin: float = 0.01
    """How far short of full extension the swing foot's target stays [m]."""
    lookahead: float = 0.06
    """How far ahead of the front hips and behind the hind hips the terrain fit samples
    the map [m]."""
    xy_weight: float = 30.0
    """Cost on the body's xy away from the crawl formula's [1/m^2]."""
    height_weight: float = 100.0
    """Cost on the body's height away from the terrain-following one [1/m^2]."""
    tilt_weight: float = 0.5
    """Cost on the body's rotation away from the terrain-following one (Drake's
    AddOrientationCost: weight times 1 - cos of the angle)."""
    posture_weight: float = 0.002
    """Cost on the joints away from the formula pose's closed-form legs [1/rad^2]."""

    def __post_init__(self):
        check_ranges(self, {"com_margin": (0, 0.1), "limits_margin": (0, 0.5),
                            "clearance": (0, 0.1), "reach_margin": (0, 0.05),
                            "lookahead": (0, 0.3), "xy_weight": (0, None),
                            "height_weight": (0, None), "tilt_weight": (0, None),
                            "posture_weight": (0, None)})


@dataclass(frozen=True, eq=False)
class BodyPose:
    """A solved body pose: the body's position and roll-pitch-yaw, the twelve joint angles
    (JOINT_NAMES order), whether the program's constraints were met (``success``) and
    whether those included the clearance from the map (``clear``)."""

    p_WB: np.ndarray
    rpy_WB: np.ndarray
    q_joints: np.ndarray
    success: bool
    clear: bool = True


# Points whose clearance the program keeps: each leg's knee (the thigh's end) and its
# shank's middle, in their link frames; the body's bottom corners and edge middles.
KNEE_IN_THIGH = np.array([0.0, 0.0, -THIGH_LENGTH])
SHANK_MIDDLE = np.array([0.0, 0.0, -0.5 * SHANK_LENGTH])
BODY_BOTTOM_CORNERS = np.array([[sx * BODY_SIZE[0] / 2, sy * BODY_SIZE[1] / 2, -BODY_SIZE[2] / 2]
                         for sx in (-1, 0, 1) for sy in (-1, 1)])


def terrain_following_target(height_map, p_xy: np.ndarray, yaw: float, body_height: float,
                             lookahead: float, max_tilt: float, radius: float = 0.02):
    """The body height and attitude (z*, rpy*) that follow the perceived support under a
    body centred at ``p_xy`` facing ``yaw``: a plane z = a + b u + c v fitted (least
    squares) to the map's support heights (max within ``radius``) at each hip and at
    ``lookahead`` ahead of the front hips and behind the hind hips (u along the heading,
    v to the left), z* ``body_height`` above it at the body centre, pitch and roll along
    its slopes (bounded by ``max_tilt``)."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    uv = np.concatenate([p_BH[:, :2],
                         p_BH[:, :2] + np.array([[lookahead, 0.0]] * 2 + [[-lookahead, 0.0]] * 2)])
    xy = np.asarray(p_xy, float)[:2] + uv @ R.T
    h = height_map.support_height(xy, radius)
    A = np.column_stack([np.ones(len(uv)), uv])
    a, b, cc = np.linalg.lstsq(A, h, rcond=None)[0]
    pitch = float(np.clip(-math.atan(b), -max_tilt, max_tilt))
    roll = float(np.clip(math.atan(cc), -max_tilt, max_tilt))
    return float(a) + body_height, np.array([roll, pitch, yaw])


def inward_halfplanes(tri: np.ndarray, margin: float):
    """(A (3, 2), lb (3,)) with A p >= lb exactly for points p inside triangle ``tri``
    (3, 2) by at least ``margin`` (at most 80 % of its inradius)."""
    tri = np.asarray(tri, float)
    e = np.roll(tri, -1, axis=0) - tri
    area2 = e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
    sign = 1.0 if area2 >= 0 else -1.0
    n = sign * np.column_stack([-e[:, 1], e[:, 0]])  # left normals point inside a CCW one
    n /= np.maximum(np.linalg.norm(e, axis=1), 1e-12)[:, None]
    m = min(margin, 0.8 * float(triangle_incenter(tri)[1]))
    return n, np.einsum("ij,ij->i", n, tri) + m


def body_pose_error(pose: BodyPose, p_WF: np.ndarray) -> np.ndarray:
    """(4,) distance [m] of each foot of ``pose``'s legs from its contact point p_WF (4, 3),
    by forward kinematics in numpy (for tests and checks)."""
    R = rpy_to_matrix(pose.rpy_WB)
    p_HF = leg_forward_kinematics(pose.q_joints.reshape(4, 3), ALL_LEGS)
    p_W = pose.p_WB + (p_BH + p_HF) @ R.T - np.array([0, 0, FOOT_RADIUS])
    return np.linalg.norm(p_W - np.asarray(p_WF, float), axis=1)
