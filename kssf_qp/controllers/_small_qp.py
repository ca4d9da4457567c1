"""The exact solve of a tiny strictly convex QP (d <= 2 variables) by enumerating its
active sets: one pure-Python implementation that the compiled cascade compiles
(``_cascade_kernels.small_qp``) and the numpy reference path calls as it is
(``cascade.Cascade._solve_numpy``), so both paths run the same algorithm.

Written in the subset of Python that numba compiles (scalar loops, no allocation but
one (2,) candidate); :func:`feasible` is :func:`kssf_qp._jit.jitable`, callable from
kernels and from Python.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import jitable


@jitable
def feasible(N, z, lo, hi, d):
    """``lo - 1e-12 <= N[:, :d] z <= hi + 1e-12`` row by row."""
    for i in range(N.shape[0]):
        s = 0.0
        for a in range(d):
            s += N[i, a] * z[a]
        if not (s >= lo[i] - 1e-12 and s <= hi[i] + 1e-12):
            return False
    return True


def small_qp(H, g, N, lo, hi, z):
    """Exact solution of ``min 1/2 z^T H z + g^T z  s.t.  lo <= N z <= hi`` for d = 1, 2
    variables (H (d, d) positive definite, N (m, d)) by enumerating active sets; writes
    ``z`` (d,) and returns True, or False (d > 2, H not positive definite, or no feasible
    candidate -- the caller then uses the QP solver).

    The minimiser of a strictly convex QP in d <= 2 dimensions is the unconstrained one,
    the minimiser on one constraint line ``a^T z = c`` (``a`` a row of N, c its lower or
    upper bound), or the vertex of two such lines; the feasible candidate with the
    smallest objective is the solution (the constraint test has a 1e-12 tolerance, as
    ``_cascade_kernels.shortcut``).
    """
    d = H.shape[0]
    m = N.shape[0]
    if d == 1:
        h = H[0, 0]
        if not h > 0.0:
            return False
        zl, zu = -np.inf, np.inf
        for i in range(m):
            a = N[i, 0]
            if a > 0.0:
                zl, zu = max(zl, lo[i] / a), min(zu, hi[i] / a)
            elif a < 0.0:
                zl, zu = max(zl, hi[i] / a), min(zu, lo[i] / a)
            elif not (lo[i] <= 1e-12 and hi[i] >= -1e-12):
                return False
        if zl > zu:
            return False
        z[0] = min(max(-g[0] / h, zl), zu)
        return True
    if d != 2:
        return False
    h00, h01, h11 = H[0, 0], 0.5 * (H[0, 1] + H[1, 0]), H[1, 1]
    det = h00 * h11 - h01 * h01
    if not (h00 > 0.0 and det > 1e-12 * h00 * h11):
        return False
    i00, i01, i11 = h11 / det, -h01 / det, h00 / det  # H^{-1}
    u0 = -(i00 * g[0] + i01 * g[1])
    u1 = -(i01 * g[0] + i11 * g[1])
    c = np.empty(2)
    c[0], c[1] = u0, u1
    if feasible(N, c, lo, hi, 2):  # the unconstrained minimiser
        z[0], z[1] = u0, u1
        return True
    best = np.inf
    found = False
    for i in range(m):  # one active line a^T z = b
        a0, a1 = N[i, 0], N[i, 1]
        w0, w1 = i00 * a0 + i01 * a1, i01 * a0 + i11 * a1  # H^{-1} a
        den = a0 * w0 + a1 * w1
        if not den > 0.0:
            continue
        for side in range(2):
            b = lo[i] if side == 0 else hi[i]
            if not math.isfinite(b):
                continue
            lam = (b - (a0 * u0 + a1 * u1)) / den
            c[0], c[1] = u0 + lam * w0, u1 + lam * w1
            f = 0.5 * (h00 * c[0] * c[0] + 2.0 * h01 * c[0] * c[1] + h11 * c[1] * c[1]) \
                + g[0] * c[0] + g[1] * c[1]
            if f < best and feasible(N, c, lo, hi, 2):
                best, z[0], z[1], found = f, c[0], c[1], True
    for i in range(m):  # two active lines: their vertex
        for j in range(i + 1, m):
            a0, a1, b0, b1 = N[i, 0], N[i, 1], N[j, 0], N[j, 1]
            dd = a0 * b1 - a1 * b0
            if abs(dd) <= 1e-12 * (abs(a0) + abs(a1)) * (abs(b0) + abs(b1)):
                continue
            for si in range(2):
                ci = lo[i] if si == 0 else hi[i]
                for sj in range(2):
                    cj = lo[j] if sj == 0 else hi[j]
                    if not (math.isfinite(ci) and math.isfinite(cj)):
                        continue
                    c[0], c[1] = (ci * b1 - a1 * cj) / dd, (a0 * cj - ci * b0) / dd
                    f = 0.5 * (h00 * c[0] * c[0] + 2.0 * h01 * c[0] * c[1]
                               + h11 * c[1] * c[1]) + g[0] * c[0] + g[1] * c[1]
                    if f < best and feasible(N, c, lo, hi, 2):
                        best, z[0], z[1], found = f, c[0], c[1], True
    return found
