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


def _quat_wxyz(m00, m01, m02, m10, m11, m12, m20, m21, m22) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` of the rotation matrix with entries ``mij``
    (Python floats), ``w >= 0``.

    Shepperd's method: picks the largest of ``w, x, y, z`` as pivot, so it is accurate at
    every angle including 180 degrees. Plain float arithmetic: this runs every tick and
    numpy's per-element indexing of a 3x3 costs more than the arithmetic.
    """
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = math.sqrt(max(tr + 1.0, 0.0)) * 2.0
        w = 0.25 * s
        x = (m21 - m12) / s
        y = (m02 - m20) / s
        z = (m10 - m01) / s
    elif m00 >= m11 and m00 >= m22:
        s = math.sqrt(max(1.0 + m00 - m11 - m22, 0.0)) * 2.0
        w = (m21 - m12) / s
        x = 0.25 * s
        y = (m01 + m10) / s
        z = (m02 + m20) / s
    elif m11 >= m22:
        s = math.sqrt(max(1.0 + m11 - m00 - m22, 0.0)) * 2.0
        w = (m02 - m20) / s
        x = (m01 + m10) / s
        y = 0.25 * s
        z = (m12 + m21) / s
    else:
        s = math.sqrt(max(1.0 + m22 - m00 - m11, 0.0)) * 2.0
        w = (m10 - m01) / s
        x = (m02 + m20) / s
        y = (m12 + m21) / s
        z = 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    nq = math.sqrt(w * w + x * x + y * y + z * z)
    return w / nq, x / nq, y / nq, z / nq


def _rdrt(a: list, b: list) -> tuple[float, ...]:
    """Row-major entries of ``R_a R_b^T`` (3, 3) from nested lists of two poses."""
    a0, a1, a2 = a[0], a[1], a[2]
    b0, b1, b2 = b[0], b[1], b[2]
    return tuple(ai[0] * bj[0] + ai[1] * bj[1] + ai[2] * bj[2]
                 for ai in (a0, a1, a2) for bj in (b0, b1, b2))


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` (4,) of a rotation matrix (3, 3), ``w >= 0``
    (Shepperd's method, see :func:`_quat_wxyz`)."""
    r = np.asarray(R, dtype=float)[:3, :3].tolist()
    return np.array(_quat_wxyz(*r[0], *r[1], *r[2]))


def orientation_error(R_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Quaternion orientation error ``e_o = vec(Q_d Q^{-1})`` (3,), world frame, ``w >= 0``."""
    a = np.asarray(R_d, dtype=float).tolist()
    b = np.asarray(R, dtype=float).tolist()
    return np.array(_quat_wxyz(*_rdrt(a, b))[1:])


def pose_error(T_d: np.ndarray, T: np.ndarray) -> PoseError:
    """6-D error of the actual pose ``T`` (4, 4) w.r.t. the desired ``T_d`` (4, 4)."""
    a = np.asarray(T_d, dtype=float).tolist()
    b = np.asarray(T, dtype=float).tolist()
    w, x, y, z = _quat_wxyz(*_rdrt(a, b))
    ex, ey, ez = a[0][3] - b[0][3], a[1][3] - b[1][3], a[2][3] - b[2][3]
    angle = 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    return PoseError(np.array((ex, ey, ez, x, y, z)), math.sqrt(ex * ex + ey * ey + ez * ez),
                     angle)
