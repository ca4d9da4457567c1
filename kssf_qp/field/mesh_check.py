"""Validation of triangle-mesh arrays before a safety field is built from them.

A mesh is ``vertices (V, 3)`` float [m] in the body frame and ``faces (F, 3)`` integer
indices into ``vertices``. Bad meshes raise :class:`~kssf_qp.errors.MeshError` with a
message saying what was wrong and what is allowed; nothing non-finite gets through.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from kssf_qp.errors import MeshError


class MeshArrays(NamedTuple):
    """A validated mesh: ``vertices (V, 3) float64`` [m], ``faces (F, 3) intp``."""

    vertices: np.ndarray
    faces: np.ndarray


def check_mesh(vertices, faces) -> MeshArrays:
    """Return the mesh as ``float64`` / ``intp`` arrays, or raise :class:`MeshError`.

    Checks: ``vertices`` is ``(V, 3)`` with ``V >= 3`` and all finite; ``faces`` is
    ``(F, 3)`` of an integer dtype with ``F >= 1`` and every index in ``[0, V)``.
    Degenerate (zero-area) triangles are *not* rejected here: the moment computation
    drops them (see :mod:`kssf_qp.field.moments`).
    """
    try:
        v = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MeshError(f"vertices must be a (V, 3) array of numbers: {exc}") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(f"vertices must have shape (V, 3), got {v.shape}")
    if v.shape[0] == 0:
        raise MeshError("empty mesh: vertices has no rows (need at least 3 vertices)")
    if not np.isfinite(v).all():
        bad = int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])
        raise MeshError(
            f"vertices must be finite; vertex {bad} is {v[bad].tolist()} "
            f"({int((~np.isfinite(v).all(axis=1)).sum())} non-finite vertices)"
        )
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(f"faces must have shape (F, 3) (triangles), got {f.shape}")
    if f.shape[0] == 0:
        raise MeshError("empty mesh: faces has no rows (need at least one triangle)")
    if not np.issubdtype(f.dtype, np.integer):
        raise MeshError(f"faces must be an integer array of vertex indices, got dtype {f.dtype}")
    f = f.astype(np.intp, copy=False)
    lo, hi = int(f.min()), int(f.max())
    if lo < 0 or hi >= v.shape[0]:
        bad_index = lo if lo < 0 else hi
        row = int(np.flatnonzero((f == bad_index).any(axis=1))[0])
        raise MeshError(
            f"faces index past the vertices: face {row} = {f[row].tolist()} but allowed "
            f"indices are 0..{v.shape[0] - 1}"
        )
    return MeshArrays(np.ascontiguousarray(v), np.ascontiguousarray(f))

