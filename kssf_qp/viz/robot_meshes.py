"""Triangle meshes of a robot's visual GeometryModel, in each geometry's own frame [m].

Pinocchio (through coal/assimp) has already read the URDF's DAE/STL meshes into
``coal.BVHModel`` objects with the URDF scale applied; primitives (box, sphere, cylinder,
capsule) are tessellated here with trimesh. The viewer sends these as three.js
``BufferGeometry`` (float32 positions + uint32 indices), so a recording embeds every
mesh without any external file. ``decimate`` (vertex clustering) bounds the triangle
count when a smaller file is wanted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kssf_qp.errors import MeshError


@dataclass(frozen=True)
class VisualMesh:
    """One visual geometry: vertices (V,3) float32 and faces (F,3) uint32 in frame g.

    ``geometry_id`` is the index in the GeometryModel, ``parent_joint`` the Pinocchio joint
    id it moves with, ``placement`` (4,4) the pose of g in that joint's frame (so
    ``oMg = oMi[parent_joint] @ placement``), ``rgba`` its colour (URDF material).
    """

    name: str
    geometry_id: int
    parent_joint: int
    placement: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    rgba: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])


def visual_meshes(visual_model, max_triangles: int | None = None) -> list[VisualMesh]:
    """Every geometry of ``visual_model`` (pinocchio.GeometryModel) as a triangle mesh.

    ``max_triangles``: if given, meshes with more triangles are decimated by vertex
    clustering to at most about that many. Raises MeshError for a geometry type that
    cannot be tessellated or a non-finite mesh.
    """
    out = []
    for gid, go in enumerate(visual_model.geometryObjects):
        vertices, faces = _tessellate(go)
        scale = np.asarray(go.meshScale, dtype=float).reshape(-1)
        if not _is_bvh(go.geometry) and scale.shape == (3,):
            vertices = vertices * scale
        if not np.all(np.isfinite(vertices)):
            raise MeshError(f"visual geometry {go.name!r}: non-finite vertices")
        if max_triangles is not None and len(faces) > max_triangles:
            vertices, faces = decimate(vertices, faces, max_triangles)
        rgba = np.asarray(go.meshColor, dtype=float).reshape(-1)
        if rgba.shape != (4,) or not np.all(np.isfinite(rgba)):
            rgba = np.array([0.7, 0.7, 0.7, 1.0])
        out.append(
            VisualMesh(
                name=str(go.name),
                geometry_id=gid,
                parent_joint=int(go.parentJoint),
                placement=np.array(go.placement.homogeneous, dtype=float),
                vertices=np.ascontiguousarray(vertices, dtype=np.float32),
                faces=np.ascontiguousarray(faces, dtype=np.uint32),
                rgba=np.clip(rgba, 0.0, 1.0),
            )
        )
    return out


def _is_bvh(geom) -> bool:
    return hasattr(geom, "num_tris") and hasattr(geom, "tri_indices")


def _tessellate(go) -> tuple[np.ndarray, np.ndarray]:
    import coal
    import trimesh

    g = go.geometry
    if _is_bvh(g):
        vertices = np.asarray(g.vertices(), dtype=float).reshape(-1, 3)
        faces = np.empty((g.num_tris, 3), dtype=np.int64)
        for i in range(g.num_tris):
            tri = g.tri_indices(i)
            faces[i] = (tri[0], tri[1], tri[2])
        if faces.size == 0 or vertices.size == 0:
            raise MeshError(f"visual geometry {go.name!r}: empty mesh")
        return vertices, faces
    if isinstance(g, coal.Box):
        m = trimesh.creation.box(extents=2.0 * np.asarray(g.halfSide))
    elif isinstance(g, coal.Sphere):
        m = trimesh.creation.icosphere(subdivisions=2, radius=float(g.radius))
    elif isinstance(g, coal.Cylinder):
        m = trimesh.creation.cylinder(radius=float(g.radius), height=2.0 * float(g.halfLength))
    elif isinstance(g, coal.Capsule):
        m = trimesh.creation.capsule(height=2.0 * float(g.halfLength), radius=float(g.radius))
    elif isinstance(g, coal.Cone):
        m = trimesh.creation.cone(radius=float(g.radius), height=2.0 * float(g.halfLength))
        m.apply_translation([0.0, 0.0, -float(g.halfLength)])
    else:
        raise MeshError(
            f"visual geometry {go.name!r}: type {type(g).__name__} not supported; "
            "allowed: meshes, Box, Sphere, Cylinder, Capsule, Cone"
        )
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def decimate(
    vertices: np.ndarray, faces: np.ndarray, max_triangles: int
) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering decimation to at most about ``max_triangles`` triangles.

    Vertices are snapped to a cubic grid of cell size h, each cell's vertices merged into
    their mean, and triangles that collapse (two corners in one cell) or repeat are
    dropped. h is grown by factors of 1.25 from ``diag / sqrt(max_triangles)`` until the
    count fits. Every output vertex lies within ``sqrt(3) h`` of the input vertices it
    replaces. Shapes: vertices (V,3), faces (F,3) -> (V',3), (F',3) with F' <= F.
    """
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if max_triangles < 1:
        raise MeshError(f"max_triangles must be >= 1, got {max_triangles}")
    if len(faces) <= max_triangles:
        return vertices, faces
    lo = vertices.min(axis=0)
    diag = float(np.linalg.norm(vertices.max(axis=0) - lo))
    if diag <= 0.0:
        raise MeshError("cannot decimate a mesh whose vertices all coincide")
    h = diag / np.sqrt(max_triangles)
    for _ in range(60):
        cell = np.floor((vertices - lo) / h).astype(np.int64)
        _, inverse = np.unique(cell, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        f = inverse[faces]
        keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        f = f[keep]
        if len(f):
            f = np.unique(np.sort(f, axis=1), axis=0, return_index=True)[1]
            f = inverse[faces][keep][np.sort(f)]
        if 0 < len(f) <= max_triangles:
            n_new = int(inverse.max()) + 1
            sums = np.zeros((n_new, 3))
            np.add.at(sums, inverse, vertices)
            counts = np.bincount(inverse, minlength=n_new)[:, None]
            new_v = sums / np.maximum(counts, 1)
            used, f_compact = np.unique(f, return_inverse=True)
            return new_v[used], f_compact.reshape(-1, 3)
        h *= 1.25
    raise MeshError(f"could not decimate to {max_triangles} triangles")
