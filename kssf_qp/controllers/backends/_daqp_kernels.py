"""The data of one DAQP call checked and packed in one pass (``daqp_backend.py``).

:func:`pack_bounds` tests the Hessian, the gradient and the row matrix for finiteness and
writes DAQP's bound vectors (the box first, as DAQP's simple bounds, then the general
rows) into preallocated buffers, infinite bounds clipped to DAQP's infinity 1e30: one
compiled call where the numpy expressions took five finiteness tests, two
concatenations and two clips (about 85 us of overhead per solve on this machine, against
the solve's 28 us). Written in the subset of Python numba compiles; without numba
(``KSSF_QP_NO_NUMBA=1``) the same function runs as Python.
"""

from __future__ import annotations

import math

from kssf_qp._jit import compiled

#: DAQP's infinity
INF = 1e30


def _pack_bounds(H, g, A, l, u, lb, ub, use_box, bu, bl):
    """Bound rows written to ``bu``/``bl`` (at least ``n + A.shape[0]`` long): the box
    ``[lb, ub]`` when ``use_box``, then ``[l, u]`` of the rows of ``A``. Returns their
    number, or -1 when H, g or A holds a non-finite entry or a bound is NaN."""
    n = H.shape[0]
    for i in range(n):
        if not math.isfinite(g[i]):
            return -1
        for j in range(n):
            if not math.isfinite(H[i, j]):
                return -1
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            if not math.isfinite(A[i, j]):
                return -1
    m = 0
    if use_box:
        for i in range(n):
            if math.isnan(lb[i]) or math.isnan(ub[i]):
                return -1
            bu[m] = min(max(ub[i], -INF), INF)
            bl[m] = min(max(lb[i], -INF), INF)
            m += 1
    for i in range(A.shape[0]):
        if math.isnan(l[i]) or math.isnan(u[i]):
            return -1
        bu[m] = min(max(u[i], -INF), INF)
        bl[m] = min(max(l[i], -INF), INF)
        m += 1
    return m


pack_bounds = compiled(_pack_bounds)
