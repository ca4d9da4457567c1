"""numba kernels of the escape planner (``escape.py``): the capsules' forward kinematics
at any posture and the predicted clearance of constant-velocity motions.

:func:`chain_capsules` places the capsule segments at a posture ``q`` from the joint
table of :class:`~kssf_qp.controllers.safety.escape.ChainTable` (per joint: parent,
placement in the parent (4,4), kind 1 revolute / 2 prismatic, unit axis, q index);
:func:`predict_boxes` moves the packed sources' boxes along their twists;
:func:`plan_clearance` scores candidate joint velocities by the smallest capsule
distance to the predicted boxes (and between the arm-arm capsule pairs) over the
instants, and a motion predicted to touch by the time of its first touch. The numpy
references (``*_np``) are the same formulas, tested equal.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import jitable, njit
from kssf_qp.robot import _distance_kernels as dk

#: the depth a touch is ranked by is clipped here [m] (so that one instant earlier always
#: ranks lower: the score of a touch at instant s of S is in [-(S - s) - DEPTH_M, -(S - s)))
DEPTH_M = 0.5


@jitable
def first_touch_score(d, n_instants, s):
    """The score of a motion whose distance ``d`` < 0 [m] at instant ``s`` (0-based, of
    ``n_instants``) is its first touch: ``max(d, -DEPTH_M) - (n_instants - s)``, below every
    clearance, and a later first touch above a sooner one (one formula for the compiled
    kernel, which compiles it in, and its numpy reference, which calls it)."""
    return max(d, -DEPTH_M) - (n_instants - s)


def _axis_transform_np(kind: int, axis: np.ndarray, x: float) -> np.ndarray:
    T = np.eye(4)
    if kind == 1:  # c I + s [a]x + (1 - c) a a^T, as pinocchio (a as given)
        a = np.asarray(axis, dtype=float)
        c, s = math.cos(x), math.sin(x)
        K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        T[:3, :3] = c * np.eye(3) + s * K + (1.0 - c) * np.outer(a, a)
    elif kind == 2:
        T[:3, 3] = axis * x
    return T


def chain_capsules_np(q, parent, M, kind, axis, qidx, cap_joint, p0, p1):
    """(C,2,3) capsule segment ends in the world at ``q`` (numpy reference)."""
    J = len(parent)
    T = np.zeros((J, 4, 4))
    T[0] = np.eye(4)
    for j in range(1, J):
        T[j] = T[parent[j]] @ M[j] @ _axis_transform_np(kind[j], axis[j], q[qidx[j]])
    C = len(cap_joint)
    E = np.zeros((C, 2, 3))
    for c in range(C):
        Tj = T[cap_joint[c]]
        E[c, 0] = Tj[:3, :3] @ p0[c] + Tj[:3, 3]
        E[c, 1] = Tj[:3, :3] @ p1[c] + Tj[:3, 3]
    return E


@njit(inline="always")
def _rotation(ax, ay, az, angle, R):  # pragma: no cover - compiled
    """``R[:3, :3]`` = the rotation by ``angle`` [rad] about the unit axis (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + ax * ax * v, ax * ay * v - az * s, ax * az * v + ay * s
    R[1, 0], R[1, 1], R[1, 2] = ay * ax * v + az * s, c + ay * ay * v, ay * az * v - ax * s
    R[2, 0], R[2, 1], R[2, 2] = az * ax * v - ay * s, az * ay * v + ax * s, c + az * az * v


@njit
def chain_capsules(q, parent, M, kind, axis, qidx, cap_joint, p0, p1, T, E):  # pragma: no cover
    """:func:`chain_capsules_np` into the buffers ``T`` (J,4,4) and ``E`` (C,2,3)."""
    J = parent.shape[0]
    for i in range(4):
        for k in range(4):
            T[0, i, k] = 1.0 if i == k else 0.0
    A = np.empty((4, 4))
    B = np.empty((4, 4))
    for j in range(1, J):
        for i in range(4):
            for k in range(4):
                A[i, k] = 0.0 if i != k else 1.0
        x = q[qidx[j]]
        ax, ay, az = axis[j, 0], axis[j, 1], axis[j, 2]
        if kind[j] == 1:
            _rotation(ax, ay, az, x, A)
        elif kind[j] == 2:
            A[0, 3], A[1, 3], A[2, 3] = ax * x, ay * x, az * x
        P = parent[j]
        for i in range(4):  # B = T[parent] M[j]
            for k in range(4):
                acc = 0.0
                for m in range(4):
                    acc += T[P, i, m] * M[j, m, k]
                B[i, k] = acc
        for i in range(4):  # T[j] = B A
            for k in range(4):
                acc = 0.0
                for m in range(4):
                    acc += B[i, m] * A[m, k]
                T[j, i, k] = acc
    for c in range(cap_joint.shape[0]):
        jj = cap_joint[c]
        for i in range(3):
            E[c, 0, i] = (T[jj, i, 0] * p0[c, 0] + T[jj, i, 1] * p0[c, 1] + T[jj, i, 2] * p0[c, 2]
                          + T[jj, i, 3])  # fmt: skip
            E[c, 1, i] = (T[jj, i, 0] * p1[c, 0] + T[jj, i, 1] * p1[c, 1] + T[jj, i, 2] * p1[c, 2]
                          + T[jj, i, 3])  # fmt: skip


def _rotation_np(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    return _axis_transform_np(1, w / th, th)[:3, :3]


def predict_boxes_np(S, taus):
    """(T (len(taus) B, 4, 4), H (len(taus) B, 3)): the box of packed source b at instant s
    is row ``s B + b`` (numpy reference of :func:`predict_boxes`)."""
    B = len(S)
    T = np.zeros((len(taus) * B, 4, 4))
    H = np.zeros((len(taus) * B, 3))
    for s, tau in enumerate(taus):
        for b in range(B):
            Twl = S[b, :16].reshape(4, 4)
            R = _rotation_np(S[b, 19:22] * tau) @ Twl[:3, :3]
            t = s * B + b
            T[t, :3, :3] = R
            T[t, :3, 3] = Twl[:3, 3] + S[b, 16:19] * tau + R @ S[b, 22:25]
            T[t, 3, 3] = 1.0
            H[t] = S[b, 25:28]
    return T, H


def plan_clearance_np(q, V, k0, k1, lo, hi, taus, S, radius, pairs, parent, M, kind, axis,
                      qidx, cap_joint, p0, p1, cap, best, out):
    """Numpy reference of :func:`plan_clearance` (no bounding-sphere skips: every pair is
    measured; the same values)."""
    boxT, boxH = predict_boxes_np(S, taus)
    B = len(S)
    kbest, vbest = k0, -np.inf
    for k in range(k0, k1):
        val = cap
        for s, tau in enumerate(taus):
            E = chain_capsules_np(np.clip(q + V[k] * tau, lo, hi), parent, M, kind, axis,
                                  qidx, cap_joint, p0, p1)
            for b in range(B):
                for c in range(len(radius)):
                    val = min(val, dk.capsule_box_np(E[c, 0], E[c, 1], radius[c],
                                                     boxT[s * B + b], boxH[s * B + b])[0])
            for a, c in pairs:
                val = min(val, dk.capsule_capsule_np(E[a, 0], E[a, 1], radius[a], E[c, 0],
                                                     E[c, 1], radius[c])[0])
            if val < 0.0:  # the first touch: its time ranks the motion (see plan_clearance)
                val = first_touch_score(val, len(taus), s)
                break
            if val <= best:
                break
        out[k] = val
        if val > vbest:
            vbest, kbest = val, k
        best = max(best, val)
    return vbest, kbest


@njit
def predict_boxes(S, taus, T, H):  # pragma: no cover - compiled
    """:func:`predict_boxes_np` into ``T`` (len(taus) B, 4, 4) and ``H`` (len(taus) B, 3)."""
    B = S.shape[0]
    R = np.empty((3, 3))
    Q = np.empty((3, 3))
    for s in range(taus.shape[0]):
        tau = taus[s]
        for b in range(B):
            wx, wy, wz = S[b, 19] * tau, S[b, 20] * tau, S[b, 21] * tau
            th = math.sqrt(wx * wx + wy * wy + wz * wz)
            if th < 1e-12:
                for i in range(3):
                    for k in range(3):
                        Q[i, k] = 1.0 if i == k else 0.0
            else:
                _rotation(wx / th, wy / th, wz / th, th, Q)
            for i in range(3):
                for k in range(3):
                    R[i, k] = S[b, 4 * i + k]
            t = s * B + b
            for i in range(3):
                for k in range(3):
                    T[t, i, k] = Q[i, 0] * R[0, k] + Q[i, 1] * R[1, k] + Q[i, 2] * R[2, k]
            for i in range(3):
                T[t, i, 3] = (S[b, 4 * i + 3] + S[b, 16 + i] * tau + T[t, i, 0] * S[b, 22]
                              + T[t, i, 1] * S[b, 23] + T[t, i, 2] * S[b, 24])  # fmt: skip
                H[t, i] = S[b, 25 + i]
            T[t, 3, 0] = T[t, 3, 1] = T[t, 3, 2] = 0.0
            T[t, 3, 3] = 1.0


@njit
def plan_clearance(q, V, k0, k1, lo, hi, taus, S, radius, pairs, parent, M, kind, axis, qidx,
                   cap_joint, p0, p1, cap, best, out):  # pragma: no cover - compiled
    """``out[k]`` for ``k0 <= k < k1``: the smallest distance [m], capped at ``cap``,
    between the capsules and the sources' boxes (and the capsule pairs ``pairs`` (K,2))
    over the instants ``taus`` (S,) [s], with the robot at ``clip(q + V[k] tau, lo, hi)``
    and the boxes of the packed sources ``S`` predicted by :func:`predict_boxes`; if the
    motion is predicted to touch (a distance below 0), first at instant ``s`` (0-based),
    its score is ``max(d_s, -DEPTH_M) - (S - s)``: a later first touch ranks higher, then a
    shallower one (the prediction is least sure far ahead, and the plan is renewed before
    then). A
    motion is dropped once its value falls to ``best`` (the best so far, raised as motions
    are scored; its ``out`` is then an upper bound at or below that best). Bounding spheres
    skip the pairs that cannot lower a motion's value. Returns (best value, its index)."""
    n = V.shape[1]
    NS = taus.shape[0]
    B = S.shape[0]
    C = cap_joint.shape[0]
    boxT = np.empty((NS * B, 4, 4))
    boxH = np.empty((NS * B, 3))
    predict_boxes(S, taus, boxT, boxH)
    brad = np.empty(NS * B)
    for t in range(NS * B):
        brad[t] = math.sqrt(boxH[t, 0] ** 2 + boxH[t, 1] ** 2 + boxH[t, 2] ** 2)
    T = np.empty((parent.shape[0], 4, 4))
    E = np.empty((C, 2, 3))
    mid = np.empty((C, 3))
    crad = np.empty(C)
    qt = np.empty(n)
    w = np.empty(24)
    o = np.empty(10)
    vbest, kbest = -np.inf, k0
    for k in range(k0, k1):
        val = cap
        for s in range(NS):
            tau = taus[s]
            for j in range(n):
                qt[j] = min(max(q[j] + V[k, j] * tau, lo[j]), hi[j])
            chain_capsules(qt, parent, M, kind, axis, qidx, cap_joint, p0, p1, T, E)
            dk.bounding_spheres(E, radius, mid, crad)
            for b in range(B):
                bb = s * B + b
                for c in range(C):
                    g = math.sqrt((mid[c, 0] - boxT[bb, 0, 3]) ** 2
                                  + (mid[c, 1] - boxT[bb, 1, 3]) ** 2
                                  + (mid[c, 2] - boxT[bb, 2, 3]) ** 2) - crad[c] - brad[bb]
                    if g >= val:
                        continue
                    d = dk.capsule_box(E, c, radius[c], boxT, bb, boxH, o, 0, w)
                    if d < val:
                        val = d
            for p in range(pairs.shape[0]):
                a, b2 = pairs[p, 0], pairs[p, 1]
                g = math.sqrt((mid[a, 0] - mid[b2, 0]) ** 2 + (mid[a, 1] - mid[b2, 1]) ** 2
                              + (mid[a, 2] - mid[b2, 2]) ** 2) - crad[a] - crad[b2]
                if g >= val:
                    continue
                d = dk.capsule_capsule(E, a, b2, radius[a], radius[b2], o, 0)
                if d < val:
                    val = d
            if val < 0.0:  # the first touch (later instants cannot rank it lower)
                val = first_touch_score(val, NS, s)
                break
            if val <= best:
                break
        out[k] = val
        if val > vbest:
            vbest, kbest = val, k
        if val > best:
            best = val
    return vbest, kbest
