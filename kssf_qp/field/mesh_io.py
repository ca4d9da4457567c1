"""Reading triangle meshes from files through trimesh (STL, OBJ, PLY, COLLADA ``.dae``...).

Meshes are loaded with ``process=False`` (no vertex merging, no face removal: degenerate
triangles are the field's business, see :mod:`kssf_qp.field.moments`). A file that holds
a scene (COLLADA always does, OBJ with several objects may) is merged into one mesh:
every scene-graph node that instances a triangle mesh contributes its vertices mapped
by the node's world transform. Non-triangle geometry (paths, point clouds) is ignored;
a file with no triangles at all is an error. COLLADA needs the ``pycollada`` package.

Vertices are multiplied by ``scale`` (file unit -> metre) and returned in the file's
frame, which becomes the field's body frame.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kssf_qp.errors import FieldInputError, MeshFileError
from kssf_qp.field.mesh_check import MeshArrays, check_mesh


def _check_scale(scale) -> float:
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise FieldInputError(f"scale must be a finite number > 0, got {scale!r}") from None
    if not (math.isfinite(s) and s > 0):
        raise FieldInputError(f"scale must be a finite number > 0, got {s}")
    return s


def load_mesh(path, scale: float = 1.0) -> MeshArrays:
    """Load ``path`` as one triangle mesh, vertices scaled by ``scale`` [m per file unit].

    Raises :class:`~kssf_qp.errors.MeshFileError` if the file is missing, cannot be
    parsed, or holds no triangles; :class:`~kssf_qp.errors.MeshError` (from
    :func:`~kssf_qp.field.mesh_check.check_mesh`) for non-finite or bad arrays.
    """
    s = _check_scale(scale)
    p = Path(path)
    if not p.is_file():
        raise MeshFileError(f"mesh file {p} does not exist (or is not a file)")
    import trimesh

    try:
        loaded = trimesh.load(str(p), process=False)
    except Exception as exc:  # trimesh raises many kinds (ValueError, KeyError, ...)
        hint = ""
        if p.suffix.lower() == ".dae":
            try:
                import collada  # noqa: F401
            except ImportError:
                hint = " (reading COLLADA .dae needs the 'pycollada' package)"
        raise MeshFileError(
            f"cannot read {p} as a triangle mesh: {type(exc).__name__}: {exc}{hint}"
        ) from None
    parts: list[tuple[np.ndarray, np.ndarray]] = []
    if isinstance(loaded, trimesh.Trimesh):
        parts.append((np.asarray(loaded.vertices), np.asarray(loaded.faces)))
    elif isinstance(loaded, trimesh.Scene):
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            geom = loaded.geometry.get(geom_name)
            if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
                verts = np.asarray(geom.vertices, dtype=np.float64)
                T = np.asarray(transform, dtype=np.float64)
                parts.append((verts @ T[:3, :3].T + T[:3, 3], np.asarray(geom.faces)))
    parts = [(v, f) for v, f in parts if len(f)]
    if not parts:
        raise MeshFileError(
            f"{p} holds no triangles (got a {type(loaded).__name__}); a mesh file with "
            "triangle faces is needed"
        )
    offsets = np.cumsum([0] + [v.shape[0] for v, _ in parts[:-1]])
    vertices = np.vstack([v for v, _ in parts]) * s
    faces = np.vstack(
        [np.asarray(f, dtype=np.intp) + o for (_, f), o in zip(parts, offsets, strict=True)]
    )
    return check_mesh(vertices, faces)
