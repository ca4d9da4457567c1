"""SafetyField API details: input forms, immutability, properties, with_gamma."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.field import SafetyField

from .helpers import random_mesh


def test_scalar_fast_path_equals_array_path():
    rng = np.random.default_rng(0)
    v, f = random_mesh(rng, 20, 30, offset=(0.3, 0.1, -0.2))
    field = SafetyField.from_mesh(v, f, 4.0)
    for _ in range(10):
        r, vel = rng.normal(size=3), rng.normal(size=3)
        batch_val = field.value(r[None, :], vel)[0]
        batch_grad = field.gradient(r[None, :], vel)[0]
        for rr, vv in ((r, vel), (r.tolist(), vel.tolist()), (tuple(r), tuple(vel))):
            assert field.value(rr, vv) == pytest.approx(batch_val, rel=1e-14)
            np.testing.assert_allclose(field.gradient(rr, vv), batch_grad, rtol=1e-14)
        # float32 arrays and numpy scalars go through the checked path
        assert field.value(r.astype(np.float32), vel) == pytest.approx(
            field.value(r.astype(np.float32).astype(float), vel), rel=1e-14
        )
        assert field.value(list(map(np.float64, r)), vel) == pytest.approx(batch_val, rel=1e-14)
    assert field.value([1, 2, 3], [0, 0, 0]) == pytest.approx(field.value([1.0, 2.0, 3.0]))
    assert isinstance(field.value([1, 2, 3]), float)


def test_field_is_immutable_and_does_not_alias_inputs():
    rng = np.random.default_rng(1)
    v, f = random_mesh(rng, 10, 12)
    field = SafetyField.from_mesh(v, f, 1.0)
    before = field.vertices.copy()
    v[:] = 0.0
    f[:] = 0
    np.testing.assert_array_equal(field.vertices, before)
    for name in ("m1", "cov", "k3", "M2", "m3", "vertices", "faces", "params"):
        with pytest.raises(ValueError):
            getattr(field, name)[0] = 1.0


def test_properties_and_with_gamma():
    field = SafetyField.box([0.2, 0.4, 0.6], 2.0, weighting="area")
    assert field.n_triangles == 12 and field.n_dropped == 0
    assert field.area == pytest.approx(2 * (0.08 + 0.12 + 0.24))
    assert field.bounding_radius == pytest.approx(0.5 * np.sqrt(0.04 + 0.16 + 0.36))
    g = field.with_gamma(5.0)
    assert g.gamma == 5.0 and field.gamma == 2.0
    np.testing.assert_array_equal(g.m1, field.m1)
    # CSF is affine in gamma: d CSF / d gamma = E|d|^2 = |r - m1|^2 + tr Cov
    r, v = np.array([1.0, 0.2, 0.3]), np.array([0.1, 0.2, -0.3])
    slope = (g.value(r, v) - field.value(r, v)) / 3.0
    assert slope == pytest.approx(((r - field.m1) ** 2).sum() + np.trace(field.cov), rel=1e-12)
    assert "n_triangles=12" in repr(field)
