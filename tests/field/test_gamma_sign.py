"""Eq. 2 and what happens below it: signed values, flagged rows, refused displacements."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.errors import FieldInputError
from kssf_qp.field import SafetyField

from .helpers import random_mesh
from .quadrature import quadrature_points


def test_gamma_lower_bound_matches_dense_surface_sampling():
    """max over the surface of |r_s - r| |v| is at a vertex; dense samples never exceed it."""
    rng = np.random.default_rng(0)
    v, f = random_mesh(rng, 15, 20)
    field = SafetyField.from_mesh(v, f, 1.0)
    w = rng.dirichlet(np.ones(3), size=400)
    samples = np.einsum("sj,fjk->fsk", w, v[f]).reshape(-1, 3)
    for _ in range(10):
        r, vel = rng.normal(size=3) * 2, rng.normal(size=3)
        bound = field.gamma_lower_bound(r, vel)
        dense = np.sqrt(((samples - r) ** 2).sum(1)).max() * np.linalg.norm(vel)
        brute = np.sqrt(((v[np.unique(f)] - r) ** 2).sum(1)).max() * np.linalg.norm(vel)
        assert dense <= bound * (1 + 1e-12)
        assert bound == pytest.approx(brute, rel=1e-14)
    R, V = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    batch = field.gamma_lower_bound(R, V)
    assert batch == pytest.approx([field.gamma_lower_bound(R[k], V[k]) for k in range(7)])
    assert field.gamma_lower_bound(R, None).tolist() == [0.0] * 7


def test_above_bound_field_is_positive_everywhere_sampled():
    rng = np.random.default_rng(1)
    v, f = random_mesh(rng, 20, 30)
    field = SafetyField.from_mesh(v, f, 1.0)
    for _ in range(50):
        r, vel = rng.normal(size=3) * 2, rng.normal(size=3) * 2
        g = field.gamma_lower_bound(r, vel) * 1.0001 + 1e-9
        assert field.with_gamma(g).value(r, vel) > 0


def test_below_bound_value_is_signed_and_displacement_refused():
    """Moving fast towards a box: CSF < 0 is returned as is, eq. 11 is refused."""
    field = SafetyField.box([0.2, 0.2, 0.2], 0.1)
    r = np.array([0.5, 0.0, 0.0])
    v = np.array([-5.0, 0.0, 0.0])  # towards the box
    assert field.gamma_lower_bound(r, v) > field.gamma
    val = field.value(r, v)
    assert val < 0
    # independent check of the sign: elementary field averaged over samples
    pts, _ = quadrature_points(field.vertices, field.faces)
    d = pts.reshape(-1, 3) - r
    assert (((d**2).sum(1)) * (0.1 - d @ v)).mean() < 0
    with pytest.raises(FieldInputError, match=r"eq\. 2's bound"):
        field.evasive_displacement(r, v)
    with pytest.raises(FieldInputError, match="row 1"):
        field.evasive_displacement(np.array([[2.0, 0, 0], r]), np.array([[0.0, 0, 0], v]))
    # with gamma above the bound the displacement points away from the box (+x)
    ok = field.with_gamma(2 * field.gamma_lower_bound(r, v))
    assert ok.evasive_displacement(r, v)[0] > 0


def test_zero_gradient_displacement_refused():
    field = SafetyField.box([0.2, 0.3, 0.4], 1.0)
    with pytest.raises(FieldInputError, match="gradient is zero"):
        field.evasive_displacement(field.m1)


def test_evasive_displacement_is_eq11():
    rng = np.random.default_rng(2)
    v, f = random_mesh(rng, 20, 30)
    field = SafetyField.from_mesh(v, f, 50.0)
    R, V = rng.normal(size=(5, 3)) * 3, rng.normal(size=(5, 3))
    d = field.evasive_displacement(R, V)
    g, c = field.gradient(R, V), field.value(R, V)
    np.testing.assert_allclose(d, g / (c * np.linalg.norm(g, axis=1))[:, None], rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1 / c, rtol=1e-13)
    for k in range(5):
        np.testing.assert_allclose(field.evasive_displacement(R[k], V[k]), d[k], rtol=1e-13)


def test_gradient_turns_toward_the_source_above_the_docs_threshold_speed():
    """docs/FIELD.md: approaching the centroid at speed s, the gradient's component along
    u = r - m1 is 2 gamma |u| - s (3 |u|^2 + tr C + 2 C_uu): negative above
    s* = 2 gamma |u| / (3 |u|^2 + tr C + 2 C_uu) while eq. 2 holds and CSF > 0 (the worked
    example: 0.3 m cube, gamma 2.75, |u| = 0.8 m, 2.5 m/s)."""
    gamma = 2.75
    field = SafetyField.box(np.array([0.3, 0.3, 0.3]), gamma)
    u = np.array([0.8, 0.0, 0.0])
    r = field.m1 + u
    C = field.cov
    K = 3 * 0.64 + np.trace(C) + 2 * C[0, 0]
    s_star = 2 * gamma * 0.8 / K
    assert s_star == pytest.approx(2.2194, abs=1e-4)
    for s in (0.98 * s_star, 1.02 * s_star, 2.5):
        v = np.array([-s, 0.0, 0.0])
        g_u = field.gradient(r, v)[0]
        assert g_u == pytest.approx(2 * gamma * 0.8 - s * K, rel=1e-12, abs=1e-12)
        assert (g_u < 0) == (s > s_star)
        assert field.gamma_lower_bound(r, v) < gamma and field.value(r, v) > 0
    v = np.array([-2.5, 0.0, 0.0])
    assert field.value(r, v) == pytest.approx(0.458125, abs=1e-12)
    assert field.gradient(r, v)[0] == pytest.approx(-0.55625, abs=1e-12)
    assert field.gamma_lower_bound(r, v) == pytest.approx(2.4335, abs=1e-4)
