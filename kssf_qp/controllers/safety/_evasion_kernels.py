"""numba kernel of the evasion hot path (``evasion.py``): one call per tick.

:func:`evasion_tick` loops over the K (control point, source) pairs and computes exactly
the numpy reference ``Evasion._compute_numpy`` (the formulas of ``evasion.py``'s
docstring): eqs. 3-4, eq. 2 velocity admissibility, CSF and its gradient (the field
layer's per-row function :func:`kssf_qp.field._numba_kernel.csf_row` over the bank's
stacked parameter rows), the CSF floor, eq. 11, the per-control-point sums, SF per arm and
``qdot0``. Compiled on first call and cached on disk.

Source rows ``s < L`` are the robot's link sources (``link_*`` arrays), rows ``s >= L``
the external ones (``ext_*`` arrays, row ``s - L``); row ``s`` is also the bank's field
row (the bank stacks ``[link fields, external fields]``).
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import njit
from kssf_qp.field._numba_kernel import csf_row
from kssf_qp.field.evaluate import GAMMA, RADIUS

#: :func:`evasion_tick` status codes (first entry of its return value).
OK, NONFINITE_INPUT, NONFINITE_OUTPUT = 0, 1, 2


@njit
def _frames(T, vo, om, fr, row0):
    """Rows ``row0 + i`` of ``fr`` = ``R_wl`` (row-major, 9) | ``p_wl`` | ``v_o`` | ``omega``
    of ``T[i] (4, 4)``, ``vo[i]``, ``om[i]`` (a scalar-indexed copy for the pair loop)."""
    for i in range(T.shape[0]):
        f = fr[row0 + i]
        for a in range(3):
            for b in range(3):
                f[3 * a + b] = T[i, a, b]
            f[9 + a] = T[i, a, 3]
            f[12 + a] = vo[i, a]
            f[15 + a] = om[i, a]


@njit(error_model="numpy")
def evasion_tick(L, link_T, link_vo, link_om, ext_T, ext_vo, ext_om, cp_pos, cp_vel, cp_jac,
                 pairs, arm_of_cp, params, floor, k_v, sf_human, dp0_pairs, csf, dp0, sf,
                 qdot0, guard, self_range):
    """One tick of evasion; returns ``(status, n_floored, n_saturated)``.

    Inputs: link source poses/twists ``link_T (L, 4, 4)``, ``link_vo``, ``link_om (L, 3)``
    and the external ones ``ext_* (E, ...)`` (world, [m], [m/s], [rad/s]);
    ``cp_pos``, ``cp_vel (P, 3)``, ``cp_jac (P, 3, n)`` of the control points;
    ``pairs (K, 4)`` int: control point, source row, kinetic flag (0: static, ``v = 0``),
    human flag; ``arm_of_cp (P,)`` arm index; ``params (L + E, N_PARAMS)`` field rows;
    ``floor`` the CSF floor; ``k_v`` the gain of ``qdot0``; ``sf_human`` true: SF sums
    human sources only; ``guard`` true: a kinetostatic gradient pointing toward the
    source's centroid (``g . (r - m1) < 0``) is replaced by the static one ``2 gamma (r -
    m1)``; ``self_range`` [m]: link-source pairs (``s < L``) with ``|r - m1| >
    self_range`` contribute nothing (``inf``: all count).

    Per pair ``k`` (``c``, ``s`` = ``pairs[k, :2]``):

    * ``r = R^T (r_w - p)``, ``v = R^T (v_w - v_o - omega x (r_w - p))`` (eqs. 3-4);
    * eq. 2: ``v`` scaled to at most ``gamma / (|r - m1| + R)`` (counted: ``n_saturated``);
    * ``csf[k] = CSF(r, v)``, ``g = grad CSF`` (eq. 6, Remark 2);
    * ``dp0_pairs[k] = R g / (max(CSF, floor) max(|g|, 1e-300))`` (eq. 11; ``n_floored``
      counts CSF < floor).

    Then ``dp0[c] = sum_k dp0_pairs[k]``, ``sf[a] = sum_{c in a} |dp0[c]|`` (with
    ``sf_human``: ``|dp0_h[c]|``, ``dp0_h`` the sums over human pairs only) and
    ``qdot0 = k_v sum_c J_c^T dp0[c]``, all overwritten.

    ``status``: ``OK``; ``NONFINITE_INPUT`` if some pair's ``r`` or ``v`` is not finite
    (the outputs are then meaningless; the field bank would have rejected that input);
    ``NONFINITE_OUTPUT`` if ``qdot0`` or ``sf`` is not finite.
    """
    fr = np.empty((params.shape[0], 18))
    _frames(link_T, link_vo, link_om, fr, 0)
    _frames(ext_T, ext_vo, ext_om, fr, L)
    n_floored = 0
    n_sat = 0
    bad = 0.0  # 0 * x is nan for x = +-inf or nan, 0 otherwise
    dp0[:] = 0.0
    dp0_h = np.zeros(dp0.shape)
    for k in range(pairs.shape[0]):
        c = pairs[k, 0]
        s = pairs[k, 1]
        dx = cp_pos[c, 0] - fr[s, 9]
        dy = cp_pos[c, 1] - fr[s, 10]
        dz = cp_pos[c, 2] - fr[s, 11]
        rx = fr[s, 0] * dx + fr[s, 3] * dy + fr[s, 6] * dz  # eq. 3
        ry = fr[s, 1] * dx + fr[s, 4] * dy + fr[s, 7] * dz
        rz = fr[s, 2] * dx + fr[s, 5] * dy + fr[s, 8] * dz
        vx = 0.0
        vy = 0.0
        vz = 0.0
        if pairs[k, 2] != 0:  # eq. 4
            wx = cp_vel[c, 0] - fr[s, 12] - (fr[s, 16] * dz - fr[s, 17] * dy)
            wy = cp_vel[c, 1] - fr[s, 13] - (fr[s, 17] * dx - fr[s, 15] * dz)
            wz = cp_vel[c, 2] - fr[s, 14] - (fr[s, 15] * dy - fr[s, 16] * dx)
            vx = fr[s, 0] * wx + fr[s, 3] * wy + fr[s, 6] * wz
            vy = fr[s, 1] * wx + fr[s, 4] * wy + fr[s, 7] * wz
            vz = fr[s, 2] * wx + fr[s, 5] * wy + fr[s, 8] * wz
            # eq. 2: |v| <= gamma / (|r - m1| + R)
            ux = rx - params[s, 0]
            uy = ry - params[s, 1]
            uz = rz - params[s, 2]
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            limit = params[s, GAMMA] / (math.sqrt(ux * ux + uy * uy + uz * uz) + params[s, RADIUS])
            if speed > limit:
                f = limit / speed
                vx *= f
                vy *= f
                vz *= f
                n_sat += 1
        bad += 0.0 * (rx + ry + rz + vx + vy + vz)
        val, gx, gy, gz = csf_row(params, s, rx, ry, rz, vx, vy, vz)
        csf[k] = val
        ux = rx - params[s, 0]
        uy = ry - params[s, 1]
        uz = rz - params[s, 2]
        if s < L and ux * ux + uy * uy + uz * uz > self_range * self_range:
            for i in range(3):  # the other arm is out of the activation range
                dp0_pairs[k, i] = 0.0
            continue
        if guard and pairs[k, 2] != 0 and gx * ux + gy * uy + gz * uz < 0.0:
            g2 = 2.0 * params[s, GAMMA]  # the static gradient 2 gamma (r - m1)
            gx, gy, gz = g2 * ux, g2 * uy, g2 * uz
        if val < floor:
            val = floor
            n_floored += 1
        scale = 1.0 / (val * max(math.sqrt(gx * gx + gy * gy + gz * gz), 1e-300))
        human = pairs[k, 3] != 0
        for i in range(3):  # eq. 11, world frame
            d = (fr[s, 3 * i] * gx + fr[s, 3 * i + 1] * gy + fr[s, 3 * i + 2] * gz) * scale
            dp0_pairs[k, i] = d
            dp0[c, i] += d
            if human:
                dp0_h[c, i] += d
    if bad != 0.0:
        return NONFINITE_INPUT, n_floored, n_sat
    sf[:] = 0.0
    qdot0[:] = 0.0
    n = qdot0.shape[0]
    for c in range(dp0.shape[0]):
        if sf_human:
            x, y, z = dp0_h[c, 0], dp0_h[c, 1], dp0_h[c, 2]
        else:
            x, y, z = dp0[c, 0], dp0[c, 1], dp0[c, 2]
        sf[arm_of_cp[c]] += math.sqrt(x * x + y * y + z * z)
        for j in range(n):
            qdot0[j] += k_v * (cp_jac[c, 0, j] * dp0[c, 0] + cp_jac[c, 1, j] * dp0[c, 1]
                               + cp_jac[c, 2, j] * dp0[c, 2])
    acc = 0.0
    for j in range(n):
        acc += qdot0[j]
    for a in range(sf.shape[0]):
        acc += sf[a]
    if acc - acc != 0.0:
        return NONFINITE_OUTPUT, n_floored, n_sat
    return OK, n_floored, n_sat
