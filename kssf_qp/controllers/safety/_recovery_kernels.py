"""The arithmetic of one trajectory-generator step (:mod:`.recovery`), in two calls.

:func:`ruckig_input` turns the reference's state of motion and the target into the five
6-vectors ruckig reads (current position, velocity, acceleration, target position,
velocity; rotation DOFs as the rotation vector relative to the target), and
:func:`reference_from_output` turns ruckig's new position and velocity back into the
reference rotation and twist. :func:`log3` and :func:`exp3` are the SO(3) logarithm and
exponential (Pinocchio's ``log3``/``exp3``, tested equal to them). Written once in scalar
form: compiled with numba when it is on, the same functions run as plain Python when it is
off (``KSSF_QP_NO_NUMBA=1``), so both paths run one algorithm.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import compiled, jitable


@jitable
def _clip(x, limit):
    """``x`` clipped to ``[-limit, limit]``; NaN stays NaN (as ``np.clip``)."""
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


@jitable
def log3(M, out, o):
    """``out[o:o+3]`` = the rotation vector ``phi`` (|phi| <= pi) of the rotation (3,3)
    ``M``: ``theta = atan2(|w|, (tr M - 1) / 2)`` with ``w = vee(M - M^T) / 2``; near pi
    the axis comes from the symmetric part (``(M + M^T) / 2 - cos I = (1 - cos) a a^T``),
    its sign from ``w``."""
    w0 = 0.5 * (M[2, 1] - M[1, 2])
    w1 = 0.5 * (M[0, 2] - M[2, 0])
    w2 = 0.5 * (M[1, 0] - M[0, 1])
    c = _clip(0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0), 1.0)
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = math.atan2(s, c)
    if not theta == theta:  # a non-finite M: NaN out (the caller checks its state)
        out[o] = out[o + 1] = out[o + 2] = math.nan
        return
    if c > -0.9:  # theta < 2.69 rad: w = sin(theta) a is well conditioned
        if theta < 1e-4:
            f = 1.0 + theta * theta / 6.0  # theta / sin(theta)
        else:
            f = theta / s
        out[o], out[o + 1], out[o + 2] = f * w0, f * w1, f * w2
        return
    d0, d1, d2 = M[0, 0] - c, M[1, 1] - c, M[2, 2] - c  # (1 - cos) a_i^2
    k = 1.0 - c
    if d0 >= d1 and d0 >= d2:
        a0 = math.sqrt(max(d0, 0.0) / k)
        a1 = 0.5 * (M[0, 1] + M[1, 0]) / (k * a0)
        a2 = 0.5 * (M[0, 2] + M[2, 0]) / (k * a0)
    elif d1 >= d2:
        a1 = math.sqrt(max(d1, 0.0) / k)
        a0 = 0.5 * (M[0, 1] + M[1, 0]) / (k * a1)
        a2 = 0.5 * (M[1, 2] + M[2, 1]) / (k * a1)
    else:
        a2 = math.sqrt(max(d2, 0.0) / k)
        a0 = 0.5 * (M[0, 2] + M[2, 0]) / (k * a2)
        a1 = 0.5 * (M[1, 2] + M[2, 1]) / (k * a2)
    if a0 * w0 + a1 * w1 + a2 * w2 < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    f = theta / n
    out[o], out[o + 1], out[o + 2] = f * a0, f * a1, f * a2


@jitable
def exp3(phi, o, out):
    """``out`` (3,3) = the rotation of the rotation vector ``phi[o:o+3]`` (Rodrigues:
    ``I + sin(t)/t K + (1 - cos t)/t^2 K^2``, K = skew(phi), series below t = 1e-4)."""
    x, y, z = phi[o], phi[o + 1], phi[o + 2]
    t2 = x * x + y * y + z * z
    t = math.sqrt(t2)
    if t < 1e-4:
        A = 1.0 - t2 / 6.0
        B = 0.5 - t2 / 24.0
    else:
        A = math.sin(t) / t
        B = (1.0 - math.cos(t)) / t2
    out[0, 0] = 1.0 - B * (y * y + z * z)
    out[1, 1] = 1.0 - B * (x * x + z * z)
    out[2, 2] = 1.0 - B * (x * x + y * y)
    out[0, 1] = B * x * y - A * z
    out[1, 0] = B * x * y + A * z
    out[0, 2] = B * x * z + A * y
    out[2, 0] = B * x * z - A * y
    out[1, 2] = B * y * z - A * x
    out[2, 1] = B * y * z + A * x


@compiled
def ruckig_input(p, R, v, a, clip, T_d, twist_d, lim, buf):  # pragma: no cover - compiled
    """``buf`` (5,6) rows: ruckig's current position ``[p; log3(R R_d^T)]``, current
    velocity ``[v_lin; v_ang - omega_d]``, current acceleration ``a``, target position
    ``[p_d; 0]`` and target velocity ``[clip(v_d); 0]``. ``v``, ``a`` are clipped to
    ``lim[0]``, ``lim[1]`` (the velocity, acceleration limits) when ``clip``; the target's
    linear velocity always to ``lim[0]``."""
    M = np.empty((3, 3))  # R R_d^T
    for i in range(3):
        for j in range(3):
            M[i, j] = R[i, 0] * T_d[j, 0] + R[i, 1] * T_d[j, 1] + R[i, 2] * T_d[j, 2]
    for i in range(3):
        buf[0, i] = p[i]
    log3(M, buf[0], 3)
    for i in range(6):
        vi, ai = v[i], a[i]
        if clip:
            vi = _clip(vi, lim[0, i])
            ai = _clip(ai, lim[1, i])
        buf[1, i] = vi - twist_d[i] if i >= 3 else vi
        buf[2, i] = ai
    for i in range(3):
        buf[3, i] = T_d[i, 3]
        buf[3, 3 + i] = 0.0
        buf[4, i] = _clip(twist_d[i], lim[0, i])
        buf[4, 3 + i] = 0.0


@compiled
def reference_from_output(pos, vel, T_d, twist_d, R, v):  # pragma: no cover - compiled
    """The reference from ruckig's new position ``pos`` (6,) and velocity ``vel`` (6,):
    ``R`` (3,3) = ``exp3(pos[3:]) R_d``, ``v`` (6,) = ``[vel_lin; vel_ang + omega_d]``."""
    E = np.empty((3, 3))
    exp3(pos, 3, E)
    for i in range(3):
        for j in range(3):
            R[i, j] = E[i, 0] * T_d[0, j] + E[i, 1] * T_d[1, j] + E[i, 2] * T_d[2, j]
    for i in range(6):
        v[i] = vel[i] + twist_d[i] if i >= 3 else vel[i]


@compiled
def same_target(T_d, twist_d, last):  # pragma: no cover - compiled
    """True when ``T_d`` (4,4)'s first three rows and ``twist_d`` (6,) equal ``last``
    (18,), the target of the previous update, entry by entry; then ``last`` is unchanged,
    else it is overwritten with this target."""
    same = True
    for i in range(3):
        for j in range(4):
            if T_d[i, j] != last[4 * i + j]:
                same = False
                last[4 * i + j] = T_d[i, j]
    for i in range(6):
        if twist_d[i] != last[12 + i]:
            same = False
            last[12 + i] = twist_d[i]
    return same
