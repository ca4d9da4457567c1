"""Open and non-manifold meshes are counted (for the warning a mesh source gives), checked
against trimesh's own edge bookkeeping."""

from __future__ import annotations

import numpy as np
import trimesh

from kssf_qp.field.mesh_check import closedness


def _unmerged(m: trimesh.Trimesh):
    """Every triangle with its own three corners, as an STL file stores them."""
    return m.vertices[m.faces].reshape(-1, 3), np.arange(3 * len(m.faces)).reshape(-1, 3)


def test_closed_meshes_have_no_open_edges():
    for m in (trimesh.creation.box(), trimesh.creation.icosphere(2),
              trimesh.creation.cylinder(radius=0.1, height=0.3, sections=16)):
        assert m.is_watertight
        assert closedness(m.vertices, m.faces).closed
        assert closedness(*_unmerged(m)).closed   # STL-style corners are merged first


def test_boundary_edges_match_trimesh_on_random_holes():
    rng = np.random.default_rng(0)
    sphere = trimesh.creation.icosphere(2)
    for _ in range(10):
        keep = rng.random(len(sphere.faces)) > 0.1
        m = trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)
        expected = len(trimesh.grouping.group_rows(m.edges_sorted, require_count=1))
        c = closedness(*_unmerged(m))
        assert c.boundary_edges == expected > 0
        assert c.nonmanifold_edges == 0 and not c.closed


def test_a_third_triangle_on_an_edge_is_non_manifold():
    box = trimesh.creation.box()
    a, b = box.edges_unique[0]
    far = box.vertices.mean(axis=0) + np.full(3, 5.0)
    V = np.vstack([box.vertices, far])
    F = np.vstack([box.faces, [a, b, len(V) - 1]])
    c = closedness(V, F)
    assert c.nonmanifold_edges == 1
    assert c.boundary_edges == 2          # the fin's two free edges


def test_degenerate_triangles_have_no_edges():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 0]])
    assert closedness(V, [[0, 1, 2]]).closed
