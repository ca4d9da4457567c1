"""numba kernel of the static field barrier's rows (``field_barrier.py``), one call per tick.

For the static field (eq. 7) ``CSF = gamma (|r - m1|^2 + tr Cov)`` the barrier needs no
field evaluation: ``h = gamma (|r_w - c_w|^2 - rho^2)`` with ``c_w = p + R m1`` the
source's surface centroid in the world (the field is rotation invariant), and its world
gradient is ``2 gamma (r_w - c_w)``. Same numbers as ``FieldBarrierLimit``'s numpy path
(tested equal).
"""

from __future__ import annotations

from kssf_qp._jit import njit


@njit
def static_barrier_rows(r_w, J, R, p, v_o, omega, m1, gamma, rho, alpha, reach, slack_w,
                        G, h, w, pair):
    """Rows of every (control point, source) pair with ``|r_w - c_w| < reach`` into ``G``
    (K, n), ``h``, ``w`` (K,) and ``pair`` (K, 2) = (point, source); returns K.

    ``r_w`` (P, 3), ``J`` (P, 3, n); per source ``R`` (S, 3, 3), ``p``, ``v_o``, ``omega``,
    ``m1`` (S, 3) (``m1`` in the source's body frame), ``gamma`` (S,). The outputs must
    hold P S rows."""
    P, n = J.shape[0], J.shape[2]
    S = p.shape[0]
    K = 0
    for s in range(S):
        c0 = p[s, 0] + R[s, 0, 0] * m1[s, 0] + R[s, 0, 1] * m1[s, 1] + R[s, 0, 2] * m1[s, 2]
        c1 = p[s, 1] + R[s, 1, 0] * m1[s, 0] + R[s, 1, 1] * m1[s, 1] + R[s, 1, 2] * m1[s, 2]
        c2 = p[s, 2] + R[s, 2, 0] * m1[s, 0] + R[s, 2, 1] * m1[s, 1] + R[s, 2, 2] * m1[s, 2]
        for i in range(P):
            d0, d1, d2 = r_w[i, 0] - c0, r_w[i, 1] - c1, r_w[i, 2] - c2
            dd = d0 * d0 + d1 * d1 + d2 * d2
            if not dd < reach * reach:
                continue
            g = 2.0 * gamma[s]
            g0, g1, g2 = g * d0, g * d1, g * d2
            u0, u1, u2 = r_w[i, 0] - p[s, 0], r_w[i, 1] - p[s, 1], r_w[i, 2] - p[s, 2]
            om = omega[s]
            vs0 = v_o[s, 0] + om[1] * u2 - om[2] * u1
            vs1 = v_o[s, 1] + om[2] * u0 - om[0] * u2
            vs2 = v_o[s, 2] + om[0] * u1 - om[1] * u0
            for j in range(n):
                G[K, j] = -(g0 * J[i, 0, j] + g1 * J[i, 1, j] + g2 * J[i, 2, j])
            hk = alpha * gamma[s] * (dd - rho * rho) - (g0 * vs0 + g1 * vs1 + g2 * vs2)
            h[K] = hk
            w[K] = slack_w if hk < 0.0 else 0.0
            pair[K, 0] = i
            pair[K, 1] = s
            K += 1
    return K
