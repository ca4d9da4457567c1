"""Edge topology of a triangle mesh: is it closed (every edge shared by two triangles) and
manifold (no edge shared by more than two)?

The safety field of eqs. 6-8 is a sum over the mesh's triangles and is defined for any
triangle soup; but an open mesh (a missing face) has no field where the face is missing,
and a non-manifold one counts some surface twice, so ``kssf-qp validate`` warns about both.
Vertices are merged where their coordinates are equal (an STL file repeats each vertex in
every triangle that uses it).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class EdgeTopology(NamedTuple):
    """Edge counts of a mesh: ``edges`` distinct edges, ``open_edges`` used by one
    triangle only (a hole's rim), ``nonmanifold_edges`` used by three or more."""

    edges: int
    open_edges: int
    nonmanifold_edges: int

    @property
    def closed(self) -> bool:
        return self.open_edges == 0

    @property
    def manifold(self) -> bool:
        return self.nonmanifold_edges == 0


def edge_topology(vertices: np.ndarray, faces: np.ndarray) -> EdgeTopology:
    """The :class:`EdgeTopology` of ``vertices`` (V, 3), ``faces`` (F, 3) (degenerate
    triangles, with a repeated vertex, are left out)."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.intp).reshape(-1, 3)
    _, inverse = np.unique(v, axis=0, return_inverse=True)
    f = inverse.reshape(-1)[f]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return EdgeTopology(len(counts), int(np.sum(counts == 1)), int(np.sum(counts > 2)))
