"""Bounding-sphere lower bounds of the ground truth's broad phase, compiled.

For robot geometry ``g`` (bounding sphere centre ``c_g`` in its own frame, radius ``r_g``)
placed by the rows ``raw[ids[g]] = [R column-major (9), t (3)]`` of Pinocchio's
``geometry_data.oMg`` and object ``s`` (centre ``e_s`` in its frame, radius ``r_s``) at
the world pose ``T_s`` (4,4)::

    lb[s, g] = |(R_g c_g + t_g) - (R_s e_s + t_s)| - r_g - r_s  <=  distance(g, s)

(every point of a body lies within its sphere). :func:`place_centres` writes the robot's
world centres; :func:`sphere_bounds` the (S, G) bounds and returns False when a pose has
a non-finite entry. The numpy forms in :class:`kssf_qp.robot.collision.CollisionChecker`
are the references these are tested against.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import njit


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
