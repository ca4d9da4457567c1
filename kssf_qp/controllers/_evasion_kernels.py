"""numba kernels of the evasion hot path (``evasion.py``): the per-pair frame changes
before the field evaluation and the eq. 11 / scatter / ``J^T`` work after it.

Both are plain loops over the K (control point, source) pairs; they compute exactly the
numpy expressions written in ``evasion.py``'s docstring (and its ``_numpy`` fallbacks,
used when ``KSSF_QP_NO_NUMBA=1``). Compiled on first call and cached on disk.
Source rows ``s < L`` are the robot's link sources (``link_*`` arrays), rows ``s >= L``
the external ones (``ext_*`` arrays, row ``s - L``).
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, nogil=True)
def pairs_local(L, link_T, link_vo, link_om, ext_T, ext_vo, ext_om, cp_pos, cp_vel, cp, src,
                kinetic, r, v):
    """Eqs. 3-4 per pair: ``r = R^T (r_w - p)``, ``v = R^T (v_w - v_o - omega x (r_w - p))``
    (``v = 0`` where ``kinetic[k] == 0``). Outputs ``r``, ``v`` (K, 3)."""
    for k in range(cp.shape[0]):
        c = cp[k]
        s = src[k]
        if s < L:
            T = link_T[s]
            vo = link_vo[s]
            om = link_om[s]
        else:
            T = ext_T[s - L]
            vo = ext_vo[s - L]
            om = ext_om[s - L]
        dx = cp_pos[c, 0] - T[0, 3]
        dy = cp_pos[c, 1] - T[1, 3]
        dz = cp_pos[c, 2] - T[2, 3]
        for i in range(3):
            r[k, i] = T[0, i] * dx + T[1, i] * dy + T[2, i] * dz
        if kinetic[k] != 0.0:
            wx = cp_vel[c, 0] - vo[0] - (om[1] * dz - om[2] * dy)
            wy = cp_vel[c, 1] - vo[1] - (om[2] * dx - om[0] * dz)
            wz = cp_vel[c, 2] - vo[2] - (om[0] * dy - om[1] * dx)
            for i in range(3):
                v[k, i] = T[0, i] * wx + T[1, i] * wy + T[2, i] * wz
        else:
            for i in range(3):
                v[k, i] = 0.0


@numba.njit(cache=True, nogil=True)
def pairs_displacement(L, link_T, ext_T, cp, src, human, csf, grad, floor, cp_jac, k_v,
                       arm_of_cp, dp0_pairs, dp0, dp0_h, sf_all, sf_h, qdot0):
    """Eq. 11 per pair ``R grad / (max(CSF, floor) |grad|)``, summed per control point
    (``dp0`` all sources, ``dp0_h`` human sources), ``SF`` per arm (``sf_all``, ``sf_h``)
    and ``qdot0 = k_v sum_S J_S^T dp0_S``. Returns the number of floored pairs."""
    n_floored = 0
    dp0[:] = 0.0
    dp0_h[:] = 0.0
    for k in range(cp.shape[0]):
        s = src[k]
        T = link_T[s] if s < L else ext_T[s - L]
        val = csf[k]
        if val < floor:
            val = floor
            n_floored += 1
        gx, gy, gz = grad[k, 0], grad[k, 1], grad[k, 2]
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        scale = 1.0 / (val * max(gn, 1e-300))
        c = cp[k]
        for i in range(3):
            d = (T[i, 0] * gx + T[i, 1] * gy + T[i, 2] * gz) * scale
            dp0_pairs[k, i] = d
            dp0[c, i] += d
            if human[k]:
                dp0_h[c, i] += d
    sf_all[:] = 0.0
    sf_h[:] = 0.0
    qdot0[:] = 0.0
    n = qdot0.shape[0]
    for c in range(dp0.shape[0]):
        a = arm_of_cp[c]
        sf_all[a] += math.sqrt(dp0[c, 0] ** 2 + dp0[c, 1] ** 2 + dp0[c, 2] ** 2)
        sf_h[a] += math.sqrt(dp0_h[c, 0] ** 2 + dp0_h[c, 1] ** 2 + dp0_h[c, 2] ** 2)
        for j in range(n):
            qdot0[j] += k_v * (cp_jac[c, 0, j] * dp0[c, 0] + cp_jac[c, 1, j] * dp0[c, 1]
                               + cp_jac[c, 2, j] * dp0[c, 2])
    return n_floored
