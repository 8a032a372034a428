"""The quadruped's model file and its kinematic constants (mirroring models/quadruped.urdf).

Monogram notation as in Drake: ``p_BH`` is the position of a hip H in the body frame B,
``p_WF`` a foot F in the world W.  Legs are always ordered ``LF RF LH RH``.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from footdrake.errors import InputError
from footdrake.fastmath import clip_inplace

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
ALL_LEGS = np.arange(len(LEGS))
"""The leg indices 0 ... 3, for calls that take one leg index per foot (read-only)."""
ALL_LEGS.setflags(write=False)
JOINTS_PER_LEG: tuple[str, ...] = ("hip_roll", "hip_pitch", "knee")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in JOINTS_PER_LEG)
FOOT_FRAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEGS)
BODY_NAME = "body"
MODEL_NAME = "quadruped"

# Geometry (metres), as in the URDF.
BODY_SIZE = np.array([0.30, 0.18, 0.04])
THIGH_LENGTH = 0.065
SHANK_LENGTH = 0.065
FOOT_RADIUS = 0.01
LEG_RADIUS = 0.009
"""The thigh capsule's radius, the thicker of a leg's two (the shank's is 0.007)."""
# Hip (roll and pitch axes intersect) in the body frame, rows in LEGS order.
p_BH = np.array([[0.12, 0.09, 0.0], [0.12, -0.09, 0.0], [-0.12, 0.09, 0.0], [-0.12, -0.09, 0.0]])
IS_FRONT = np.array([True, True, False, False])

# Table 1 of the paper: (lower, upper) for hip roll, hip pitch, knee.
FRONT_LIMITS = np.array([[-0.6, 0.6], [-3.5, 2.4], [-3.1, 1.0]])
HIND_LIMITS = np.array([[-0.6, 0.6], [-2.4, 3.5], [-1.0, 3.1]])
JOINT_LIMITS = np.stack([FRONT_LIMITS if f else HIND_LIMITS for f in IS_FRONT])  # (4, 3, 2)

ROBOT_ENV = "FOOTDRAKE_URDF"
"""Environment variable naming another robot file to use instead of models/quadruped.urdf
(read once, when this module is imported; docs/robot-and-diagram.md#another-robot-file)."""


def urdf_path() -> Path:
    """The robot file: $FOOTDRAKE_URDF as it was when this module was imported (the legs'
    joint directions below come from the same file), else models/quadruped.urdf."""
    return _URDF_PATH


def bundled_urdf_path() -> Path:
    """Path of models/quadruped.urdf, from a checkout or an installed wheel."""
    return Path(str(resources.files("footdrake.models").joinpath("quadruped.urdf")))


def joint_directions(urdf_text: str, source: str = "robot file") -> tuple[np.ndarray, np.ndarray]:
    """(AXIS_SIGN, KNEE_SIGN), each (4,), read from a robot file's text.

    AXIS_SIGN: the sign of each leg's hip-pitch and knee axes along the body's y axis (the
    two must agree): a joint coordinate is AXIS_SIGN times the angle about +y.
    KNEE_SIGN: the side each knee bends to, about +y: the side of the knee's longer range
    (Table 1's knees bend up to 3.1 rad one way and 1.0 rad the other).  -1 puts the knee
    behind the hip-foot line (pointing back), +1 ahead of it (pointing forward).
    InputError(source, ...) where the file does not have these joints so.
    """
    try:
        root = ElementTree.fromstring(urdf_text)
    except ElementTree.ParseError as e:
        raise InputError(source, "xml", str(e)) from None
    joints = {j.get("name"): j for j in root.findall("joint")}  # not transmissions' joints
    axis, knee = np.empty(4), np.empty(4)
    for i, leg in enumerate(LEGS):
        signs = []
        for name in (f"{leg}_hip_pitch", f"{leg}_knee"):
            joint = joints.get(name)
            a = None if joint is None else joint.find("axis")
            xyz = None if a is None else a.get("xyz", "").split()
            if xyz is None or len(xyz) != 3:
                raise InputError(source, name, "missing, or without an axis of three numbers")
            try:
                v = np.array([float(c) for c in xyz])
            except ValueError:
                raise InputError(source, name, f"axis {a.get('xyz')!r} is not three numbers") \
                    from None
            if not (v[0] == 0 and v[2] == 0 and abs(v[1]) == 1):
                raise InputError(source, name, f"axis {a.get('xyz')!r} must be 0 1 0 or 0 -1 0 "
                                               "(footdrake's closed-form leg)")
            signs.append(v[1])
        if signs[0] != signs[1]:
            raise InputError(source, f"{leg}_knee", "axis must turn the way the leg's hip "
                                                    "pitch axis does")
        limit = joints[f"{leg}_knee"].find("limit")
        try:
            lower, upper = float(limit.get("lower")), float(limit.get("upper"))
        except (AttributeError, TypeError, ValueError):
            raise InputError(source, f"{leg}_knee", "needs a limit with lower and upper") \
                from None
        axis[i] = signs[0]
        knee[i] = axis[i] * (1.0 if upper > -lower else -1.0)
    return axis, knee


def _load_joint_directions():
    path = _URDF_PATH
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"{ROBOT_ENV}={path}" if os.environ.get(ROBOT_ENV) else str(path),
                         "file", e.strerror or str(e)) from None
    return joint_directions(text, str(path))


_URDF_PATH = Path(os.environ[ROBOT_ENV]) if os.environ.get(ROBOT_ENV) else bundled_urdf_path()
AXIS_SIGN, KNEE_SIGN = _load_joint_directions()
"""Per leg (LEGS order), from the robot file: the sign of its hip-pitch and knee axes along
the body's y axis, and the side its knee bends to about +y (joint_directions).  The bundled
robot's front knees point back and its hind knees forward, toward the body centre, as on
LittleDog; a hind knee pointing forward meets the riser of a step that leg climbs
(docs/limitations.md#the-second-hind-leg-onto-a-step)."""
AXIS_SIGN.setflags(write=False)
KNEE_SIGN.setflags(write=False)

BODY_MASS = 1.8
TOTAL_MASS = 2.7


_BOUNDS: dict[tuple, tuple] = {}


def limit_bounds(leg, limits_margin: float) -> tuple:
    """Per joint (hip roll, hip pitch, knee), the (lower, upper) bounds of Table 1's limits
    narrowed by ``limits_margin`` [rad], for legs ``leg`` (an index or an array of them):
    read-only arrays of leg's shape.  Kept for a single leg or a few (a decision asks
    for the same ones every time); larger leg arrays (the oracle's search) are not kept."""
    if not isinstance(leg, np.ndarray | int | np.integer):
        leg = np.asarray(leg)  # a list or tuple of legs
    small = not isinstance(leg, np.ndarray) or leg.size <= _KEPT_LEGS
    key = ((leg.shape, leg.dtype.str, leg.tobytes()) if isinstance(leg, np.ndarray) else int(leg),
           float(limits_margin))
    if small and key in _BOUNDS:
        return _BOUNDS[key]
    lim = JOINT_LIMITS[leg]
    bounds = tuple((lim[..., j, 0] + limits_margin, lim[..., j, 1] - limits_margin)
                   for j in range(3))
    for pair in bounds:
        for b in pair:
            b.setflags(write=False)
    if small:
        _BOUNDS[key] = bounds
    return bounds


_KEPT_LEGS = 8
"""limit_bounds keeps the bounds of leg arrays up to this size."""


def within_limits(angles, bounds, ok: np.ndarray) -> np.ndarray:
    """``ok`` (a bool array, written in place and returned) and-ed with whether the three
    joint angles ``angles`` (hip roll, hip pitch, knee: arrays broadcasting to ``ok``) lie
    inside their ``bounds`` (limit_bounds)."""
    # Joint by joint on the angles' own contiguous arrays: a test over a (..., 3) array and
    # its .all(-1) cost several times more (footdrake/fastmath.py).
    for angle, (lo, hi) in zip(angles, bounds, strict=True):
        ok &= angle >= lo
        ok &= angle <= hi
    return ok


def body_bottom_points(nx: int, ny: int, grow: float = 0.0) -> np.ndarray:
    """(nx * ny, 3) points of the body box's bottom face, grown by ``grow`` on every side,
    on an nx x ny grid spanning it (corners included), in the body frame."""
    size = BODY_SIZE[:2] + 2 * grow
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, nx) * size[0], np.linspace(-0.5, 0.5, ny) * size[1],
                       indexing="ij")
    return np.stack([x.ravel(), y.ravel(), np.full(x.size, -0.5 * BODY_SIZE[2])], -1)


def leg_forward_kinematics(q_leg: np.ndarray, leg) -> np.ndarray:
    """Foot centre relative to its hip, in the body frame, for joint angles q_leg (..., 3) of
    legs ``leg`` (an index, or indices broadcasting against q_leg[..., 0])."""
    q_leg = np.asarray(q_leg, dtype=float)
    sign = AXIS_SIGN[leg]
    phi, t1, t2 = q_leg[..., 0], sign * q_leg[..., 1], sign * q_leg[..., 2]
    vx = -THIGH_LENGTH * np.sin(t1) - SHANK_LENGTH * np.sin(t1 + t2)
    vz = -THIGH_LENGTH * np.cos(t1) - SHANK_LENGTH * np.cos(t1 + t2)
    return np.stack([vx, -np.sin(phi) * vz, np.cos(phi) * vz], axis=-1)


def leg_inverse_kinematics(p_HF: np.ndarray, leg):
    """Closed-form 3-DoF leg IK: the test oracle and initial guess for Drake IK.

    Args:
      p_HF: (..., 3) foot centre relative to the hip, in the body frame.
      leg: the leg index, or indices broadcasting against p_HF[..., 0].

    Returns:
      (q, in_reach): joint angles (..., 3) and whether the point is within reach (Table 1's
      limits are not tested here: legs_inverse_kinematics does).  Out-of-reach points are
      clipped to full extension.
    """
    phi, t1, t2, _, in_reach = leg_ik_angles(p_HF, leg)
    return np.stack([phi, t1, t2], axis=-1), in_reach


def leg_ik_angles(p_HF: np.ndarray, leg):
    """leg_inverse_kinematics as separate arrays of joint coordinates, for callers that test
    each joint: (hip roll, hip pitch, knee, squared hip-to-foot distance, in reach), each
    (...)."""
    phi, t1, t2, d2, in_reach = leg_ik_geometry(p_HF, KNEE_SIGN[leg])
    sign = AXIS_SIGN[leg]
    return phi, sign * t1, sign * t2, d2, in_reach


def leg_ik_geometry(p_HF: np.ndarray, knee_sign: np.ndarray | float):
    """The closed-form leg's angles about the body's +y axis (whatever way the leg's joints
    turn): (hip roll, hip pitch, knee, squared hip-to-foot distance, in reach), each (...),
    with the knee bent to the side of ``knee_sign`` (KNEE_SIGN)."""
    # One coordinate per contiguous array: ufuncs over strided views of (..., 3) run
    # several times slower (the planner calls this for hundreds of points per decision).
    p = np.asarray(p_HF, dtype=float)
    x, y, z = p.transpose(p.ndim - 1, *range(p.ndim - 1)).copy()
    phi = np.arctan2(y, -z)
    r = np.hypot(y, z)
    d2 = x * x + r * r
    c2 = (d2 - THIGH_LENGTH**2 - SHANK_LENGTH**2) / (2 * THIGH_LENGTH * SHANK_LENGTH)
    in_reach = (np.abs(c2) <= 1.0) & (z < 0)
    c2 = clip_inplace(c2, -1.0, 1.0)
    t2 = knee_sign * np.arccos(c2)
    # The knee's sine and cosine from c2 itself (cos t2 = c2), not from t2.
    s2 = knee_sign * np.sqrt(1.0 - c2 * c2)
    t1 = np.arctan2(-x, r) - np.arctan2(SHANK_LENGTH * s2, THIGH_LENGTH + SHANK_LENGTH * c2)
    return phi, t1, t2, d2, in_reach


def legs_inverse_kinematics(p_BF: np.ndarray, limits_margin: float = 0.0):
    """Closed-form IK for feet given in the body frame.

    Args:
      p_BF: (..., 4, 3) foot centres in the body frame, legs in LEGS order.
      limits_margin: how far inside Table 1's limits a solution must be to count as ok.

    Returns:
      (q, ok): q (..., 4, 3) joint angles; ok (..., 4) reachable and within limits.
    """
    p_HF = np.asarray(p_BF, dtype=float) - p_BH
    q, ok = leg_inverse_kinematics(p_HF, ALL_LEGS)
    return q, within_limits(np.moveaxis(q, -1, 0), limit_bounds(ALL_LEGS, limits_margin), ok)
