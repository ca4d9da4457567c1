"""numba kernels of the task-priority cascade (``hqp.py``): the tiny dense algebra of one
level, one compiled call per step instead of a chain of small numpy/LAPACK wrappers.

They compute exactly the numpy expressions of ``Cascade`` (``hqp.py``), which is kept as
the readable reference path (``KSSF_QP_NO_NUMBA=1``, tested against these kernels):

* :func:`level_objective` -- ``H = lam I + A^T diag(w) A``, ``g = -A^T (w * b)`` (the
  level objective; tasks with ``A = I`` -- posture, damping, joint repulsion -- add
  ``diag(w)`` and ``-w * b`` directly);
* :func:`project` -- ``Hz = N^T H N``, ``gz = N^T (H x + g)`` (the null-space level QP);
* :func:`shortcut` -- Cholesky ``H = L L^T``; if ``min diag L > 1e-6 max diag L`` the
  unconstrained minimiser ``x = -H^{-1} g`` (two triangular solves) is returned when it
  satisfies ``lo - 1e-12 <= C x <= hi + 1e-12`` (``C = I`` when it has no rows);
* :func:`null_update` -- ``N_k = N_{k-1} null(A_k N_{k-1})``: the ``d_next`` right
  singular vectors of ``A_k N_{k-1}`` with the smallest singular values (full SVD).

Shapes: ``H`` (d, d), ``g`` (d,), ``A`` (r, d), ``N`` (n, d), ``C`` (m, d) or (0, d).
Compiled on first call and cached on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def level_objective(lam, A, b, w, Ib, Iw, H, g):
    """The level objective ``sum_t w_t |A_t qdot - b_t|^2 + lam |qdot|^2`` as
    ``H = lam I + A^T diag(w) A + sum_m diag(Iw_m)`` (n, n) and
    ``g = -A^T (w * b) - sum_m Iw_m * Ib_m`` (n,), written into ``H``, ``g``.

    ``A`` (r, n), ``b``, ``w`` (r,): the stacked rows of the level's general tasks;
    ``Ib``, ``Iw`` (m, n): target and weights of its ``A = I`` tasks, one row per task."""
    r, n = A.shape
    for j in range(n):
        g[j] = 0.0
        for k in range(n):
            H[j, k] = 0.0
        H[j, j] = lam
    for i in range(r):
        wi = w[i]
        bi = b[i]
        for j in range(n):
            a = A[i, j] * wi
            g[j] -= a * bi
            for k in range(n):
                H[j, k] += a * A[i, k]
    for m in range(Ib.shape[0]):
        for j in range(n):
            H[j, j] += Iw[m, j]
            g[j] -= Iw[m, j] * Ib[m, j]


@numba.njit(cache=True, nogil=True)
def project(H, g, x, N, Hz, gz):
    """``Hz = N^T H N`` (d, d), ``gz = N^T (H x + g)`` (d,) into the given outputs."""
    n, d = N.shape
    HN = np.zeros((n, d))
    for i in range(n):
        for k in range(n):
            h = H[i, k]
            for j in range(d):
                HN[i, j] += h * N[k, j]
    for a in range(d):
        for b in range(d):
            s = 0.0
            for i in range(n):
                s += N[i, a] * HN[i, b]
            Hz[a, b] = s
    for a in range(d):
        s = 0.0
        for i in range(n):
            t = g[i]
            for k in range(n):
                t += H[i, k] * x[k]
            s += N[i, a] * t
        gz[a] = s


@numba.njit(cache=True, nogil=True)
def shortcut(H, g, C, lo, hi, x):
    """The exact unconstrained shortcut of ``Cascade._shortcut``; writes ``x`` (d,) and
    returns True when it applies (H well conditioned, ``lo <= C x <= hi``), else False.
    ``C`` with 0 rows stands for the identity."""
    d = H.shape[0]
    L = np.zeros((d, d))
    dmin = np.inf
    dmax = 0.0
    for j in range(d):
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:  # not positive definite (or NaN)
            return False
        ljj = math.sqrt(s)
        L[j, j] = ljj
        dmin = min(dmin, ljj)
        dmax = max(dmax, ljj)
        for i in range(j + 1, d):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / ljj
    if dmin <= 1e-6 * dmax:
        return False
    y = np.empty(d)
    for i in range(d):  # L y = -g
        t = -g[i]
        for k in range(i):
            t -= L[i, k] * y[k]
        y[i] = t / L[i, i]
    for i in range(d - 1, -1, -1):  # L^T x = y
        t = y[i]
        for k in range(i + 1, d):
            t -= L[k, i] * x[k]
        x[i] = t / L[i, i]
    if C.shape[0] == 0:
        for i in range(d):
            if not (x[i] >= lo[i] - 1e-12 and x[i] <= hi[i] + 1e-12):
                return False
        return True
    for i in range(C.shape[0]):
        t = 0.0
        for k in range(d):
            t += C[i, k] * x[k]
        if not (t >= lo[i] - 1e-12 and t <= hi[i] + 1e-12):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def null_update(A, N, d_next):
    """``N @ Z`` (n, d_next), Z the ``d_next`` smallest right singular directions of
    ``A @ N`` (A (r, n), N (n, d)); with N of 0 columns, N stands for the identity."""
    if N.shape[1] == 0:
        M = np.ascontiguousarray(A)
    else:
        M = A @ N
    vt = np.linalg.svd(M, full_matrices=True)[2]
    d = vt.shape[0]
    Z = np.ascontiguousarray(vt[d - d_next:].T)
    if N.shape[1] == 0:
        return Z
    return N @ Z
