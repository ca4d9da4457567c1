"""numba kernels of the CLIK baselines ``none`` and ``pinv``: one compiled call per tick
for the stacking, the pose errors and the pseudo-inverse solve.

For A arms with end-effector poses ``ee_T`` (A, 4, 4), Jacobians ``ee_J`` (A, 6, n),
references ``ref_T`` (A, 4, 4), ``ref_tw`` (A, 6) [m/s, rad/s], gains ``K`` (6,) [1/s],
relaxation ``m`` (A,) and evasive velocity ``qdot0`` (n,) [rad/s], :func:`clik_tick`
computes

    J    = [ee_J_1; ...; ee_J_A]                       (6A, n)
    v_a  = ref_tw_a + K e_a,  e_a = pose_error6(ref_T_a, ee_T_a)   (6,) per arm
    rhs  = M (v - J qdot0),   M = diag(m_a on arm a's six rows)    (6A,)
    qdot = qdot0 + J^+ rhs                                         (n,)  [rad/s]

which is ``pinv.py``'s eq. 13 with M, ``J^+ M v + (I - J^+ M J) qdot0``, rearranged
(round-off apart), and ``none.py``'s ``J^+ v`` for ``m = 1``, ``qdot0 = 0`` (then
exactly ``J^+ v``). ``J^+ rhs`` is :func:`pinv_solve`, the semantics of
``pseudo_inverse.right_pinv(J, damping, rcond) @ rhs``:

* ``damping > 0``: ``J^T y`` with ``(J J^T + damping^2 I) y = rhs`` by Cholesky (the
  matrix is symmetric positive definite; the reference solves the same system by LU);
* ``damping <= 0``: the minimum-norm solution ``J^T (J J^T)^{-1} rhs`` from a Householder
  QR of ``J^T = Q R`` (``x = Q R^{-T} rhs``; error ~ eps cond(J), not cond(J)^2 as the
  normal equations). It equals the Moore-Penrose ``pinv(J, rcond) rhs`` only when no
  singular value is cut off, so this path is taken only when the bound
  ``cond_2(J) <= |R|_F |R^{-1}|_F`` is below ``min(COND_MAX, 1e-2 / rcond)``.

Whenever that does not hold (rank-deficient or ill-conditioned J, ``6A > n``, a
non-positive Cholesky pivot) the kernels return :data:`FALLBACK` and leave ``J`` and
``rhs`` filled: the caller then computes ``right_pinv(J, damping, rcond) @ rhs`` (SVD)
itself, so the singular cases keep the reference's exact semantics. Non-finite ``J`` or
``v`` give :data:`NONFINITE` (the controller stops). The numpy reference is
``clik.py`` with ``use_numba=False`` (``KSSF_QP_NO_NUMBA=1``), tested against these.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import njit
from kssf_qp.controllers._pose_kernels import pose_error6

#: status codes of :func:`clik_tick` and :func:`pinv_solve`
OK, NONFINITE, FALLBACK = 0, 1, 2

#: largest condition-number bound for which the QR path replaces the SVD
COND_MAX = 1e6


@njit
def _qr_min_norm(J, rhs, rcond, y):  # pragma: no cover - compiled
    """Minimum-norm ``y`` (n,) with ``J y = rhs`` from a Householder QR of ``J^T``; OK, or
    FALLBACK when ``J`` (r, n) is wide-rank-deficient or ill-conditioned (see module)."""
    r, n = J.shape
    if r > n:
        return FALLBACK
    X = np.empty((n, r))  # J^T, overwritten by the reflectors (lower part) and R (upper)
    for i in range(n):
        for k in range(r):
            X[i, k] = J[k, i]
    diag = np.empty(r)
    beta = np.empty(r)
    for k in range(r):
        s = 0.0
        for i in range(k, n):
            s += X[i, k] * X[i, k]
        nrm = math.sqrt(s)
        if nrm == 0.0:
            return FALLBACK
        xk = X[k, k]
        alpha = -nrm if xk >= 0.0 else nrm
        X[k, k] = xk - alpha  # reflector v = x - alpha e_k, |v|^2 = 2 nrm (nrm + |x_k|)
        b = 1.0 / (nrm * (nrm + abs(xk)))
        beta[k] = b
        diag[k] = alpha
        for c in range(k + 1, r):
            d = 0.0
            for i in range(k, n):
                d += X[i, k] * X[i, c]
            d *= b
            for i in range(k, n):
                X[i, c] -= d * X[i, k]
    # cond_2(R) <= |R|_F |R^{-1}|_F, R^{-1} by columns (upper triangular)
    nR = 0.0
    for k in range(r):
        nR += diag[k] * diag[k]
        for c in range(k + 1, r):
            nR += X[k, c] * X[k, c]
    col = np.empty(r)
    nRi = 0.0
    for j in range(r):
        col[j] = 1.0 / diag[j]
        nRi += col[j] * col[j]
        for i in range(j - 1, -1, -1):
            s = 0.0
            for k in range(i + 1, j + 1):
                s += X[i, k] * col[k]
            col[i] = -s / diag[i]
            nRi += col[i] * col[i]
    bound = math.sqrt(nR * nRi)
    if not bound <= min(COND_MAX, 1e-2 / rcond):  # also catches NaN
        return FALLBACK
    # R^T z = rhs (forward substitution), then y = Q [z; 0] = H_0 ... H_{r-1} [z; 0]
    for i in range(n):
        y[i] = 0.0
    for i in range(r):
        s = rhs[i]
        for k in range(i):
            s -= X[k, i] * y[k]
        y[i] = s / diag[i]
    for k in range(r - 1, -1, -1):
        d = 0.0
        for i in range(k, n):
            d += X[i, k] * y[i]
        d *= beta[k]
        for i in range(k, n):
            y[i] -= d * X[i, k]
    return OK


@njit
def _damped(J, rhs, damping, y):  # pragma: no cover - compiled
    """``y = J^T (J J^T + damping^2 I)^{-1} rhs`` (n,) by Cholesky; FALLBACK on a
    non-positive pivot (``damping^2`` lost to round-off)."""
    r, n = J.shape
    L = np.empty((r, r))  # lower triangle: the Cholesky factor of J J^T + damping^2 I
    lam2 = damping * damping
    for i in range(r):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            L[i, j] = s
        L[i, i] += lam2
    for j in range(r):
        s = L[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return FALLBACK
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, r):
            t = L[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
    z = np.empty(r)
    for i in range(r):  # L z = rhs
        s = rhs[i]
        for k in range(i):
            s -= L[i, k] * z[k]
        z[i] = s / L[i, i]
    for i in range(r - 1, -1, -1):  # L^T w = z (in place)
        s = z[i]
        for k in range(i + 1, r):
            s -= L[k, i] * z[k]
        z[i] = s / L[i, i]
    for j in range(n):
        s = 0.0
        for i in range(r):
            s += J[i, j] * z[i]
        y[j] = s
    return OK


@njit
def pinv_solve(J, rhs, damping, rcond, y):  # pragma: no cover - compiled
    """``y = right_pinv(J, damping, rcond) @ rhs`` (n,) for ``J`` (r, n); returns OK or
    FALLBACK (``y`` undefined: use the SVD reference), see the module docstring."""
    if damping > 0.0:
        return _damped(J, rhs, damping, y)
    return _qr_min_norm(J, rhs, rcond, y)


@njit
def clik_tick(ee_T, ee_J, ref_T, ref_tw, gain, m, qdot0, damping, rcond, J, rhs, qdot):
    """The module docstring's ``qdot`` (n,) into ``qdot``; ``J`` (6A, n) and ``rhs`` (6A,)
    are filled as work (and for the caller's FALLBACK). Returns OK, NONFINITE or FALLBACK."""
    A = ee_T.shape[0]
    n = J.shape[1]
    e = np.empty(6)
    for a in range(A):
        pose_error6(ref_T[a], ee_T[a], e)
        for k in range(6):
            row = 6 * a + k
            s = 0.0
            for j in range(n):
                x = ee_J[a, k, j]
                if not math.isfinite(x):
                    return NONFINITE
                J[row, j] = x
                s += x * qdot0[j]
            v = ref_tw[a, k] + gain[k] * e[k]
            if not math.isfinite(v):
                return NONFINITE
            rhs[row] = m[a] * (v - s)
    st = pinv_solve(J, rhs, damping, rcond, qdot)
    if st != OK:
        return st
    for j in range(n):
        qdot[j] += qdot0[j]
    return OK
