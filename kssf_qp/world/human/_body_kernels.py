"""The compiled box-frame kernels of :mod:`kssf_qp.world.human.body`, with their loop forms.

:func:`frame_rows_loops` computes the box poses and, on request, the box twists of one
keypoint frame in scalar code, following the operations of the numpy references
(``HumanBody.box_poses_numpy``, :func:`box_rates_py`) in their order; :func:`box_rows`
writes one frame into a row of the human source's blocks and :func:`box_frames` does F
frames at once. With numba (:mod:`kssf_qp._jit`) they are compiled (:data:`frame_rows`,
:data:`box_rows_kernel`, :data:`box_frames_kernel`); without, ``frame_rows`` is the loop
form and the two block kernels are None (the body model then uses its numpy references).
The constant tables ``idx`` and ``geo`` (keypoint rows, per-part neutral orientation and
direction) are built by the body model from its parts.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import enabled, njit


def _mm3(A, B, out):
    """``out[:3, :3] = A @ B`` for (3,3) A, B (sums in index order, as the references)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


def _skew_into(k0, k1, k2, K):
    """``K = [k]x`` (3,3)."""
    K[0, 0] = 0.0
    K[0, 1] = -k2
    K[0, 2] = k1
    K[1, 0] = k2
    K[1, 1] = 0.0
    K[1, 2] = -k0
    K[2, 0] = -k1
    K[2, 1] = k0
    K[2, 2] = 0.0


def frame_rows_loops(kp, kv, idx, geo, T, V, W, ok, rates, M):
    """Box poses and, if ``rates``, box twists of one keypoint frame, written into outputs.

    ``kp`` (K,3) [m] keypoints and ``kv`` (K,3) [m/s] their velocities (read only if
    ``rates``); ``idx``, ``geo``: the tables ``body._IDX``, ``body._GEO``; ``M`` (9,3,3)
    scratch. Writes, for every part p, ``T[p]`` (4,4) and ``ok[p]`` as
    ``HumanBody.box_poses``, and with ``rates`` ``V[p]`` (3,) [m/s], the mean of the bone's
    two keypoint velocities, and ``W[p]`` (3,) [rad/s], the exact angular velocity of
    ``HumanBody.box_angular_velocities`` (zero where not ``ok``). Scalar code with the
    operations of the references (``HumanBody.box_poses_numpy``, :func:`box_rates_py`) in
    their order; no allocations. Compiled by numba.
    """
    B = ok.shape[0]
    pel, nec, shl, shr = idx[2 * B], idx[2 * B + 1], idx[2 * B + 2], idx[2 * B + 3]
    Rt, dRt, A, dA, K, dK, RA, X, Y = M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8]
    # ---- torso reference R_t = [x y z] (module docstring) and, with rates, dR_t
    zt0 = kp[nec, 0] - kp[pel, 0]
    zt1 = kp[nec, 1] - kp[pel, 1]
    zt2 = kp[nec, 2] - kp[pel, 2]
    yt0 = kp[shl, 0] - kp[shr, 0]
    yt1 = kp[shl, 1] - kp[shr, 1]
    yt2 = kp[shl, 2] - kp[shr, 2]
    nz = math.sqrt(zt0 * zt0 + zt1 * zt1 + zt2 * zt2)
    torso_ok = (math.isfinite(nz) and nz > 1e-3 and math.isfinite(yt0) and math.isfinite(yt1)
                and math.isfinite(yt2))  # fmt: skip
    ny = 1.0
    z0 = z1 = z2 = y0 = y1 = y2 = 0.0
    if torso_ok:
        z0 = zt0 / nz
        z1 = zt1 / nz
        z2 = zt2 / nz
        yz = yt0 * z0 + yt1 * z1 + yt2 * z2
        w0 = yt0 - yz * z0
        w1 = yt1 - yz * z1
        w2 = yt2 - yz * z2
        ny = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if ny < 1e-3:
            torso_ok = False
        else:
            y0 = w0 / ny
            y1 = w1 / ny
            y2 = w2 / ny
            Rt[0, 0] = y1 * z2 - y2 * z1
            Rt[1, 0] = y2 * z0 - y0 * z2
            Rt[2, 0] = y0 * z1 - y1 * z0
            Rt[0, 1], Rt[1, 1], Rt[2, 1] = y0, y1, y2
            Rt[0, 2], Rt[1, 2], Rt[2, 2] = z0, z1, z2
    if rates and torso_ok:
        zd0 = kv[nec, 0] - kv[pel, 0]
        zd1 = kv[nec, 1] - kv[pel, 1]
        zd2 = kv[nec, 2] - kv[pel, 2]
        yd0 = kv[shl, 0] - kv[shr, 0]
        yd1 = kv[shl, 1] - kv[shr, 1]
        yd2 = kv[shl, 2] - kv[shr, 2]
        zzd = z0 * zd0 + z1 * zd1 + z2 * zd2
        dz0 = (zd0 - z0 * zzd) / nz
        dz1 = (zd1 - z1 * zzd) / nz
        dz2 = (zd2 - z2 * zzd) / nz
        yz = yt0 * z0 + yt1 * z1 + yt2 * z2
        q = (yd0 * z0 + yd1 * z1 + yd2 * z2) + (yt0 * dz0 + yt1 * dz1 + yt2 * dz2)
        e0 = yd0 - q * z0 - yz * dz0
        e1 = yd1 - q * z1 - yz * dz1
        e2 = yd2 - q * z2 - yz * dz2
        ye = y0 * e0 + y1 * e1 + y2 * e2
        dy0 = (e0 - y0 * ye) / ny
        dy1 = (e1 - y1 * ye) / ny
        dy2 = (e2 - y2 * ye) / ny
        dRt[0, 0] = (dy1 * z2 - dy2 * z1) + (y1 * dz2 - y2 * dz1)
        dRt[1, 0] = (dy2 * z0 - dy0 * z2) + (y2 * dz0 - y0 * dz2)
        dRt[2, 0] = (dy0 * z1 - dy1 * z0) + (y0 * dz1 - y1 * dz0)
        dRt[0, 1], dRt[1, 1], dRt[2, 1] = dy0, dy1, dy2
        dRt[0, 2], dRt[1, 2], dRt[2, 2] = dz0, dz1, dz2
    # ---- the eight boxes
    for p in range(B):
        ia, ib = idx[p], idx[B + p]
        Tp = T[p]
        for r in range(3):
            m = 0.5 * (kp[ia, r] + kp[ib, r])
            Tp[r, 3] = m if math.isfinite(m) else 0.0
            Tp[3, r] = 0.0
        Tp[3, 3] = 1.0
        b0 = kp[ib, 0] - kp[ia, 0]
        b1 = kp[ib, 1] - kp[ia, 1]
        b2 = kp[ib, 2] - kp[ia, 2]
        n = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        okp = torso_ok and math.isfinite(n) and n > 1e-3
        ok[p] = okp
        if rates:
            for r in range(3):
                V[p, r] = 0.5 * (kv[ia, r] + kv[ib, r])
                W[p, r] = 0.0
        if not okp:
            for r in range(3):
                for c in range(3):
                    Tp[r, c] = 1.0 if r == c else 0.0
            continue
        u0 = b0 / n
        u1 = b1 / n
        u2 = b2 / n
        d0 = u0 * Rt[0, 0] + u1 * Rt[1, 0] + u2 * Rt[2, 0]  # d = R_t^T u
        d1 = u0 * Rt[0, 1] + u1 * Rt[1, 1] + u2 * Rt[2, 1]
        d2 = u0 * Rt[0, 2] + u1 * Rt[1, 2] + u2 * Rt[2, 2]
        a0, a1, a2 = geo[p, 3, 0], geo[p, 3, 1], geo[p, 3, 2]  # d0 of the part
        c = a0 * d0 + a1 * d1 + a2 * d2
        regular = c > -1.0 + 1e-9
        den = 1.0 + c
        if regular:  # shortest arc A = I + K + K^2 / (1 + c), K = [a x d]x
            _skew_into(a1 * d2 - a2 * d1, a2 * d0 - a0 * d2, a0 * d1 - a1 * d0, K)
            _mm3(K, K, X)  # K^2
            for i in range(3):
                for j in range(3):
                    A[i, j] = ((1.0 if i == j else 0.0) + K[i, j]) + X[i, j] / den
        else:  # antiparallel: rotation by pi about the axis orthogonal to a closest to x
            w0, w1, w2 = 1.0 - a0 * a0, 0.0 - a0 * a1, 0.0 - a0 * a2
            if math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) < 1e-6:
                w0, w1, w2 = 0.0 - a1 * a0, 1.0 - a1 * a1, 0.0 - a1 * a2
            nw = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            w0, w1, w2 = w0 / nw, w1 / nw, w2 / nw
            A[0, 0], A[0, 1], A[0, 2] = 2.0 * w0 * w0 - 1.0, 2.0 * w0 * w1, 2.0 * w0 * w2
            A[1, 0], A[1, 1], A[1, 2] = 2.0 * w1 * w0, 2.0 * w1 * w1 - 1.0, 2.0 * w1 * w2
            A[2, 0], A[2, 1], A[2, 2] = 2.0 * w2 * w0, 2.0 * w2 * w1, 2.0 * w2 * w2 - 1.0
        R0 = geo[p]
        _mm3(Rt, A, RA)
        _mm3(RA, R0, Tp)  # R = R_t A R0
        if not rates:
            continue
        # ---- omega = vee(dR R^T), dR = (dR_t A + R_t dA) R0
        g0 = kv[ib, 0] - kv[ia, 0]
        g1 = kv[ib, 1] - kv[ia, 1]
        g2 = kv[ib, 2] - kv[ia, 2]
        ug = u0 * g0 + u1 * g1 + u2 * g2
        du0 = (g0 - u0 * ug) / n
        du1 = (g1 - u1 * ug) / n
        du2 = (g2 - u2 * ug) / n
        # dd = dR_t^T u + R_t^T du
        e0 = (u0 * dRt[0, 0] + u1 * dRt[1, 0] + u2 * dRt[2, 0]) + (
            du0 * Rt[0, 0] + du1 * Rt[1, 0] + du2 * Rt[2, 0])
        e1 = (u0 * dRt[0, 1] + u1 * dRt[1, 1] + u2 * dRt[2, 1]) + (
            du0 * Rt[0, 1] + du1 * Rt[1, 1] + du2 * Rt[2, 1])
        e2 = (u0 * dRt[0, 2] + u1 * dRt[1, 2] + u2 * dRt[2, 2]) + (
            du0 * Rt[0, 2] + du1 * Rt[1, 2] + du2 * Rt[2, 2])
        if regular:
            _skew_into(a1 * e2 - a2 * e1, a2 * e0 - a0 * e2, a0 * e1 - a1 * e0, dK)
            dc = a0 * e0 + a1 * e1 + a2 * e2
            _mm3(dK, K, Y)
            _mm3(K, dK, RA)  # RA is free again: R_t A is in Tp @ R0^T, recomputed below
            f = dc / (den * den)
            for i in range(3):
                for j in range(3):
                    dA[i, j] = (dK[i, j] + (Y[i, j] + RA[i, j]) / den) - X[i, j] * f
        else:
            for i in range(3):
                for j in range(3):
                    dA[i, j] = 0.0
        _mm3(dRt, A, X)
        _mm3(Rt, dA, Y)
        for i in range(3):
            for j in range(3):
                X[i, j] = X[i, j] + Y[i, j]
        _mm3(X, R0, Y)  # dR
        # W = dR R^T with R = Tp[:3, :3]
        w10 = Y[1, 0] * Tp[0, 0] + Y[1, 1] * Tp[0, 1] + Y[1, 2] * Tp[0, 2]
        w01 = Y[0, 0] * Tp[1, 0] + Y[0, 1] * Tp[1, 1] + Y[0, 2] * Tp[1, 2]
        w20 = Y[2, 0] * Tp[0, 0] + Y[2, 1] * Tp[0, 1] + Y[2, 2] * Tp[0, 2]
        w02 = Y[0, 0] * Tp[2, 0] + Y[0, 1] * Tp[2, 1] + Y[0, 2] * Tp[2, 2]
        w21 = Y[2, 0] * Tp[1, 0] + Y[2, 1] * Tp[1, 1] + Y[2, 2] * Tp[1, 2]
        w12 = Y[1, 0] * Tp[2, 0] + Y[1, 1] * Tp[2, 1] + Y[1, 2] * Tp[2, 2]
        W[p, 0] = 0.5 * (w21 - w12)
        W[p, 1] = 0.5 * (w02 - w20)
        W[p, 2] = 0.5 * (w10 - w01)


def box_rows(kpv, idx, geo, Tb, Vb, okb, i, rates):
    """:func:`frame_rows_loops` of the frame ``kpv`` (2,K,3) (positions, velocities) into row
    ``i`` of the blocks ``Tb`` (R,8,4,4), ``Vb`` (R,2,8,3) (``v_o``, ``omega``), ``okb``
    (R,8): the per-tick call of :class:`HumanSource`. Compiled by numba."""
    M = np.empty((9, 3, 3))
    frame_rows(kpv[0], kpv[1], idx, geo, Tb[i], Vb[i, 0], Vb[i, 1], okb[i], rates, M)


def box_frames(kp, idx, geo):
    """Box poses of F frames ``kp`` (F,K,3) -> ``T`` (F,8,4,4), ``ok`` (F,8) (poses of
    :func:`frame_rows_loops`). Compiled by numba."""
    F, B = kp.shape[0], idx.shape[0] // 2 - 2
    T = np.empty((F, B, 4, 4))
    ok = np.empty((F, B), dtype=np.bool_)
    M = np.empty((9, 3, 3))
    V = np.empty((B, 3))
    for f in range(F):
        frame_rows(kp[f], kp[f], idx, geo, T[f], V, V, ok[f], False, M)
    return T, ok


if enabled():
    _mm3 = njit(_mm3, inline="always")
    _skew_into = njit(_skew_into, inline="always")
    frame_rows = njit(frame_rows_loops)
    box_rows_kernel = njit(box_rows)
    box_frames_kernel = njit(box_frames)
else:  # KSSF_QP_NO_NUMBA=1: the numpy references serve (HumanBody.box_poses_numpy, ...)
    frame_rows = frame_rows_loops
    box_rows_kernel = box_frames_kernel = None


def _cross3(a, b):
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _skew3(k):
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def _mm(A, B):
    """A @ B for (3,3) matrices (explicit loops)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


def _mtv(A, v):
    """A^T v for a (3,3) matrix and a (3,) vector."""
    return np.array(
        [
            A[0, 0] * v[0] + A[1, 0] * v[1] + A[2, 0] * v[2],
            A[0, 1] * v[0] + A[1, 1] * v[1] + A[2, 1] * v[2],
            A[0, 2] * v[0] + A[1, 2] * v[1] + A[2, 2] * v[2],
        ]
    )


def box_rates_py(kp, kv, prox, dist, D0, R0, torso):
    """Angular velocities (B,3) of the boxes (HumanBody.box_angular_velocities): the
    reference of the compiled :func:`frame_rows_loops`, used without numba."""
    B = prox.shape[0]
    out = np.zeros((B, 3))
    zt = kp[torso[1]] - kp[torso[0]]
    zd = kv[torso[1]] - kv[torso[0]]
    yt = kp[torso[2]] - kp[torso[3]]
    yd = kv[torso[2]] - kv[torso[3]]
    nz = np.sqrt(zt @ zt)
    if not (np.isfinite(nz) and nz > 1e-3 and np.all(np.isfinite(yt))):
        return out
    z = zt / nz
    dz = (zd - z * (z @ zd)) / nz
    yz = yt @ z
    y1 = yt - yz * z
    dy1 = yd - ((yd @ z) + (yt @ dz)) * z - yz * dz
    ny = np.sqrt(y1 @ y1)
    if ny < 1e-3:
        return out
    y = y1 / ny
    dy = (dy1 - y * (y @ dy1)) / ny
    x = _cross3(y, z)
    dx = _cross3(dy, z) + _cross3(y, dz)
    R_t = np.empty((3, 3))
    dR_t = np.empty((3, 3))
    for i in range(3):
        R_t[i, 0], R_t[i, 1], R_t[i, 2] = x[i], y[i], z[i]
        dR_t[i, 0], dR_t[i, 1], dR_t[i, 2] = dx[i], dy[i], dz[i]
    for p in range(B):
        bone = kp[dist[p]] - kp[prox[p]]
        dbone = kv[dist[p]] - kv[prox[p]]
        n = np.sqrt(bone @ bone)
        if not (np.isfinite(n) and n > 1e-3):
            continue
        u = bone / n
        du = (dbone - u * (u @ dbone)) / n
        d = _mtv(R_t, u)
        dd = _mtv(dR_t, u) + _mtv(R_t, du)
        a = D0[p]
        c = a @ d
        if not c > -1.0 + 1e-9:
            # antiparallel branch: A depends on d0 only, so dA = 0
            ex = np.array([1.0, 0.0, 0.0])
            axis = ex - a[0] * a
            if np.sqrt(axis @ axis) < 1e-6:
                axis = np.array([0.0, 1.0, 0.0]) - a[1] * a
            axis = axis / np.sqrt(axis @ axis)
            A = 2.0 * np.outer(axis, axis) - np.eye(3)
            dA = np.zeros((3, 3))
        else:
            K = _skew3(_cross3(a, d))
            dK = _skew3(_cross3(a, dd))
            dc = a @ dd
            den = 1.0 + c
            KK = _mm(K, K)
            A = np.eye(3) + K + KK / den
            dA = dK + (_mm(dK, K) + _mm(K, dK)) / den - KK * (dc / (den * den))
        R = _mm(_mm(R_t, A), R0[p])
        dR = _mm(_mm(dR_t, A) + _mm(R_t, dA), R0[p])
        W = _mm(dR, R.T)
        out[p, 0] = 0.5 * (W[2, 1] - W[1, 2])
        out[p, 1] = 0.5 * (W[0, 2] - W[2, 0])
        out[p, 2] = 0.5 * (W[1, 0] - W[0, 1])
    return out
