"""Edge topology: a closed box, the box with a face removed, two boxes sharing an edge."""

import numpy as np
import trimesh

from kssf_qp.field.mesh_topology import edge_topology


def _box(offset=(0.0, 0.0, 0.0)):
    m = trimesh.creation.box((1.0, 1.0, 1.0))
    return m.vertices + np.asarray(offset), m.faces


def test_a_closed_box_and_its_stl_soup():
    v, f = _box()
    assert edge_topology(v, f) == (18, 0, 0)
    soup_v = v[f].reshape(-1, 3)                      # every triangle with its own vertices
    soup_f = np.arange(len(soup_v)).reshape(-1, 3)
    assert edge_topology(soup_v, soup_f).closed and edge_topology(soup_v, soup_f).manifold


def test_a_missing_face_opens_four_edges_and_a_shared_edge_is_nonmanifold():
    v, f = _box()
    t = edge_topology(v, f[2:])                       # one square side = two triangles gone
    assert (t.open_edges, t.nonmanifold_edges) == (4, 0) and not t.closed
    v2, f2 = _box((1.0, 1.0, 0.0))                   # touches the first box along one edge
    both = edge_topology(np.vstack([v, v2]), np.vstack([f, f2 + len(v)]))
    assert both.closed and not both.manifold and both.nonmanifold_edges >= 1
