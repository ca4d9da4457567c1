"""Independent reference: Radon's 7-point degree-5 rule on each triangle (tests only).

Shares no code with the closed forms: it evaluates eq. 1 (``elementary_field``) at the
quadrature points of every triangle and averages with the rule's weights, then combines
the triangles with weights computed here from the raw vertex cross products. A degree-5
rule integrates the cubic elementary field exactly, so agreement is to round-off.
"""

from __future__ import annotations

import math

import numpy as np

_S15 = math.sqrt(15.0)
_A1, _B1 = (6.0 - _S15) / 21.0, (9.0 + 2.0 * _S15) / 21.0
_A2, _B2 = (6.0 + _S15) / 21.0, (9.0 - 2.0 * _S15) / 21.0
#: Barycentric coordinates (7, 3) and weights (7,) summing to 1.
BARY = np.array(
    [
        [1 / 3, 1 / 3, 1 / 3],
        *([_B1, _A1, _A1], [_A1, _B1, _A1], [_A1, _A1, _B1]),
        *([_B2, _A2, _A2], [_A2, _B2, _A2], [_A2, _A2, _B2]),
    ]
)
WEIGHTS = np.array([9 / 40] + [(155 - _S15) / 1200] * 3 + [(155 + _S15) / 1200] * 3)


def quadrature_points(vertices, faces):
    """Points (F, 7, 3) and per-triangle areas (F,) of the rule on each triangle."""
    tri = np.asarray(vertices, float)[np.asarray(faces)]  # (F, 3, 3)
    pts = np.einsum("qj,fjk->fqk", BARY, tri)
    cr = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return pts, 0.5 * np.sqrt((cr**2).sum(-1))


def triangle_weights(areas, weighting):
    if weighting == "triangle":
        return np.full(areas.shape, 1.0 / areas.size)
    return areas / areas.sum()


def mesh_average(vertices, faces, weighting, integrand):
    """sum_i w_i * (rule mean over triangle i of integrand(points (F, 7, 3)))."""
    pts, areas = quadrature_points(vertices, faces)
    vals = integrand(pts)  # (F, 7) or (F, 7, 3)
    per_tri = (
        np.tensordot(vals, WEIGHTS, axes=([1], [0]))
        if vals.ndim == 2
        else np.einsum("fqk,q->fk", vals, WEIGHTS)
    )
    w = triangle_weights(areas, weighting)
    return np.tensordot(w, per_tri, axes=([0], [0]))
