"""Small mesh generators and re-tessellation used by the field, its tests and benchmark.

All return :class:`~kssf_qp.field.mesh_check.MeshArrays` (``vertices (V, 3)`` [m],
``faces (F, 3)`` int, outward counter-clockwise winding).
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp.errors import FieldInputError
from kssf_qp.field.mesh_check import MeshArrays, check_mesh

# Unit cube corners (index = 4 x + 2 y + z bits) and its 12 outward triangles.
_CUBE_FACES = np.array(
    [
        [0, 1, 3], [0, 3, 2],  # x = -1/2
        [4, 6, 7], [4, 7, 5],  # x = +1/2
        [0, 4, 5], [0, 5, 1],  # y = -1/2
        [2, 3, 7], [2, 7, 6],  # y = +1/2
        [0, 2, 6], [0, 6, 4],  # z = -1/2
        [1, 5, 7], [1, 7, 3],  # z = +1/2
    ],
    dtype=np.intp,
)  # fmt: skip


def box_mesh(size) -> MeshArrays:
    """The 12-triangle box of edge lengths ``size (3,)`` [m], centred at the origin."""
    try:
        s = np.asarray(size, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FieldInputError(f"box size must be 3 numbers [m]: {exc}") from None
    if s.shape != (3,) or not np.isfinite(s).all() or (s <= 0).any():
        raise FieldInputError(
            f"box size must be 3 finite edge lengths > 0 [m], got {np.asarray(size).tolist()}"
        )
    bits = np.array([[(i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(8)], dtype=np.float64)
    return MeshArrays((bits - 0.5) * s, _CUBE_FACES.copy())


def subdivide(vertices, faces, face_mask=None) -> MeshArrays:
    """Midpoint 1->4 subdivision of the triangles selected by ``face_mask (F,) bool``.

    ``face_mask=None`` subdivides every triangle. Midpoints of shared edges are shared,
    so a closed mesh stays closed when all faces are subdivided. Vectorised.
    """
    v, f = check_mesh(vertices, faces)
    if face_mask is None:
        sel = np.ones(f.shape[0], dtype=bool)
    else:
        sel = np.asarray(face_mask, dtype=bool)
        if sel.shape != (f.shape[0],):
            raise FieldInputError(f"face_mask must have shape ({f.shape[0]},), got {sel.shape}")
    fs = f[sel]
    edges = np.stack([fs[:, [0, 1]], fs[:, [1, 2]], fs[:, [2, 0]]], axis=1).reshape(-1, 2)
    edges.sort(axis=1)
    uniq, inverse = np.unique(edges, axis=0, return_inverse=True)
    mids = 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])
    m = (inverse.reshape(-1) + v.shape[0]).reshape(-1, 3)  # midpoint of edges 01, 12, 20
    a, b, c = fs[:, 0], fs[:, 1], fs[:, 2]
    m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
    new = np.concatenate(
        [
            np.stack([a, m01, m20], 1),
            np.stack([m01, b, m12], 1),
            np.stack([m20, m12, c], 1),
            np.stack([m01, m12, m20], 1),
        ]
    )
    return MeshArrays(np.vstack([v, mids]), np.vstack([f[~sel], new]))


def torus_mesh(n_major: int, n_minor: int, radius: float = 0.3, tube: float = 0.1) -> MeshArrays:
    """A closed torus grid with exactly ``2 n_major n_minor`` triangles [m]."""
    if n_major < 3 or n_minor < 3:
        raise FieldInputError(f"torus needs n_major, n_minor >= 3, got {n_major}, {n_minor}")
    u = np.arange(n_major) * (2 * math.pi / n_major)
    w = np.arange(n_minor) * (2 * math.pi / n_minor)
    uu, ww = np.meshgrid(u, w, indexing="ij")
    ring = radius + tube * np.cos(ww)
    verts = np.stack([ring * np.cos(uu), ring * np.sin(uu), tube * np.sin(ww)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    i1, j1 = (i + 1) % n_major, (j + 1) % n_minor
    p00, p10 = i * n_minor + j, i1 * n_minor + j
    p01, p11 = i * n_minor + j1, i1 * n_minor + j1
    faces = np.concatenate(
        [np.stack([p00, p10, p11], -1).reshape(-1, 3), np.stack([p00, p11, p01], -1).reshape(-1, 3)]
    )
    return MeshArrays(verts, faces.astype(np.intp))
