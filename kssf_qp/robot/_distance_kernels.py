"""Closest points and signed distances of capsules against oriented boxes and capsules.

A capsule is a segment ``[a0, a1]`` swept by a ball of radius ``r``; an oriented box is a
pose ``T`` (4,4) (its centre and axes, world frame) and half extents ``h`` (3,). Every
distance here is *signed*: negative when the bodies interpenetrate, then minus the depth
of penetration along the returned normal. Each query returns

    d, w_robot (3,), w_other (3,), n (3,)       with  w_robot = w_other + d n,

``n`` the unit normal pointing from the other body (the source) to the capsule (the
robot), so that moving the capsule's witness point along ``+n`` increases ``d`` at unit
rate, penetrating or not (``d`` is differentiable in the pose wherever the witness is
unique, with derivative ``n . (v_robot(w_robot) - v_other(w_other))``).

How:

* segment-segment: the closest parameters ``(s, t)`` of Ericson (Real-Time Collision
  Detection, 5.1.9), with the degenerate (point) segments handled; capsules then are
  ``|c_a - c_b| - r_a - r_b``, exact also when penetrating (a capsule is a Minkowski sum of
  a segment and a ball). Crossing segments (``|c_a - c_b| = 0``) take the normal
  ``normalize(u_a x u_b)`` (or any unit vector perpendicular to a parallel pair).
* capsule-box: in box coordinates the segment ``p(t) = A + t D`` crosses the six slab
  planes ``p_k = +-h_k`` at most six times; between two crossings each coordinate stays
  below, inside or above its slab, so the squared distance to the box is one quadratic
  in ``t`` whose minimum over the interval is closed form. Where all three coordinates are
  inside, the signed distance is ``max_k (|p_k| - h_k)``, the maximum of six linear
  functions of ``t``; its minimum over that interval is at an end or where two of them
  cross (15 candidates). Both minima are exact (no iteration); the normal is
  ``(p - clamp(p)) / |.|`` outside and the outward normal of the face of the maximum
  inside. Capsule: subtract ``r``.

:func:`distance_pairs` (numba) evaluates every (capsule, box) pair and the listed
(capsule, capsule) pairs after a broad phase by bounding spheres (capsule: centre the
midpoint, radius half length + r; box: centre, radius ``|h|``), keeping pairs with
``d < d_i``. The ``*_np`` functions are the numpy references the kernels are tested
against (and the readable form of the formulas). numba's disk cache is invalidated by
changes to this file only.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numba
import numpy as np

#: pair kinds in :func:`distance_pairs`' output: capsule vs box, capsule vs capsule
KIND_BOX, KIND_CAPSULE = 0, 1
#: columns of the float output of :func:`distance_pairs`: d, w_robot (3), w_other (3), n (3)
N_FLOAT_COLS = 10
_TINY = 1e-12


# ---------------------------------------------------------------------------------------
# numpy references


def segment_segment_np(p0, p1, q0, q1) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Closest points of segments ``[p0, p1]`` and ``[q0, q1]``: ``(s, t, c1, c2)`` with
    ``c1 = p0 + s (p1 - p0)``, ``c2 = q0 + t (q1 - q0)``, ``s, t`` in [0, 1]."""
    p0, p1, q0, q1 = (np.asarray(x, dtype=float) for x in (p0, p1, q0, q1))
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= _TINY and e <= _TINY:
        s = t = 0.0
    elif a <= _TINY:
        s, t = 0.0, float(np.clip(f / e, 0.0, 1.0))
    else:
        c = d1 @ r
        if e <= _TINY:
            s, t = float(np.clip(-c / a, 0.0, 1.0)), 0.0
        else:
            b = d1 @ d2
            den = a * e - b * b
            s = float(np.clip((b * f - c * e) / den, 0.0, 1.0)) if den > _TINY * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, float(np.clip(-c / a, 0.0, 1.0))
            elif t > 1.0:
                t, s = 1.0, float(np.clip((b - c) / a, 0.0, 1.0))
    return s, t, p0 + s * d1, q0 + t * d2


def _any_perpendicular_np(u: np.ndarray) -> np.ndarray:
    k = int(np.argmin(np.abs(u)))
    e = np.zeros(3)
    e[k] = 1.0
    v = np.cross(u, e)
    return v / np.linalg.norm(v)


def capsule_capsule_np(a0, a1, ra, b0, b1, rb):
    """Signed distance of capsule a (robot) to capsule b: ``(d, w_a, w_b, n)``, n from b
    to a (module docstring)."""
    a0, a1, b0, b1 = (np.asarray(x, dtype=float) for x in (a0, a1, b0, b1))
    _, _, ca, cb = segment_segment_np(a0, a1, b0, b1)
    delta = ca - cb
    dist = float(np.linalg.norm(delta))
    if dist > _TINY:
        n = delta / dist
    else:
        m = np.cross(a1 - a0, b1 - b0)
        if np.linalg.norm(m) > _TINY:
            n = m / np.linalg.norm(m)
        else:
            u = a1 - a0 if np.linalg.norm(a1 - a0) > _TINY else b1 - b0
            n = _any_perpendicular_np(u) if np.linalg.norm(u) > _TINY else np.array([0, 0, 1.0])
    return dist - ra - rb, ca - ra * n, cb + rb * n, n


def point_box_sd_np(p_box: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Signed distance of points ``p_box`` (..., 3), box coordinates, to the box ``|x| <= h``."""
    q = np.abs(p_box) - h
    out = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return out + np.minimum(q.max(axis=-1), 0.0)


def capsule_box_np(a0, a1, r, T, h):
    """Signed distance of capsule ``[a0, a1], r`` (robot) to the box ``T``, ``h``:
    ``(d, w_robot, w_box, n)`` (world frame, n from the box to the capsule)."""
    T = np.asarray(T, dtype=float)
    h = np.asarray(h, dtype=float)
    R, c = T[:3, :3], T[:3, 3]
    A = R.T @ (np.asarray(a0, dtype=float) - c)
    D = R.T @ (np.asarray(a1, dtype=float) - c) - A
    cuts = [0.0, 1.0]
    for k in range(3):
        if abs(D[k]) > _TINY:
            cuts += [t for t in ((h[k] - A[k]) / D[k], (-h[k] - A[k]) / D[k]) if 0.0 < t < 1.0]
    cuts = sorted(cuts)
    best_f, best_t, inside = np.inf, 0.0, None
    for ta, tb in itertools.pairwise(cuts):
        pm = A + 0.5 * (ta + tb) * D
        side = np.where(pm > h, 1.0, np.where(pm < -h, -1.0, 0.0))
        if not side.any():
            inside = (ta, tb) if inside is None else (min(inside[0], ta), max(inside[1], tb))
            continue
        m = side != 0
        off = A[m] - side[m] * h[m]
        alpha, beta = D[m] @ D[m], D[m] @ off
        t = float(np.clip(-beta / alpha, ta, tb)) if alpha > 0 else ta
        f = float(np.sum((off + t * D[m]) ** 2))
        if f < best_f:
            best_f, best_t = f, t
    if inside is None:  # a segment of zero length or one that only touches the box
        p = A + best_t * D
        if not (np.abs(p) <= h).all() or best_f > _TINY**2:
            inside = None
        else:
            inside = (best_t, best_t)
    if inside is None:
        p = A + best_t * D
        cl = np.clip(p, -h, h)
        dist = float(np.sqrt(best_f))
        n_b = (p - cl) / dist
        d = dist - r
        w_box = cl
    else:  # min of max_j l_j(t), l_j = s p_k(t) - h_k, at an end or a crossing
        ta, tb = inside
        slope = np.concatenate([D, -D])
        icpt = np.concatenate([A - h, -A - h])
        cand = [ta, tb]
        for i in range(6):
            for j in range(i + 1, 6):
                ds = slope[i] - slope[j]
                if abs(ds) > _TINY:
                    t = (icpt[j] - icpt[i]) / ds
                    if ta < t < tb:
                        cand.append(t)
        vals = [np.max(np.abs(A + t * D) - h) for t in cand]
        t = cand[int(np.argmin(vals))]
        p = A + t * D
        lin = np.abs(p) - h
        k = int(np.argmax(lin))  # ties: the lowest axis, + for p_k = 0 (as the kernel)
        s = 1.0 if p[k] >= 0.0 else -1.0
        n_b = np.zeros(3)
        n_b[k] = s
        d = float(lin[k]) - r
        w_box = p.copy()
        w_box[k] = s * h[k]
    n = R @ n_b
    w_box_w = R @ w_box + c
    return d, w_box_w + d * n, w_box_w, n


class PairResult(NamedTuple):
    """Pairs within the influence distance: ``capsule`` (M,) robot capsule index,
    ``other`` (M,) box index (kind 0) or the other capsule's index (kind 1), ``kind``
    (M,), ``d`` (M,) [m], ``w_robot``, ``w_other``, ``n`` (M, 3) world frame."""

    capsule: np.ndarray
    other: np.ndarray
    kind: np.ndarray
    d: np.ndarray
    w_robot: np.ndarray
    w_other: np.ndarray
    n: np.ndarray


def distance_pairs_np(ends, radius, box_T, box_h, pairs, d_i) -> PairResult:
    """The numpy reference of :func:`distance_pairs`: every (capsule, box) pair (box-major
    order), then the capsule pairs ``pairs`` (K,2), broad phase then ``d < d_i``."""
    ends = np.asarray(ends, dtype=float).reshape(-1, 2, 3)
    mid = 0.5 * (ends[:, 0] + ends[:, 1])
    rad = 0.5 * np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1) + radius
    rows = []
    for b in range(len(box_T)):
        for c in range(len(ends)):
            gap = np.linalg.norm(mid[c] - box_T[b][:3, 3]) - rad[c] - np.linalg.norm(box_h[b])
            if gap >= d_i:
                continue
            out = capsule_box_np(ends[c, 0], ends[c, 1], radius[c], box_T[b], box_h[b])
            if out[0] < d_i:
                rows.append((c, b, KIND_BOX, *out))
    for a, b in np.asarray(pairs, dtype=np.int64).reshape(-1, 2):
        if np.linalg.norm(mid[a] - mid[b]) - rad[a] - rad[b] >= d_i:
            continue
        out = capsule_capsule_np(ends[a, 0], ends[a, 1], radius[a], ends[b, 0], ends[b, 1],
                                 radius[b])  # fmt: skip
        if out[0] < d_i:
            rows.append((a, b, KIND_CAPSULE, *out))
    if not rows:
        z3 = np.zeros((0, 3))
        zi = np.zeros(0, dtype=np.int64)
        return PairResult(zi, zi.copy(), zi.copy(), np.zeros(0), z3, z3.copy(), z3.copy())
    cols = list(zip(*rows, strict=True))
    return PairResult(np.array(cols[0], dtype=np.int64), np.array(cols[1], dtype=np.int64),
                      np.array(cols[2], dtype=np.int64), np.array(cols[3], dtype=float),
                      np.array(cols[4]), np.array(cols[5]), np.array(cols[6]))  # fmt: skip


# ---------------------------------------------------------------------------------------
# numba kernels (scalar code: tuples instead of small arrays, no allocation per pair)


@numba.njit(cache=True, nogil=True, inline="always")
def _clip01(x):  # pragma: no cover - compiled
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@numba.njit(cache=True, nogil=True)
def segment_segment(p0x, p0y, p0z, p1x, p1y, p1z, q0x, q0y, q0z, q1x, q1y, q1z):  # pragma: no cover
    """(s, t) of the closest points of two segments (see :func:`segment_segment_np`)."""
    d1x, d1y, d1z = p1x - p0x, p1y - p0y, p1z - p0z
    d2x, d2y, d2z = q1x - q0x, q1y - q0y, q1z - q0z
    rx, ry, rz = p0x - q0x, p0y - q0y, p0z - q0z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= _TINY and e <= _TINY:
        return 0.0, 0.0
    if a <= _TINY:
        return 0.0, _clip01(f / e)
    c = d1x * rx + d1y * ry + d1z * rz
    if e <= _TINY:
        return _clip01(-c / a), 0.0
    b = d1x * d2x + d1y * d2y + d1z * d2z
    den = a * e - b * b
    s = _clip01((b * f - c * e) / den) if den > _TINY * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clip01(-c / a), 0.0
    if t > 1.0:
        return _clip01((b - c) / a), 1.0
    return s, t


@numba.njit(cache=True, nogil=True)
def capsule_capsule(E, a, b, ra, rb, out, o):  # pragma: no cover - compiled
    """Capsule ``a`` (robot) vs capsule ``b``, endpoints ``E[a]``, ``E[b]`` (2,3): writes
    d, w_a (3), w_b (3), n (3) into ``out[o:o+10]``; returns d."""
    a0x, a0y, a0z = E[a, 0, 0], E[a, 0, 1], E[a, 0, 2]
    a1x, a1y, a1z = E[a, 1, 0], E[a, 1, 1], E[a, 1, 2]
    b0x, b0y, b0z = E[b, 0, 0], E[b, 0, 1], E[b, 0, 2]
    b1x, b1y, b1z = E[b, 1, 0], E[b, 1, 1], E[b, 1, 2]
    s, t = segment_segment(a0x, a0y, a0z, a1x, a1y, a1z, b0x, b0y, b0z, b1x, b1y, b1z)
    cax, cay, caz = a0x + s * (a1x - a0x), a0y + s * (a1y - a0y), a0z + s * (a1z - a0z)
    cbx, cby, cbz = b0x + t * (b1x - b0x), b0y + t * (b1y - b0y), b0z + t * (b1z - b0z)
    dx, dy, dz = cax - cbx, cay - cby, caz - cbz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist > _TINY:
        nx, ny, nz = dx / dist, dy / dist, dz / dist
    else:
        ux, uy, uz = a1x - a0x, a1y - a0y, a1z - a0z
        vx, vy, vz = b1x - b0x, b1y - b0y, b1z - b0z
        mx, my, mz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        mn = math.sqrt(mx * mx + my * my + mz * mz)
        if mn > _TINY:
            nx, ny, nz = mx / mn, my / mn, mz / mn
        else:
            if ux * ux + uy * uy + uz * uz <= _TINY * _TINY:
                ux, uy, uz = vx, vy, vz
            un = math.sqrt(ux * ux + uy * uy + uz * uz)
            if un <= _TINY:
                nx, ny, nz = 0.0, 0.0, 1.0
            else:  # u x e_k, e_k the axis of u's smallest component
                ax, ay, az = abs(ux), abs(uy), abs(uz)
                if ax <= ay and ax <= az:
                    mx, my, mz = 0.0, uz, -uy
                elif ay <= az:
                    mx, my, mz = -uz, 0.0, ux
                else:
                    mx, my, mz = uy, -ux, 0.0
                mn = math.sqrt(mx * mx + my * my + mz * mz)
                nx, ny, nz = mx / mn, my / mn, mz / mn
    d = dist - ra - rb
    out[o] = d
    out[o + 1], out[o + 2], out[o + 3] = cax - ra * nx, cay - ra * ny, caz - ra * nz
    out[o + 4], out[o + 5], out[o + 6] = cbx + rb * nx, cby + rb * ny, cbz + rb * nz
    out[o + 7], out[o + 8], out[o + 9] = nx, ny, nz
    return d


@numba.njit(cache=True, nogil=True, inline="always")
def _sd_inside(w, t):  # pragma: no cover - compiled
    """max_k (|p_k(t)| - h_k) and its (k, sign) for p(t) = A + t D (box coordinates;
    A, D, h in the scratch ``w[0:3]``, ``w[3:6]``, ``w[6:9]``)."""
    best, kb, sb = -np.inf, 0, 1.0
    for k in range(3):
        p = w[k] + t * w[3 + k]
        v = abs(p) - w[6 + k]
        if v > best:
            best, kb, sb = v, k, (1.0 if p >= 0.0 else -1.0)
    return best, kb, sb


@numba.njit(cache=True, nogil=True)
def capsule_box(E, c, r, T, b, H, out, o, w):  # pragma: no cover - compiled
    """Capsule ``c`` (endpoints ``E[c]`` (2,3), radius r) vs box ``b`` (pose ``T[b]``
    (4,4), half extents ``H[b]`` (3,)): writes d, w_robot (3), w_box (3), n (3) into
    ``out[o:o+10]``; returns d. The algorithm of :func:`capsule_box_np`; ``w`` is a
    scratch array of at least 24 floats (A, D, h, the sorted cuts, n and w_box in box
    coordinates), so that a call allocates nothing."""
    for k in range(3):  # A = R^T (a0 - centre), D = R^T (a1 - a0)
        w[k] = (T[b, 0, k] * (E[c, 0, 0] - T[b, 0, 3]) + T[b, 1, k] * (E[c, 0, 1] - T[b, 1, 3])
                + T[b, 2, k] * (E[c, 0, 2] - T[b, 2, 3]))  # fmt: skip
        w[3 + k] = (T[b, 0, k] * (E[c, 1, 0] - E[c, 0, 0]) + T[b, 1, k] * (E[c, 1, 1] - E[c, 0, 1])
                    + T[b, 2, k] * (E[c, 1, 2] - E[c, 0, 2]))  # fmt: skip
        w[6 + k] = H[b, k]
    nc = 1  # cuts in w[9:17], kept sorted (insertion), w[9] = 0
    w[9] = 0.0
    for k in range(3):
        dk = w[3 + k]
        if abs(dk) > _TINY:
            for sgn in (1.0, -1.0):
                t = (sgn * w[6 + k] - w[k]) / dk
                if 0.0 < t < 1.0:
                    i = 9 + nc
                    while w[i - 1] > t:
                        w[i] = w[i - 1]
                        i -= 1
                    w[i] = t
                    nc += 1
    w[9 + nc] = 1.0
    nc += 1
    best_f, best_t = np.inf, 0.0
    in_a, in_b = 2.0, -1.0
    for i in range(nc - 1):
        ta, tb = w[9 + i], w[10 + i]
        tm = 0.5 * (ta + tb)
        alpha = beta = gam = 0.0
        outside = False
        for k in range(3):
            p = w[k] + tm * w[3 + k]
            if p > w[6 + k]:
                off = w[k] - w[6 + k]
            elif p < -w[6 + k]:
                off = w[k] + w[6 + k]
            else:
                continue
            outside = True
            alpha += w[3 + k] * w[3 + k]
            beta += w[3 + k] * off
            gam += off * off
        if not outside:
            in_a = min(in_a, ta)
            in_b = max(in_b, tb)
            continue
        t = ta
        if alpha > 0.0:
            t = min(max(-beta / alpha, ta), tb)
        f = alpha * t * t + 2.0 * beta * t + gam
        if f < best_f:
            best_f, best_t = f, t
    if in_a > in_b and best_f <= _TINY * _TINY:  # touching only: treat as inside there
        ok = True
        for k in range(3):
            if abs(w[k] + best_t * w[3 + k]) > w[6 + k]:
                ok = False
        if ok:
            in_a = in_b = best_t
    if in_a > in_b:  # outside everywhere
        t = best_t
        dist = math.sqrt(max(best_f, 0.0))
        for k in range(3):
            p = w[k] + t * w[3 + k]
            q = min(max(p, -w[6 + k]), w[6 + k])
            w[20 + k] = q
            w[17 + k] = (p - q) / dist
        d = dist - r
    else:
        tbest, vbest = in_a, _sd_inside(w, in_a)[0]
        v = _sd_inside(w, in_b)[0]
        if v < vbest:
            tbest, vbest = in_b, v
        for i in range(6):  # l_i(t) = s_i (A_k + t D_k) - h_k
            ki, si = i % 3, (1.0 if i < 3 else -1.0)
            for j in range(i + 1, 6):
                kj, sj = j % 3, (1.0 if j < 3 else -1.0)
                ds = si * w[3 + ki] - sj * w[3 + kj]
                if abs(ds) > _TINY:
                    t = ((sj * w[kj] - w[6 + kj]) - (si * w[ki] - w[6 + ki])) / ds
                    if in_a < t < in_b:
                        v = _sd_inside(w, t)[0]
                        if v < vbest:
                            tbest, vbest = t, v
        v, km, sm = _sd_inside(w, tbest)
        for k in range(3):
            w[17 + k] = 0.0
            w[20 + k] = w[k] + tbest * w[3 + k]
        w[17 + km] = sm
        w[20 + km] = sm * w[6 + km]
        d = v - r
    for i in range(3):  # world frame: n = R nb, w_box = R wb + centre, w_robot = w_box + d n
        n_i = T[b, i, 0] * w[17] + T[b, i, 1] * w[18] + T[b, i, 2] * w[19]
        w_i = T[b, i, 0] * w[20] + T[b, i, 1] * w[21] + T[b, i, 2] * w[22] + T[b, i, 3]
        out[o + 7 + i] = n_i
        out[o + 4 + i] = w_i
        out[o + 1 + i] = w_i + d * n_i
    out[o] = d
    return d


@numba.njit(cache=True, nogil=True, inline="always")
def bounding_spheres(E, radius, mid, rad):  # pragma: no cover - compiled
    """Per capsule of ``E`` (C,2,3), ``radius`` (C,): the centre ``mid[c]`` of its segment
    and the radius ``rad[c]`` of the sphere about it that holds the capsule (the broad
    phase's bound)."""
    for c in range(E.shape[0]):
        L2 = 0.0
        for k in range(3):
            mid[c, k] = 0.5 * (E[c, 0, k] + E[c, 1, k])
            L2 += (E[c, 1, k] - E[c, 0, k]) ** 2
        rad[c] = 0.5 * math.sqrt(L2) + radius[c]


@numba.njit(cache=True, nogil=True)
def distance_pairs(E, radius, T, H, pairs, d_i, out_i, out_f):  # pragma: no cover - compiled
    """Every (capsule, box) pair and the capsule pairs ``pairs`` (K,2) after the bounding
    sphere broad phase; rows ``m`` with ``d < d_i`` are written to ``out_i[m]`` = (capsule,
    other, kind) and ``out_f[m]`` = (d, w_robot, w_other, n) (:data:`N_FLOAT_COLS`).
    ``E`` (C,2,3), ``radius`` (C,), ``T`` (B,4,4), ``H`` (B,3). Needs ``C B + K`` rows of
    output; returns the count."""
    C, B, K = E.shape[0], T.shape[0], pairs.shape[0]
    mid = np.empty((C, 3))
    rad = np.empty(C)
    bounding_spheres(E, radius, mid, rad)
    w = np.empty(24)
    m = 0
    for b in range(B):
        rb = math.sqrt(H[b, 0] ** 2 + H[b, 1] ** 2 + H[b, 2] ** 2)
        for c in range(C):
            g = math.sqrt((mid[c, 0] - T[b, 0, 3]) ** 2 + (mid[c, 1] - T[b, 1, 3]) ** 2
                          + (mid[c, 2] - T[b, 2, 3]) ** 2) - rad[c] - rb  # fmt: skip
            if g >= d_i:
                continue
            if capsule_box(E, c, radius[c], T, b, H, out_f[m], 0, w) < d_i:
                out_i[m, 0], out_i[m, 1], out_i[m, 2] = c, b, KIND_BOX
                m += 1
    for k in range(K):
        a, b = pairs[k, 0], pairs[k, 1]
        g = math.sqrt((mid[a, 0] - mid[b, 0]) ** 2 + (mid[a, 1] - mid[b, 1]) ** 2
                      + (mid[a, 2] - mid[b, 2]) ** 2) - rad[a] - rad[b]  # fmt: skip
        if g >= d_i:
            continue
        if capsule_capsule(E, a, b, radius[a], radius[b], out_f[m], 0) < d_i:
            out_i[m, 0], out_i[m, 1], out_i[m, 2] = a, b, KIND_CAPSULE
            m += 1
    return m


def distance_pairs_call(ends, radius, box_T, box_h, pairs, d_i) -> PairResult:
    """:func:`distance_pairs` with fresh output arrays, as a :class:`PairResult`."""
    ends = np.ascontiguousarray(ends, dtype=float).reshape(-1, 2, 3)
    radius = np.ascontiguousarray(radius, dtype=float)
    box_T = np.ascontiguousarray(box_T, dtype=float).reshape(-1, 4, 4)
    box_h = np.ascontiguousarray(box_h, dtype=float).reshape(-1, 3)
    pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
    size = len(ends) * len(box_T) + len(pairs)
    oi = np.empty((max(size, 1), 3), dtype=np.int64)
    of = np.empty((max(size, 1), N_FLOAT_COLS))
    m = distance_pairs(ends, radius, box_T, box_h, pairs, float(d_i), oi, of)
    oi, of = oi[:m], of[:m]
    return PairResult(oi[:, 0], oi[:, 1], oi[:, 2], of[:, 0], of[:, 1:4], of[:, 4:7], of[:, 7:10])
