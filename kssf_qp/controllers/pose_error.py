"""The 6-D end-effector pose error used by every controller (one place).

Position error ``e_p = p_d - p`` [m] (world frame) and the unit-quaternion orientation
error of Siciliano et al. (Robotics: Modelling, Planning and Control, eq. 3.91), the
form the paper's sec. 4.2 task ``x = [position; unit quaternion]`` leads to:

    Q_err = Q_d * Q^{-1}  (the rotation R_d R^T, world frame),   e_o = vec(Q_err)

with the sign of ``Q_err`` chosen so that its scalar part is >= 0 (shortest rotation).
``|e_o| = sin(theta / 2)`` with ``theta`` in [0, pi] the angle of ``R_d R^T``, and for
small errors ``de_o/dt = (omega_d - omega) / 2`` -- so the CLIK law
``omega = omega_d + K_o e_o`` converges for any ``K_o > 0``.

The stacked error is ``e = [e_p; e_o]`` (6,), the twist ordering ``[v; omega]`` of
``Kinematics.ee_jacobian`` (LOCAL_WORLD_ALIGNED).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class PoseError(NamedTuple):
    """``error`` (6,) ``[p_d - p (m); e_o (quaternion vector part)]``; ``position_m`` =
    ``|p_d - p|`` [m]; ``angle_rad`` = rotation angle of ``R_d R^T`` in [0, pi] [rad]."""

    error: np.ndarray
    position_m: float
    angle_rad: float


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` (4,) of a rotation matrix (3, 3), ``w >= 0``.

    Shepperd's method: picks the largest of ``w, x, y, z`` as pivot, so it is accurate at
    every angle including 180 degrees.
    """
    m00, m11, m22 = R[0, 0], R[1, 1], R[2, 2]
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = math.sqrt(max(tr + 1.0, 0.0)) * 2.0
        w = 0.25 * s
        x = (R[2, 1] - R[1, 2]) / s
        y = (R[0, 2] - R[2, 0]) / s
        z = (R[1, 0] - R[0, 1]) / s
    elif m00 >= m11 and m00 >= m22:
        s = math.sqrt(max(1.0 + m00 - m11 - m22, 0.0)) * 2.0
        w = (R[2, 1] - R[1, 2]) / s
        x = 0.25 * s
        y = (R[0, 1] + R[1, 0]) / s
        z = (R[0, 2] + R[2, 0]) / s
    elif m11 >= m22:
        s = math.sqrt(max(1.0 + m11 - m00 - m22, 0.0)) * 2.0
        w = (R[0, 2] - R[2, 0]) / s
        x = (R[0, 1] + R[1, 0]) / s
        y = 0.25 * s
        z = (R[1, 2] + R[2, 1]) / s
    else:
        s = math.sqrt(max(1.0 + m22 - m00 - m11, 0.0)) * 2.0
        w = (R[1, 0] - R[0, 1]) / s
        x = (R[0, 2] + R[2, 0]) / s
        y = (R[1, 2] + R[2, 1]) / s
        z = 0.25 * s
    q = np.array([w, x, y, z])
    if w < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def orientation_error(R_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Quaternion orientation error ``e_o = vec(Q_d Q^{-1})`` (3,), world frame, ``w >= 0``."""
    return rotation_to_quaternion(R_d @ R.T)[1:]


def pose_error(T_d: np.ndarray, T: np.ndarray) -> PoseError:
    """6-D error of the actual pose ``T`` (4, 4) w.r.t. the desired ``T_d`` (4, 4)."""
    e = np.empty(6)
    e[:3] = T_d[:3, 3] - T[:3, 3]
    quat = rotation_to_quaternion(T_d[:3, :3] @ T[:3, :3].T)
    e[3:] = quat[1:]
    angle = 2.0 * math.atan2(float(np.linalg.norm(quat[1:])), float(quat[0]))
    return PoseError(e, float(np.linalg.norm(e[:3])), angle)
