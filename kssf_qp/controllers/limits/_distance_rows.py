"""numba kernel of the distance constraint (``distance.py``): pairs and rows in one call.

:func:`damper_rows` unpacks the tick's box sources, finds the (capsule, box) and
(capsule, capsule) pairs within ``d_i`` (:func:`kssf_qp.robot._distance_kernels.distance_pairs`)
and writes one velocity-damper row per pair; :func:`damper_rows_np` is the numpy
reference (the formulas of ``distance.py``'s docstring written out with explicit
witness-point Jacobians). A box source's row uses the distance ``d - tau max(n^T v_s,
0)`` with its lookahead time ``tau`` (column 28; ``distance.py``).
"""

from __future__ import annotations

import numpy as np

from kssf_qp._jit import njit
from kssf_qp.robot import _distance_kernels as dk

#: floats per source in the packed source array: T_wl (16), v_o (3), omega (3), box
#: centre in frame l (3), half extents (3), lookahead time [s] (1)
SRC_COLS = 29


def unpack_sources_np(S: np.ndarray):
    """(box_T (B,4,4), box_h (B,3), p_wl, v_o, omega (B,3)) from the packed sources."""
    S = np.asarray(S, dtype=float).reshape(-1, SRC_COLS)
    T = S[:, :16].reshape(-1, 4, 4)
    box_T = T.copy()
    box_T[:, :3, 3] = T[:, :3, 3] + np.einsum("bij,bj->bi", T[:, :3, :3], S[:, 22:25])
    return box_T, S[:, 25:28].copy(), T[:, :3, 3].copy(), S[:, 16:19].copy(), S[:, 19:22].copy()


def witness_row_np(J6: np.ndarray, o: np.ndarray, w: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``n^T J_w`` (n_q,) for the point ``w`` rigid with a frame at ``o`` whose
    LOCAL_WORLD_ALIGNED Jacobian is ``J6`` (6, n_q): ``J_w = J_v - skew(w - o) J_omega``."""
    r = np.asarray(w, dtype=float) - o
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return n @ (J6[:3] - skew @ J6[3:])


def damper_rows_np(E, radius, cap_o, cap_J, S, pairs, d_i, d_s, xi, slack_weight):
    """The numpy reference of :func:`damper_rows`: ``(G, h, w, pairs)`` with the
    :class:`~kssf_qp.robot._distance_kernels.PairResult` of the tick."""
    box_T, box_h, p_wl, v_o, om = unpack_sources_np(S)
    pr = dk.distance_pairs_np(E, radius, box_T, box_h, pairs, d_i)
    m, nq = len(pr.d), cap_J.shape[2]
    G, h = np.zeros((m, nq)), np.zeros(m)
    for k in range(m):
        c, b, n = pr.capsule[k], pr.other[k], pr.n[k]
        rate = xi * (pr.d[k] - d_s) / (d_i - d_s)
        row = witness_row_np(cap_J[c], cap_o[c], pr.w_robot[k], n)
        if pr.kind[k] == dk.KIND_BOX:
            v_s = v_o[b] + np.cross(om[b], pr.w_other[k] - p_wl[b])
            nv = n @ v_s
            tau = np.asarray(S, dtype=float).reshape(-1, SRC_COLS)[b, 28]
            G[k], h[k] = -row, rate - nv - xi / (d_i - d_s) * tau * max(nv, 0.0)
        else:
            G[k] = -(row - witness_row_np(cap_J[b], cap_o[b], pr.w_other[k], n))
            h[k] = rate
    return G, h, np.where(h < 0.0, slack_weight, 0.0), pr


@njit(inline="always")
def _row(J, o, c, wx, wy, wz, nx, ny, nz, sign, G, k):  # pragma: no cover - compiled
    """G[k] += sign * n^T J_w for the witness w on capsule c: n^T J_v + (r x n)^T J_omega,
    r = w - o[c]."""
    rx, ry, rz = wx - o[c, 0], wy - o[c, 1], wz - o[c, 2]
    ax, ay, az = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx
    for q in range(J.shape[2]):
        G[k, q] += sign * (nx * J[c, 0, q] + ny * J[c, 1, q] + nz * J[c, 2, q]
                           + ax * J[c, 3, q] + ay * J[c, 4, q] + az * J[c, 5, q])  # fmt: skip


@njit
def damper_rows(E, radius, cap_o, cap_J, S, pairs, d_i, d_s, xi, slack_weight, oi, of, G, h,
                w):  # pragma: no cover - compiled
    """Rows ``G qdot <= h`` of every pair within ``d_i``; returns ``(m, d_min)``.

    ``E`` (C,2,3), ``radius`` (C,), ``cap_o`` (C,3), ``cap_J`` (C,6,n) from the
    kinematics; ``S`` (B, SRC_COLS) packed sources; ``pairs`` (K,2) arm-arm capsule
    pairs. Outputs (at least ``C B + K`` rows each): ``oi``/``of`` the pair records of
    :func:`distance_pairs`, ``G`` (., n), ``h``, ``w`` (slack weights). ``d_min`` is the
    smallest pair distance (+inf without pairs)."""
    B = S.shape[0]
    T = np.empty((B, 4, 4))
    H = np.empty((B, 3))
    for b in range(B):
        for i in range(4):
            for j in range(4):
                T[b, i, j] = S[b, 4 * i + j]
        for i in range(3):  # box centre = p_wl + R_wl c_l
            r = 4 * i
            T[b, i, 3] += S[b, r] * S[b, 22] + S[b, r + 1] * S[b, 23] + S[b, r + 2] * S[b, 24]
            H[b, i] = S[b, 25 + i]
    m = dk.distance_pairs(E, radius, T, H, pairs, d_i, oi, of)
    scale = xi / (d_i - d_s)
    d_min = np.inf
    for k in range(m):
        c, o2, kind = oi[k, 0], oi[k, 1], oi[k, 2]
        d = of[k, 0]
        d_min = min(d_min, d)
        nx, ny, nz = of[k, 7], of[k, 8], of[k, 9]
        for q in range(G.shape[1]):
            G[k, q] = 0.0
        _row(cap_J, cap_o, c, of[k, 1], of[k, 2], of[k, 3], nx, ny, nz, -1.0, G, k)
        hk = scale * (d - d_s)
        if kind == dk.KIND_BOX:  # v_s = v_o + omega x (w_src - p_wl)
            rx, ry, rz = of[k, 4] - S[o2, 3], of[k, 5] - S[o2, 7], of[k, 6] - S[o2, 11]
            ox, oy, oz = S[o2, 19], S[o2, 20], S[o2, 21]
            vx = S[o2, 16] + (oy * rz - oz * ry)
            vy = S[o2, 17] + (oz * rx - ox * rz)
            vz = S[o2, 18] + (ox * ry - oy * rx)
            nv = nx * vx + ny * vy + nz * vz
            hk -= nv + scale * S[o2, 28] * max(nv, 0.0)  # lookahead: d - tau n^T v_s
        else:
            _row(cap_J, cap_o, o2, of[k, 4], of[k, 5], of[k, 6], nx, ny, nz, 1.0, G, k)
        h[k] = hk
        w[k] = slack_weight if hk < 0.0 else 0.0
    return m, d_min
