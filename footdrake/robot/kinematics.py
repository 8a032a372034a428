"""Vectorised rigid-body helpers: roll-pitch-yaw rotations and feet in the body frame."""

from __future__ import annotations

import numpy as np

from footdrake.robot.model import FOOT_RADIUS, legs_inverse_kinematics


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation R_WB = Rz(yaw) Ry(pitch) Rx(roll), Drake's RollPitchYaw order."""
    rpy = np.asarray(rpy, float)
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def feet_in_body(p_WF: np.ndarray, p_WB: np.ndarray, rpy_WB: np.ndarray) -> np.ndarray:
    """Foot-sphere centres in the body frame for footholds p_WF (..., k, 3) on the surface."""
    R = rpy_to_matrix(rpy_WB)  # (..., 3, 3)
    d = np.asarray(p_WF, float) + np.array([0.0, 0.0, FOOT_RADIUS]) - np.asarray(p_WB)[..., None, :]
    return np.einsum("...ji,...kj->...ki", R, d)


def feet_reachable(p_WF: np.ndarray, p_WB: np.ndarray, rpy_WB: np.ndarray,
                   limits_margin: float = 0.05, reach_margin: float = 0.005) -> np.ndarray:
    """(..., 4) whether each foothold is reachable from the body pose, with margins on the
    joint limits [rad] and on full leg extension [m]."""
    from footdrake.robot.model import SHANK_LENGTH, THIGH_LENGTH, p_BH

    p_BF = feet_in_body(p_WF, p_WB, rpy_WB)
    _, ok = legs_inverse_kinematics(p_BF, limits_margin)
    dist = np.linalg.norm(p_BF - p_BH, axis=-1)
    return ok & (dist <= THIGH_LENGTH + SHANK_LENGTH - reach_margin) & (dist >= 0.04)
