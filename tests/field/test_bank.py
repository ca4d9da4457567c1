"""FieldBank: numba vs numpy, vs SafetyField, flags, displacement, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp._jit import enabled as numba_enabled
from kssf_qp.errors import FieldInputError
from kssf_qp.field import FieldBank, SafetyField

from .helpers import random_mesh

BACKENDS = ["numpy", *(["numba"] if numba_enabled() else [])]


def _fields(rng):
    out = [SafetyField.box([0.3, 0.4, 0.5], 0.8), SafetyField.box([1, 1, 1], 3.0, "area")]
    v, f = random_mesh(rng, 20, 30, offset=(1, 0, 0), scale=0.2)
    out.append(SafetyField.from_mesh(v, f, 0.4))
    return out


def _pairs(rng, k, n_fields):
    idx = rng.integers(0, n_fields, k)
    r = rng.normal(size=(k, 3)) * 1.5
    v = rng.normal(size=(k, 3))
    return idx, r, v


@pytest.mark.skipif(not numba_enabled(), reason="numba not available")
@pytest.mark.parametrize("seed", range(3))
def test_numba_and_numpy_agree(seed):
    rng = np.random.default_rng(seed)
    fields = _fields(rng)
    idx, r, v = _pairs(rng, 500, len(fields))
    a = FieldBank(fields, backend="numba").evaluate(idx, r, v)
    b = FieldBank(fields, backend="numpy").evaluate(idx, r, v)
    assert a.valid.any() and not a.valid.all()  # both kinds of rows are exercised
    np.testing.assert_allclose(a.value, b.value, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(a.gradient, b.gradient, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_array_equal(a.bound_ok, b.bound_ok)
    c = FieldBank(fields, backend="numba").evaluate(idx, r, v, gradient=False)
    assert c.gradient is None and c.displacement is None
    np.testing.assert_array_equal(c.value, a.value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bank_matches_safety_field(backend):
    rng = np.random.default_rng(10)
    fields = _fields(rng)
    bank = FieldBank(fields, backend=backend)
    idx, r, v = _pairs(rng, 60, len(fields))
    v[::4] = 0.0  # static rows
    ev = bank.evaluate(idx, r, v)
    for k in range(len(idx)):
        f = fields[idx[k]]
        assert ev.value[k] == pytest.approx(f.value(r[k], v[k]), rel=1e-13, abs=1e-14), k
        np.testing.assert_allclose(ev.gradient[k], f.gradient(r[k], v[k]), rtol=1e-13, atol=1e-14)
        assert ev.valid[k] == (f.value(r[k], v[k]) > 0)
        if ev.valid[k] and np.linalg.norm(ev.gradient[k]) > 0:
            np.testing.assert_allclose(
                ev.displacement[k], f.evasive_displacement(r[k], v[k]), rtol=1e-12
            )
        else:
            np.testing.assert_array_equal(ev.displacement[k], 0.0)
    st = bank.evaluate(idx, r, None)
    np.testing.assert_allclose(st.value, [fields[j].value(r[k]) for k, j in enumerate(idx)])


@pytest.mark.parametrize("backend", BACKENDS)
def test_bound_ok_is_sufficient_for_eq2(backend):
    """bound_ok rows satisfy the exact eq. 2 bound, hence have CSF > 0."""
    rng = np.random.default_rng(20)
    fields = _fields(rng)
    bank = FieldBank(fields, backend=backend)
    idx, r, v = _pairs(rng, 400, len(fields))
    r *= 2
    ev = bank.evaluate(idx, r, v)
    assert ev.bound_ok.any() and not ev.bound_ok.all()
    for k in np.flatnonzero(ev.bound_ok):
        f = fields[idx[k]]
        assert f.gamma_lower_bound(r[k], v[k]) <= f.gamma, (k, r[k], v[k])
        assert ev.valid[k]


@pytest.mark.parametrize("backend", BACKENDS)
def test_read_only_inputs_are_accepted(backend):
    rng = np.random.default_rng(30)
    fields = _fields(rng)
    idx, r, v = _pairs(rng, 10, len(fields))
    for a in (idx, r, v):
        a.setflags(write=False)
    ev = FieldBank(fields, backend=backend).evaluate(idx, r, v)
    assert ev.value[0] == pytest.approx(fields[idx[0]].value(r[0], v[0]), rel=1e-13)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_inputs_raise(backend):
    rng = np.random.default_rng(40)
    fields = _fields(rng)
    bank = FieldBank(fields, backend=backend)
    idx, r, v = _pairs(rng, 5, len(fields))
    with pytest.raises(FieldInputError, match="out of range"):
        bank.evaluate(np.array([0, 1, 3, 0, 0]), r, v)
    with pytest.raises(FieldInputError, match="out of range"):
        bank.evaluate(np.array([0, -1, 0, 0, 0]), r, v)
    bad = r.copy()
    bad[2, 1] = np.nan
    with pytest.raises(FieldInputError, match="row 2"):
        bank.evaluate(idx, bad, v)
    badv = v.copy()
    badv[4, 0] = np.inf
    with pytest.raises(FieldInputError, match="row 4"):
        bank.evaluate(idx, r, badv)
    with pytest.raises(FieldInputError, match="shape"):
        bank.evaluate(idx, r[:4], v)
    with pytest.raises(FieldInputError, match="shape"):
        bank.evaluate(idx, r, v[:, :2])
    with pytest.raises(FieldInputError, match="integer"):
        bank.evaluate(idx.astype(float), r, v)
    with pytest.raises(FieldInputError, match="numbers"):
        bank.evaluate(idx, [["a", "b", "c"]] * 5, v)
    ev = bank.evaluate(np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 3)))
    assert ev.value.shape == (0,)


def test_bank_construction_errors():
    with pytest.raises(FieldInputError, match="at least one"):
        FieldBank([])
    with pytest.raises(FieldInputError, match="SafetyField"):
        FieldBank([object()])
    with pytest.raises(FieldInputError, match="backend"):
        FieldBank([SafetyField.box([1, 1, 1], 1.0)], backend="cuda")


def test_numba_can_be_disabled(monkeypatch):
    monkeypatch.setenv("KSSF_QP_NO_NUMBA", "1")
    bank = FieldBank([SafetyField.box([1, 1, 1], 1.0)])
    assert bank.backend == "numpy"
    with pytest.raises(FieldInputError, match="not available"):
        FieldBank([SafetyField.box([1, 1, 1], 1.0)], backend="numba")


@pytest.mark.skipif(not numba_enabled(), reason="numba not available")
def test_row_function_matches_evaluate_and_reference():
    """``bank.row_function`` (the njit per-row formula) over ``bank.params``: the same
    numbers as ``evaluate`` (bit for bit) and the numpy reference (round-off)."""
    rng = np.random.default_rng(30)
    fields = _fields(rng)
    bank = FieldBank(fields, backend="numba")
    ref = FieldBank(fields, backend="numpy")
    assert ref.row_function is None
    idx, r, v = _pairs(rng, 200, len(fields))
    v[::5] = 0.0  # static rows
    ev = bank.evaluate(idx, r, v)
    ev_ref = ref.evaluate(idx, r, v)
    rows = np.array([bank.row_function(bank.params, int(j), *r[k], *v[k])
                     for k, j in enumerate(idx)])
    np.testing.assert_array_equal(rows[:, 0], ev.value)
    np.testing.assert_array_equal(rows[:, 1:], ev.gradient)
    np.testing.assert_allclose(rows[:, 0], ev_ref.value, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(rows[:, 1:], ev_ref.gradient, rtol=1e-13, atol=1e-13)
