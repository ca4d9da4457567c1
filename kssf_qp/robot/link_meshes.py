"""The triangle mesh of a robot link, in the link's body frame.

A Pinocchio ``GeometryObject`` holds a coal geometry (a ``BVHModel`` loaded from the URDF's
mesh file with ``meshScale`` already applied by the loader, or a primitive: box, cylinder,
sphere, capsule) and its ``placement`` relative to the parent *joint* frame. The mesh of
link frame ``f`` is

    V_f = placement(f)^-1 * placement(geometry) * V_geometry            [m]

so the field built from it lives in frame f, whose world pose Pinocchio gives as ``oMf``.
Primitives are triangulated (trimesh) at a resolution fine enough for the field moments.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin
import trimesh

from kssf_qp.errors import MeshError

#: Segments around the axis of triangulated cylinders, capsules and spheres.
PRIMITIVE_SECTIONS = 32


class LinkMesh(NamedTuple):
    """A triangle mesh in a link frame: ``vertices`` (V,3) [m], ``faces`` (F,3) int."""

    vertices: np.ndarray
    faces: np.ndarray
    geometry_names: tuple[str, ...]

    def digest(self) -> str:
        """SHA-256 of the vertex (float64) and face (int64) bytes: the mesh's identity."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.vertices, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.faces, dtype="<i8").tobytes())
        return h.hexdigest()


def geometry_mesh(geom) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V,3) and faces (F,3) of a coal geometry, in the geometry's own frame."""
    if isinstance(geom, coal.BVHModelBase):
        V = np.array(geom.vertices(), dtype=float).reshape(-1, 3)
        n = int(geom.num_tris)
        F = np.empty((n, 3), dtype=np.int64)
        for i in range(n):
            t = geom.tri_indices(i)
            F[i] = (t[0], t[1], t[2])
        return V, F
    if isinstance(geom, coal.Box):
        m = trimesh.creation.box(extents=2.0 * np.asarray(geom.halfSide, dtype=float))
    elif isinstance(geom, coal.Cylinder):
        m = trimesh.creation.cylinder(
            radius=float(geom.radius),
            height=2.0 * float(geom.halfLength),
            sections=PRIMITIVE_SECTIONS,
        )
    elif isinstance(geom, coal.Sphere):
        m = trimesh.creation.icosphere(subdivisions=2, radius=float(geom.radius))
    elif isinstance(geom, coal.Capsule):
        m = trimesh.creation.capsule(
            height=2.0 * float(geom.halfLength),
            radius=float(geom.radius),
            count=[PRIMITIVE_SECTIONS, PRIMITIVE_SECTIONS],
        )
    else:
        raise MeshError(
            f"cannot triangulate geometry of type {type(geom).__name__}; supported: mesh "
            "(BVHModel), Box, Cylinder, Sphere, Capsule"
        )
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def link_mesh(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    frame_id: int,
    geometry_ids: Sequence[int],
) -> LinkMesh:
    """Merge the given geometry objects into one mesh expressed in frame ``frame_id``.

    Every geometry must hang on the same joint as the frame. Raises MeshError when the result
    is empty or not finite.
    """
    frame = model.frames[frame_id]
    M_fj = frame.placement.inverse()  # joint frame -> link frame
    Vs, Fs, names = [], [], []
    offset = 0
    for gid in geometry_ids:
        go = geometry_model.geometryObjects[gid]
        if go.parentJoint != frame.parentJoint:
            raise MeshError(
                f"geometry {go.name!r} hangs on joint {model.names[go.parentJoint]!r}, not on "
                f"{model.names[frame.parentJoint]!r} like frame {frame.name!r}"
            )
        V, F = geometry_mesh(go.geometry)
        if len(F) == 0:
            continue
        M = (M_fj * go.placement).homogeneous
        Vs.append(V @ M[:3, :3].T + M[:3, 3])
        Fs.append(F + offset)
        offset += len(V)
        names.append(go.name)
    if not Fs:
        raise MeshError(f"link frame {frame.name!r} has no triangles in its geometry")
    V = np.concatenate(Vs)
    F = np.concatenate(Fs)
    if not np.all(np.isfinite(V)):
        raise MeshError(f"link frame {frame.name!r}: non-finite mesh vertices")
    return LinkMesh(V, F, tuple(names))
