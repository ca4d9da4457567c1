"""SafetyField on (N, 3) batches: the compiled loop equals the numpy reference, for every
velocity form, in value, gradient and value_and_gradient; bad rows are named."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp._jit import enabled as numba_enabled
from kssf_qp.errors import FieldInputError
from kssf_qp.field import SafetyField, safety_field
from kssf_qp.field.evaluate import csf_numpy

from .helpers import random_mesh

pytestmark = pytest.mark.skipif(not numba_enabled(), reason="numba is disabled")


@pytest.fixture(scope="module")
def field():
    rng = np.random.default_rng(3)
    v, f = random_mesh(rng, 25, 40, offset=(0.2, -0.1, 0.3))
    return SafetyField.from_mesh(v, f, 3.0)


def _reference(field, r, v):
    vv = np.zeros((1, 3)) if v is None else np.atleast_2d(np.asarray(v, dtype=float))
    return csf_numpy(field.params[None, :], np.asarray(r, dtype=float), vv, True)


def test_batches_use_the_compiled_loop(field):
    field.value(np.zeros((2, 3)))
    assert safety_field._points_kernel() is not None
    assert safety_field._points_kernel().__module__ == "kssf_qp.field._numba_kernel"


@pytest.mark.parametrize("vel", ["none", "one", "rows"])
@pytest.mark.parametrize("readonly", [False, True])
def test_batch_equals_numpy_reference(field, vel, readonly):
    rng = np.random.default_rng(4)
    r = rng.normal(size=(257, 3)) * 0.7
    v = {"none": None, "one": rng.normal(size=3), "rows": rng.normal(size=(257, 3))}[vel]
    if readonly:
        r.setflags(write=False)
    ref_val, ref_grad = _reference(field, r, v)
    val = field.value(r, v)
    grad = field.gradient(r, v)
    both = field.value_and_gradient(r, v)
    assert val.shape == (257,) and grad.shape == (257, 3)
    scale = np.abs(ref_val).max()
    np.testing.assert_allclose(val, ref_val, rtol=1e-13, atol=1e-15 * scale)
    np.testing.assert_allclose(grad, ref_grad, rtol=1e-13, atol=1e-15 * np.abs(ref_grad).max())
    np.testing.assert_array_equal(both[0], val)
    np.testing.assert_array_equal(both[1], grad)
    # the scalar path agrees row by row
    for k in (0, 100, 256):
        vk = None if v is None else (v if v.ndim == 1 else v[k])
        s_val, s_grad = field.value_and_gradient(r[k], vk)
        assert isinstance(s_val, float)
        assert s_val == pytest.approx(val[k], rel=1e-13)
        np.testing.assert_allclose(s_grad, grad[k], rtol=1e-12, atol=1e-14)


def test_value_and_gradient_matches_finite_differences(field):
    r, v = np.array([0.9, -0.4, 0.5]), np.array([0.3, 0.1, -0.2])
    _, g = field.value_and_gradient(r, v)
    h = 1e-6
    fd = [(field.value(r + h * e, v) - field.value(r - h * e, v)) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(g, fd, rtol=1e-7)


def test_empty_batch(field):
    assert field.value(np.zeros((0, 3))).shape == (0,)
    val, grad = field.value_and_gradient(np.zeros((0, 3)))
    assert val.shape == (0,) and grad.shape == (0, 3)


@pytest.mark.parametrize(
    "r, v, match",
    [
        ("nan_r", None, r"r must be finite; row 3 is"),
        ("ok", "inf_v", r"v must be finite; row 5 is"),
        ("huge", "huge", r"field is not finite at row 2"),
    ],
)
def test_bad_rows_are_named(field, r, v, match):
    R = np.ones((6, 3))
    V = np.ones((6, 3))
    if r == "nan_r":
        R[3, 1] = np.nan
    if v == "inf_v":
        V[5, 2] = np.inf
    if r == "huge":
        R[2] = 1e200
        V[2] = 1e200
    for call in (field.value, field.gradient, field.value_and_gradient):
        with pytest.raises(FieldInputError, match=match):
            call(R, None if v is None else V)


def test_numpy_path_gives_the_same_numbers_and_messages(field, monkeypatch):
    rng = np.random.default_rng(5)
    r, v = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    compiled = field.value_and_gradient(r, v)
    monkeypatch.setattr(safety_field, "_POINTS_KERNEL", False)
    assert safety_field._points_kernel() is None
    reference = field.value_and_gradient(r, v)
    np.testing.assert_allclose(compiled[0], reference[0], rtol=1e-13)
    np.testing.assert_allclose(compiled[1], reference[1], rtol=1e-13)
    r[7, 0] = np.nan
    with pytest.raises(FieldInputError, match=r"r must be finite; row 7 is"):
        field.value(r, v)
