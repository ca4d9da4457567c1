"""Lower bounds of the ground truth's broad phase, compiled: bounding spheres and capsules.

For robot geometry ``g`` (bounding sphere centre ``c_g`` in its own frame, radius ``r_g``)
placed by the rows ``raw[ids[g]] = [R column-major (9), t (3)]`` of Pinocchio's
``geometry_data.oMg`` and object ``s`` (centre ``e_s`` in its frame, radius ``r_s``) at
the world pose ``T_s`` (4,4)::

    lb[s, g] = |(R_g c_g + t_g) - (R_s e_s + t_s)| - r_g - r_s  <=  distance(g, s)

(every point of a body lies within its sphere). :func:`place_centres` writes the robot's
world centres; :func:`sphere_bounds` the (S, G) bounds and returns False when a pose has
a non-finite entry. The numpy forms in :class:`kssf_qp.robot.collision.CollisionChecker`
are the references these are tested against.

:func:`capsule_box_min` is the tighter bound of box objects, from the robot's capsules
(:mod:`kssf_qp.robot.capsules`: each contains its joint's collision geometry; segment
ends in the joint frame, placed by the rows of ``data.oMi``). Per (capsule, box):

* apart: their distance (:func:`kssf_qp.robot._distance_kernels.capsule_box`), a lower
  bound of the distance of everything the capsule contains;
* overlapping: minus an upper bound of the capsule's penetration depth, the smallest
  translation along one of the box's three axes or the three cross products of the
  segment with them that separates the two (``min(hi_box - lo_cap, hi_cap - lo_box)``
  on that axis). A translation that separates the capsule separates what it contains,
  so the contents' penetration depth is no larger, and minus it bounds the signed
  distance (coal's ``-depth`` when overlapping) from below. (The capsule-box signed
  distance itself is ``-`` the depth of the deepest point, which can be smaller than
  the penetration depth: no bound.)

The object's bound is the smallest over the capsules. :func:`capsule_box_min_series`
gives it at many instants at once from the capsules' world segments (as the robot's
kinematics computes them each tick), with no placement at all.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import njit
from kssf_qp.robot._distance_kernels import N_FLOAT_COLS, capsule_box


@njit
def place_centres(raw, ids, c_local, out):  # pragma: no cover - compiled
    for g in range(ids.shape[0]):
        i = ids[g]
        for j in range(3):
            out[g, j] = (raw[i, j] * c_local[g, 0] + raw[i, 3 + j] * c_local[g, 1]
                         + raw[i, 6 + j] * c_local[g, 2] + raw[i, 9 + j])


@njit
def sphere_bounds(T, c_world, r, ext_c, ext_r, lb):  # pragma: no cover - compiled
    for s in range(T.shape[0]):
        for a in range(4):
            for b in range(4):
                if not math.isfinite(T[s, a, b]):
                    return False
        cs = np.empty(3)
        for j in range(3):
            cs[j] = (T[s, j, 0] * ext_c[s, 0] + T[s, j, 1] * ext_c[s, 1]
                     + T[s, j, 2] * ext_c[s, 2] + T[s, j, 3])
        for g in range(c_world.shape[0]):
            dx = c_world[g, 0] - cs[0]
            dy = c_world[g, 1] - cs[1]
            dz = c_world[g, 2] - cs[2]
            lb[s, g] = math.sqrt(dx * dx + dy * dy + dz * dz) - r[g] - ext_r[s]
    return True


@njit
def capsule_box_min(raw, cap_joint, p0, p1, radius, T, H, boxes, out):  # pragma: no cover
    C = cap_joint.shape[0]
    E = np.empty((C, 2, 3))
    for c in range(C):
        j = cap_joint[c]
        for k in range(3):
            E[c, 0, k] = (raw[j, k] * p0[c, 0] + raw[j, 3 + k] * p0[c, 1]
                          + raw[j, 6 + k] * p0[c, 2] + raw[j, 9 + k])
            E[c, 1, k] = (raw[j, k] * p1[c, 0] + raw[j, 3 + k] * p1[c, 1]
                          + raw[j, 6 + k] * p1[c, 2] + raw[j, 9 + k])
    _placed_min(E, radius, T, H, boxes, out)


@njit
def capsule_box_min_series(E, radius, T, H, boxes, out):  # pragma: no cover - compiled
    """:func:`capsule_box_min` at many instants from the capsules' world segments:
    ``E`` (n, C, 2, 3), object poses ``T`` (n, S, 4, 4), ``out`` (n, S) (box rows only).
    Returns False, with ``out`` partly written, when an entry of ``E`` or ``T`` is not
    finite."""
    for i in range(E.shape[0]):
        for v in E[i].flat:
            if not math.isfinite(v):
                return False
        for v in T[i].flat:
            if not math.isfinite(v):
                return False
        _placed_min(E[i], radius, T[i], H, boxes, out[i])
    return True


@njit(inline="always")
def _placed_min(E, radius, T, H, boxes, out):  # pragma: no cover - compiled
    """``out[b]`` = the bound of each box ``b`` of ``boxes`` from the placed capsules
    ``E`` (C, 2, 3): the smallest over the capsules."""
    C = E.shape[0]
    row = np.empty(N_FLOAT_COLS)
    w = np.empty(24)
    for i in range(boxes.shape[0]):
        b = boxes[i]
        best = np.inf
        for c in range(C):
            d = capsule_box(E, c, radius[c], T, b, H, row, 0, w)
            if d < 0.0:
                d = -_depth_bound(E, c, radius[c], T, b, H)
            if d < best:
                best = d
        out[b] = best


@njit
def _depth_bound(E, c, r, T, b, H):  # pragma: no cover - compiled
    u = np.empty(3)
    for k in range(3):
        u[k] = E[c, 1, k] - E[c, 0, k]
    best = np.inf
    n = np.empty(3)
    for a in range(6):
        if a < 3:
            for k in range(3):
                n[k] = T[b, k, a]
        else:  # u x (box axis a - 3)
            e0, e1, e2 = T[b, 0, a - 3], T[b, 1, a - 3], T[b, 2, a - 3]
            n[0] = u[1] * e2 - u[2] * e1
            n[1] = u[2] * e0 - u[0] * e2
            n[2] = u[0] * e1 - u[1] * e0
            L = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            if L < 1e-9:
                continue
            for k in range(3):
                n[k] /= L
        s0 = n[0] * E[c, 0, 0] + n[1] * E[c, 0, 1] + n[2] * E[c, 0, 2]
        s1 = n[0] * E[c, 1, 0] + n[1] * E[c, 1, 1] + n[2] * E[c, 1, 2]
        lo_c, hi_c = min(s0, s1) - r, max(s0, s1) + r
        cb = n[0] * T[b, 0, 3] + n[1] * T[b, 1, 3] + n[2] * T[b, 2, 3]
        ext = 0.0
        for k in range(3):
            ext += H[b, k] * abs(n[0] * T[b, 0, k] + n[1] * T[b, 1, k] + n[2] * T[b, 2, k])
        depth = min(cb + ext - lo_c, hi_c - (cb - ext))
        if depth < best:
            best = depth
    return max(best, 0.0)
