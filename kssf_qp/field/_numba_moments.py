"""numba-compiled off-line moments: the formulas of :mod:`kssf_qp.field.moments`, two loops.

The numpy implementation in :mod:`kssf_qp.field.moments` creates a dozen ``(3, N)``
temporaries; on this machine that costs more in memory traffic and page faults than the
arithmetic. This kernel makes two passes over the faces with no temporaries: pass 1
computes each doubled area, the degenerate test and the weighted centroid ``m1``; pass
2 accumulates the centred ``cov`` and ``k3`` from vertex coordinates shifted by ``m1``
(same formulas, same weights), marks used vertices and finds the bounding radius.
Sums are accumulated in blocks of :data:`BLOCK` faces (partial sums added to the total)
to limit round-off growth on large meshes. Tested against the numpy implementation.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import njit

BLOCK = 4096
#: Layout of the ``out`` vector: n_keep, sum(2A), m1 (3), cov xx yy zz xy xz yz (6),
#: k3 (3), bounding radius.
N_OUT = 15


@njit
def moments_kernel(v, f, area_weighting, rtol, keep, used, out):  # pragma: no cover
    n_faces = f.shape[0]
    area2 = np.empty(n_faces)
    # ---- pass 1: areas, degenerate test, weighted centroid
    n_keep = 0
    wsum = 0.0
    a2sum = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    bx = 0.0
    by = 0.0
    bz = 0.0
    bw = 0.0
    ba = 0.0
    for i in range(n_faces):
        i0 = f[i, 0]
        i1 = f[i, 1]
        i2 = f[i, 2]
        ax = v[i0, 0]
        ay = v[i0, 1]
        az = v[i0, 2]
        e1x = v[i1, 0] - ax
        e1y = v[i1, 1] - ay
        e1z = v[i1, 2] - az
        e2x = v[i2, 0] - ax
        e2y = v[i2, 1] - ay
        e2z = v[i2, 2] - az
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        a2 = math.sqrt(cx * cx + cy * cy + cz * cz)
        e3x = e2x - e1x
        e3y = e2y - e1y
        e3z = e2z - e1z
        l2 = max(
            e1x * e1x + e1y * e1y + e1z * e1z,
            e2x * e2x + e2y * e2y + e2z * e2z,
            e3x * e3x + e3y * e3y + e3z * e3z,
        )
        area2[i] = a2
        k = a2 > rtol * l2
        keep[i] = k
        if k:
            n_keep += 1
            w = a2 if area_weighting else 1.0
            bx += w * (v[i0, 0] + v[i1, 0] + v[i2, 0])
            by += w * (v[i0, 1] + v[i1, 1] + v[i2, 1])
            bz += w * (v[i0, 2] + v[i1, 2] + v[i2, 2])
            bw += w
            ba += a2
        if (i + 1) % BLOCK == 0 or i == n_faces - 1:
            sx += bx
            sy += by
            sz += bz
            wsum += bw
            a2sum += ba
            bx = 0.0
            by = 0.0
            bz = 0.0
            bw = 0.0
            ba = 0.0
    out[0] = n_keep
    out[1] = a2sum
    if n_keep == 0:
        return
    mx = sx / (3.0 * wsum)
    my = sy / (3.0 * wsum)
    mz = sz / (3.0 * wsum)
    out[2] = mx
    out[3] = my
    out[4] = mz
    # ---- pass 2: centred second and third moments
    acc = np.zeros(9)  # totals: xx yy zz xy xz yz k3x k3y k3z
    blk = np.zeros(9)
    for i in range(n_faces):
        if keep[i]:
            w = area2[i] / wsum if area_weighting else 1.0 / n_keep
            q = 0.0
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for j in range(3):
                p = f[i, j]
                used[p] = True
                x0 = v[p, 0] - mx
                x1 = v[p, 1] - my
                x2 = v[p, 2] - mz
                s0 += x0
                s1 += x1
                s2 += x2
                q += x0 * x0 + x1 * x1 + x2 * x2
                blk[0] += w * x0 * x0
                blk[1] += w * x1 * x1
                blk[2] += w * x2 * x2
                blk[3] += w * x0 * x1
                blk[4] += w * x0 * x2
                blk[5] += w * x1 * x2
            blk[0] += w * s0 * s0
            blk[1] += w * s1 * s1
            blk[2] += w * s2 * s2
            blk[3] += w * s0 * s1
            blk[4] += w * s0 * s2
            blk[5] += w * s1 * s2
            ss = s0 * s0 + s1 * s1 + s2 * s2
            t = w * (ss + q)
            blk[6] += t * s0
            blk[7] += t * s1
            blk[8] += t * s2
            for j in range(3):
                p = f[i, j]
                x0 = v[p, 0] - mx
                x1 = v[p, 1] - my
                x2 = v[p, 2] - mz
                t = 2.0 * w * (x0 * s0 + x1 * s1 + x2 * s2 + x0 * x0 + x1 * x1 + x2 * x2)
                blk[6] += t * x0
                blk[7] += t * x1
                blk[8] += t * x2
        if (i + 1) % BLOCK == 0 or i == n_faces - 1:
            for j in range(9):
                acc[j] += blk[j]
                blk[j] = 0.0
    for j in range(6):
        out[5 + j] = acc[j] / 12.0
    for j in range(3):
        out[11 + j] = acc[6 + j] / 60.0
    r2 = 0.0
    for p in range(v.shape[0]):
        if used[p]:
            d0 = v[p, 0] - mx
            d1 = v[p, 1] - my
            d2 = v[p, 2] - mz
            r2 = max(r2, d0 * d0 + d1 * d1 + d2 * d2)
    out[14] = math.sqrt(r2)
