"""Mesh files through trimesh: STL / OBJ / PLY / COLLADA, scene merge, scale."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from kssf_qp.errors import MeshFileError
from kssf_qp.field import SafetyField
from kssf_qp.field.mesh_io import load_mesh
from kssf_qp.field.shapes import box_mesh

from .helpers import robot_mesh


@pytest.mark.parametrize("ext", ["stl", "obj", "ply"])
def test_formats_round_trip_to_same_field(tmp_path, ext):
    v, f = box_mesh([0.2, 0.3, 0.4])
    v = v + np.array([1.0, -2.0, 0.5])
    path = tmp_path / f"box.{ext}"
    trimesh.Trimesh(v, f, process=False).export(path)
    a = SafetyField.from_file(path, 2.0, weighting="area")
    b = SafetyField.from_mesh(v, f, 2.0, weighting="area")
    np.testing.assert_allclose(a.m1, b.m1, atol=1e-6)  # STL stores float32
    np.testing.assert_allclose(a.cov, b.cov, atol=1e-6)
    assert a.n_triangles == 12
    s = SafetyField.from_file(path, 2.0, scale=1e-3, weighting="area")
    np.testing.assert_allclose(s.m1, a.m1 * 1e-3, rtol=1e-12)
    np.testing.assert_allclose(s.cov, a.cov * 1e-6, rtol=1e-10, atol=1e-20)


def test_scene_is_merged_with_node_transforms(tmp_path):
    """A two-part GLB scene: each part placed by its node transform, then merged."""
    v, f = box_mesh([0.1, 0.1, 0.1])
    scene = trimesh.Scene()
    T1 = np.eye(4)
    T1[:3, 3] = [1.0, 0.0, 0.0]
    T2 = trimesh.transformations.rotation_matrix(0.7, [0, 0, 1])
    T2[:3, 3] = [0.0, 2.0, 0.0]
    scene.add_geometry(trimesh.Trimesh(v, f, process=False), node_name="a", transform=T1)
    scene.add_geometry(trimesh.Trimesh(v * 2, f, process=False), node_name="b", transform=T2)
    path = tmp_path / "scene.glb"
    scene.export(path)
    mesh = load_mesh(path)
    assert mesh.faces.shape == (24, 3)
    expected = np.vstack([v + T1[:3, 3], (v * 2) @ T2[:3, :3].T + T2[:3, 3]])
    got = np.sort(np.round(mesh.vertices, 6), axis=0)
    np.testing.assert_allclose(got, np.sort(np.round(expected, 6), axis=0), atol=1e-6)
    field = SafetyField.from_file(path, 1.0)  # triangle weighting: both parts weigh 12/24
    np.testing.assert_allclose(field.m1, [0.5, 1.0, 0.0], atol=1e-6)


def test_collada_robot_link():
    pytest.importorskip("collada", reason="COLLADA needs pycollada")
    path = robot_mesh("panda_description/meshes/visual/link1.dae")
    stl = robot_mesh("panda_description/meshes/collision/link1.stl")
    dae = SafetyField.from_file(path, 1.0, weighting="area")
    col = SafetyField.from_file(stl, 1.0, weighting="area")
    assert dae.n_triangles > 10_000 and col.n_triangles == 300
    # visual and collision meshes of the same link: same place, similar centroid (< 1 cm)
    assert np.linalg.norm(dae.m1 - col.m1) < 0.01
    assert 0.1 < dae.bounding_radius < 0.3


def test_point_cloud_is_not_a_mesh(tmp_path):
    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).normal(size=(10, 3))).export(path)
    with pytest.raises(MeshFileError, match="no triangles"):
        load_mesh(path)
