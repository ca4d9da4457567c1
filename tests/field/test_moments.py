"""Closed-form surface moments: per triangle vs quadrature, numba vs numpy, dropping,
weightings and re-tessellation."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp._jit import enabled as numba_enabled
from kssf_qp.errors import MeshError
from kssf_qp.field import SafetyField, surface_moments
from kssf_qp.field.moments import triangle_moments
from kssf_qp.field.shapes import box_mesh, subdivide

from .helpers import random_mesh, rel_err
from .quadrature import BARY, WEIGHTS, mesh_average


def test_triangle_moments_match_quadrature():
    rng = np.random.default_rng(0)
    tri = rng.normal(size=(50, 3, 3)) + rng.normal(size=(50, 1, 3)) * 5
    tm = triangle_moments(tri)
    pts = np.einsum("qj,fjk->fqk", BARY, tri)
    m1 = np.einsum("fqk,q->fk", pts, WEIGHTS)
    M2 = np.einsum("fqi,fqj,q->fij", pts, pts, WEIGHTS)
    m3 = np.einsum("fq,fqk,q->fk", (pts**2).sum(-1), pts, WEIGHTS)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert rel_err(tm.m1, m1) < 1e-13
    assert rel_err(tm.M2, M2) < 1e-13
    assert rel_err(tm.m3, m3) < 1e-13
    assert rel_err(tm.area, area) < 1e-13


@pytest.mark.parametrize("weighting", ["triangle", "area"])
def test_surface_moments_are_weighted_triangle_moments(weighting):
    rng = np.random.default_rng(1)
    v, f = random_mesh(rng, 30, 70, offset=(0, 0, 4))
    mom = surface_moments(v, f, weighting)
    tm = triangle_moments(v[f])
    w = np.full(len(f), 1 / len(f)) if weighting == "triangle" else tm.area / tm.area.sum()
    assert rel_err(mom.m1, w @ tm.m1) < 1e-12
    assert rel_err(mom.M2, np.einsum("f,fij->ij", w, tm.M2)) < 1e-12
    assert rel_err(mom.m3, w @ tm.m3) < 1e-12
    assert mom.area == pytest.approx(tm.area.sum(), rel=1e-13)
    r = np.sqrt(((v[np.unique(f)] - mom.m1) ** 2).sum(1)).max()
    assert mom.bounding_radius == pytest.approx(r, rel=1e-13)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("weighting", ["triangle", "area"])
def test_numba_and_numpy_backends_agree(seed, weighting):
    if not numba_enabled():
        pytest.skip("numba not available")
    rng = np.random.default_rng(seed)
    v, f = random_mesh(rng, 60, 5000, offset=rng.normal(size=3) * 10)
    f[:7, 2] = f[:7, 0]  # some degenerate triangles
    a = surface_moments(v, f, weighting, backend="numba")
    b = surface_moments(v, f, weighting, backend="numpy")
    assert a.n_triangles == b.n_triangles == len(f) - 7
    assert a.n_dropped == b.n_dropped == 7
    for name in ("m1", "cov", "k3", "M2", "m3"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= 1e-12 * max(1.0, np.abs(y).max()), (seed, name, x, y)
    assert a.area == pytest.approx(b.area, rel=1e-13)
    assert a.bounding_radius == pytest.approx(b.bounding_radius, rel=1e-13)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.vertices, b.vertices)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_degenerate_triangles_are_dropped_and_counted(backend):
    if backend == "numba" and not numba_enabled():
        pytest.skip("numba not available")
    rng = np.random.default_rng(3)
    v, f = random_mesh(rng, 20, 30)
    good = SafetyField.from_mesh(v, f, 1.0)
    # add: repeated index, collinear (midpoint) and a vertex used only by degenerate faces
    v2 = np.vstack([v, 0.5 * (v[0] + v[1]), [[9.0, 9.0, 9.0]]])
    extra = np.array([[0, 0, 1], [0, 1, len(v)], [len(v) + 1, len(v) + 1, 2]])
    mom = surface_moments(v2, np.vstack([f, extra]), "triangle", backend=backend)
    assert mom.n_dropped == 3 and mom.n_triangles == 30
    # Exactly the field of the good part with 1/N over the kept triangles:
    np.testing.assert_allclose(mom.m1, good.m1, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(mom.cov, good.cov, rtol=1e-12, atol=1e-15)
    # The unreferenced vertices are gone from the kept mesh.
    assert mom.vertices.shape[0] == len(np.unique(f))
    assert not np.isclose(mom.vertices, 9.0).all(axis=1).any()


def test_all_degenerate_raises():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(MeshError, match="degenerate"):
        SafetyField.from_mesh(v, [[0, 1, 2], [0, 0, 1]], 1.0)


def test_box_geometry():
    size = np.array([0.4, 0.6, 1.0])
    v, f = box_mesh(size)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    # outward winding: divergence theorem volume is +abc
    volume = (np.einsum("fk,fk->f", tri[:, 0], n)).sum() / 6
    assert volume == pytest.approx(size.prod(), rel=1e-14)
    field = SafetyField.box(size, 1.0, weighting="area")
    assert field.area == pytest.approx(2 * (0.24 + 0.4 + 0.6), rel=1e-14)
    np.testing.assert_allclose(field.m1, 0.0, atol=1e-15)


@pytest.mark.parametrize("size", [(1.0, 1.0, 1.0), (0.3, 0.5, 1.1)])
def test_full_subdivision_leaves_both_weightings_unchanged(size):
    """Midpoint 1->4 splits a triangle into 4 of equal area with mean moments equal to the
    parent's, so *uniform* subdivision cannot change either weighting (not even eq. 8)."""
    v, f = box_mesh(size)
    v4, f4 = subdivide(v, f)
    assert len(f4) == 48
    for w in ("area", "triangle"):
        a = surface_moments(v, f, w)
        b = surface_moments(v4, f4, w)
        assert np.abs(a.M2 - b.M2).max() < 1e-14 and np.abs(a.m3 - b.m3).max() < 1e-14, w
        assert np.abs(a.m1 - b.m1).max() < 1e-15


def test_area_weighting_invariant_triangle_weighting_changes_on_nonuniform_retessellation():
    """Subdivide only the two triangles of the box's top face (z = +c/2), 12 -> 18 faces.

    Area weighting (the surface average) is unchanged. Triangle weighting (eq. 8) now gives
    the top face 8/18 of the weight instead of 2/12, so m1 moves from 0 to (0, 0, c/6):
    the top face's centroid c/2 weighs 8/18 and the bottom's -c/2 weighs 2/18. On this
    0.5 x 0.8 x 1.2 m box with gamma = 1 the static field at the origin goes from
    0.323611 to 0.360463 (+11.4 %) and its gradient from 0 to (0, 0, -c/3); with area
    weighting it stays 0.296207 (both checked against the quadrature reference).
    """
    a, b, c = 0.5, 0.8, 1.2
    v, f = box_mesh([a, b, c])
    top = np.all(np.isclose(v[f][:, :, 2], c / 2), axis=1)
    assert top.sum() == 2
    v2, f2 = subdivide(v, f, face_mask=top)
    assert len(f2) == 18
    area0, area1 = surface_moments(v, f, "area"), surface_moments(v2, f2, "area")
    assert np.abs(area0.M2 - area1.M2).max() < 1e-15
    assert np.abs(area0.m3 - area1.m3).max() < 1e-15
    tri0, tri1 = surface_moments(v, f, "triangle"), surface_moments(v2, f2, "triangle")
    np.testing.assert_allclose(tri0.m1, 0.0, atol=1e-15)
    np.testing.assert_allclose(tri1.m1, [0.0, 0.0, c / 6], atol=1e-15)
    # the change seen through the field: static value at the origin
    o = np.zeros(3)
    for w, before, after in (("triangle", 0.323611, 0.360463), ("area", 0.296207, 0.296207)):
        f0 = SafetyField.from_mesh(v, f, 1.0, weighting=w)
        f1 = SafetyField.from_mesh(v2, f2, 1.0, weighting=w)
        ref0 = mesh_average(v, f, w, lambda p: (p**2).sum(-1))
        ref1 = mesh_average(v2, f2, w, lambda p: (p**2).sum(-1))
        assert f0.value(o) == pytest.approx(ref0, rel=1e-12)
        assert f1.value(o) == pytest.approx(ref1, rel=1e-12)
        assert (f0.value(o), f1.value(o)) == pytest.approx((before, after), abs=1e-6), w
    assert SafetyField.from_mesh(v2, f2, 1.0).gradient(o) == pytest.approx([0.0, 0.0, -c / 3])


def test_moments_quadrature_on_subdivided_mesh():
    """Area weighting of a 4x subdivided random mesh equals the original (and quadrature)."""
    rng = np.random.default_rng(9)
    v, f = random_mesh(rng, 15, 20)
    v4, f4 = subdivide(v, f)
    a, b = surface_moments(v, f, "area"), surface_moments(v4, f4, "area")
    assert rel_err(b.M2, a.M2) < 1e-12 and rel_err(b.m3, a.m3) < 1e-12
    ref = mesh_average(v4, f4, "area", lambda p: (p**2).sum(-1)[..., None] * p)
    assert rel_err(b.m3, ref) < 1e-12
