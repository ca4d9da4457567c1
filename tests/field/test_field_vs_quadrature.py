"""CSF value and gradient against independent numerics (eqs. 5-8, Remark 2).

Reference: Radon's degree-5 rule applied to eq. 1 on every triangle
(``quadrature.py``, no shared code with the closed forms), and central finite
differences of the value for the gradient. Relative error <= 1e-9 is required; the
gammas are chosen above eq. 2's bound (x2) so the field has no cancellation to zero.
"""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.field import SafetyField
from kssf_qp.field.elementary import elementary_field, elementary_gradient

from .helpers import random_mesh, rel_err, robot_mesh
from .quadrature import mesh_average

RTOL = 1e-9


def _reference(vertices, faces, weighting, gamma, r, v):
    val = mesh_average(vertices, faces, weighting, lambda p: elementary_field(p, r, v, gamma))
    grad = mesh_average(vertices, faces, weighting, lambda p: elementary_gradient(p, r, v, gamma))
    return val, grad


def _check_points(field, vertices, faces, rng, n_points, spread, center):
    for _ in range(n_points):
        r = center + rng.normal(size=3) * spread
        v = rng.normal(size=3) * 0.7
        gamma = 2.0 * field.gamma_lower_bound(r, v) + 0.1
        f = field.with_gamma(gamma)
        ref_val, ref_grad = _reference(vertices, faces, field.weighting, gamma, r, v)
        info = f"r={r.tolist()} v={v.tolist()} gamma={gamma} weighting={field.weighting}"
        assert rel_err(f.value(r, v), ref_val) <= RTOL, info
        assert rel_err(f.gradient(r, v), ref_grad) <= RTOL, info
        # static field (eq. 7) too
        ref_s, ref_sg = _reference(vertices, faces, field.weighting, gamma, r, np.zeros(3))
        assert rel_err(f.value(r), ref_s) <= RTOL, info
        assert rel_err(f.gradient(r), ref_sg) <= RTOL, info


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("weighting", ["triangle", "area"])
def test_random_mesh_matches_quadrature(seed, weighting):
    rng = np.random.default_rng(seed)
    # Meshes off the frame origin (offset up to 20 m) exercise the centred form.
    offset = rng.normal(size=3) * [0.0, 2.0, 20.0][seed % 3]
    v, f = random_mesh(rng, 30 + 10 * seed, 50 + 20 * seed, offset=offset, scale=0.3)
    field = SafetyField.from_mesh(v, f, 1.0, weighting=weighting)
    assert field.n_dropped == 0
    c = v.mean(axis=0)
    _check_points(field, v, f, rng, 4, 0.5, c)  # near and inside the mesh
    _check_points(field, v, f, rng, 3, 50.0, c)  # far away


@pytest.mark.parametrize("weighting", ["triangle", "area"])
def test_batched_matches_quadrature(weighting):
    rng = np.random.default_rng(11)
    v, f = random_mesh(rng, 25, 40, offset=(1.0, -2.0, 0.5), scale=0.2)
    field = SafetyField.from_mesh(v, f, 1.0, weighting=weighting)
    R = rng.normal(size=(20, 3)) + np.array([1.0, -2.0, 0.5])
    V = rng.normal(size=(20, 3)) * 0.5
    gamma = 2.0 * field.gamma_lower_bound(R, V).max() + 0.1
    f2 = field.with_gamma(gamma)
    vals, grads = f2.value(R, V), f2.gradient(R, V)
    for k in range(R.shape[0]):
        ref_val, ref_grad = _reference(v, f, weighting, gamma, R[k], V[k])
        assert rel_err(vals[k], ref_val) <= RTOL, (k, R[k], V[k])
        assert rel_err(grads[k], ref_grad) <= RTOL, (k, R[k], V[k])
    # one v broadcast over many r
    one = f2.value(R, V[0])
    for k in range(R.shape[0]):
        assert one[k] == pytest.approx(f2.value(R[k], V[0]), rel=1e-14)


@pytest.mark.parametrize(
    "relative",
    [
        "panda_description/meshes/collision/link1.stl",
        "panda_description/meshes/visual/link1.dae",
    ],
)
def test_robot_link_matches_quadrature(relative):
    path = robot_mesh(relative)
    if path.suffix == ".dae":
        pytest.importorskip("collada", reason="COLLADA needs pycollada")
    rng = np.random.default_rng(5)
    for weighting in ("triangle", "area"):
        field = SafetyField.from_file(path, 1.0, weighting=weighting)
        assert field.n_triangles > 100
        verts, faces = field.vertices, field.faces
        c = field.m1
        _check_points(field, verts, faces, rng, 3, 0.15, c)
        _check_points(field, verts, faces, rng, 1, 10.0, c)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_matches_central_differences(seed):
    rng = np.random.default_rng(100 + seed)
    v, f = random_mesh(rng, 20, 30, offset=rng.normal(size=3), scale=0.5)
    for weighting in ("triangle", "area"):
        field = SafetyField.from_mesh(v, f, 3.0, weighting=weighting)
        for _ in range(5):
            r = rng.normal(size=3) * 2
            vel = rng.normal(size=3)
            h = 1e-5
            fd = np.array(
                [
                    (field.value(r + h * e, vel) - field.value(r - h * e, vel)) / (2 * h)
                    for e in np.eye(3)
                ]
            )
            g = field.gradient(r, vel)
            # central differences of a cubic: truncation h^2 * third derivative, ~1e-10
            assert np.abs(g - fd).max() <= 1e-6 * max(1.0, np.abs(g).max()), (r, vel, g, fd)


def test_static_field_is_isotropic_bowl_about_centroid():
    """docs/FIELD.md: CSF(r, 0) = gamma (|r - m1|^2 + tr Cov), grad = 2 gamma (r - m1).

    m1 and tr Cov come from the quadrature rule here, not from the field's moments.
    """
    rng = np.random.default_rng(7)
    v, f = random_mesh(rng, 30, 50, offset=(3.0, -1.0, 2.0), scale=0.4)
    for weighting in ("triangle", "area"):
        field = SafetyField.from_mesh(v, f, 2.5, weighting=weighting)
        m1 = mesh_average(v, f, weighting, lambda p: p)
        tr_cov = mesh_average(v, f, weighting, lambda p, m1=m1: ((p - m1) ** 2).sum(-1))
        for _ in range(5):
            r = rng.normal(size=3) * 3
            expected = 2.5 * (((r - m1) ** 2).sum() + tr_cov)
            assert rel_err(field.value(r), expected) <= RTOL, r
            assert rel_err(field.gradient(r), 2 * 2.5 * (r - m1)) <= 1e-9, r
        assert rel_err(field.m1, m1) <= 1e-12
        assert rel_err(np.trace(field.cov), tr_cov) <= 1e-12
