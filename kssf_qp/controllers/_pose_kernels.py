"""Compiled pose kernels shared by the controllers' kernels (the hqp cascade's task rows,
``_cascade_kernels.fill_rows``, and the CLIK tick, ``_clik_kernels.clik_tick``).

:func:`pose_error6` is the 6-D pose error of :func:`kssf_qp.controllers.pose_error.pose_error`
(its numpy reference, tested against it) for two homogeneous (4, 4) poses.
"""

from __future__ import annotations

import math

from kssf_qp._jit import njit


@njit
def pose_error6(Td, T, e):
    """The 6-D pose error of ``pose_error.pose_error`` into ``e`` (6,): ``[p_d - p;
    vec(Q_d Q^{-1})]`` with the scalar part >= 0 (Shepperd's method, same branches)."""
    m00 = Td[0, 0] * T[0, 0] + Td[0, 1] * T[0, 1] + Td[0, 2] * T[0, 2]
    m01 = Td[0, 0] * T[1, 0] + Td[0, 1] * T[1, 1] + Td[0, 2] * T[1, 2]
    m02 = Td[0, 0] * T[2, 0] + Td[0, 1] * T[2, 1] + Td[0, 2] * T[2, 2]
    m10 = Td[1, 0] * T[0, 0] + Td[1, 1] * T[0, 1] + Td[1, 2] * T[0, 2]
    m11 = Td[1, 0] * T[1, 0] + Td[1, 1] * T[1, 1] + Td[1, 2] * T[1, 2]
    m12 = Td[1, 0] * T[2, 0] + Td[1, 1] * T[2, 1] + Td[1, 2] * T[2, 2]
    m20 = Td[2, 0] * T[0, 0] + Td[2, 1] * T[0, 1] + Td[2, 2] * T[0, 2]
    m21 = Td[2, 0] * T[1, 0] + Td[2, 1] * T[1, 1] + Td[2, 2] * T[1, 2]
    m22 = Td[2, 0] * T[2, 0] + Td[2, 1] * T[2, 1] + Td[2, 2] * T[2, 2]
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        s = math.sqrt(max(tr + 1.0, 0.0)) * 2.0
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 >= m11 and m00 >= m22:
        s = math.sqrt(max(1.0 + m00 - m11 - m22, 0.0)) * 2.0
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 >= m22:
        s = math.sqrt(max(1.0 + m11 - m00 - m22, 0.0)) * 2.0
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = math.sqrt(max(1.0 + m22 - m00 - m11, 0.0)) * 2.0
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    nq = math.sqrt(w * w + x * x + y * y + z * z)
    for i in range(3):
        e[i] = Td[i, 3] - T[i, 3]
    e[3], e[4], e[5] = x / nq, y / nq, z / nq
