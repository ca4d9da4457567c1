"""FieldBank: one call per control tick for all (point, source) pairs.

The bank stacks the parameter rows (centred moments, gamma, bounding radius; see
:mod:`kssf_qp.field.evaluate`) of several :class:`~kssf_qp.field.SafetyField` objects.
``evaluate(index (K,), r (K, 3), v (K, 3))`` evaluates pair ``k`` with field
``index[k]`` at body-frame position ``r[k]`` [m] and relative velocity ``v[k]`` [m/s]
(rows of zeros, or ``v=None``, give the static field of eq. 7).

Backends: ``"numba"`` (a compiled loop, :mod:`kssf_qp.field._numba_kernel`, cached on
disk, which also validates inputs in the same pass), ``"numpy"`` (the reference
implementation) or ``"auto"`` (see :mod:`kssf_qp.field.backend`). Both give the same
numbers (tested to round-off).

For a caller's own compiled loop, the numba backend also exposes the stacked rows
(``bank.params``, read-only ``(F, N_PARAMS)``) and the njit function evaluating one row,
``bank.row_function(params, j, rx, ry, rz, vx, vy, vz) -> (value, gx, gy, gz)`` (no input
checks; ``None`` on the numpy backend).

The result, :class:`FieldEvaluation`, tells the caller which rows are usable:

* ``valid[k]``: CSF is finite and ``> 0`` (and the gradient finite, when computed). A
  row with ``valid`` false has gamma below eq. 2's bound at that point: its repulsion
  would have the wrong sign, and ``FieldEvaluation.displacement`` is zero there.
* ``bound_ok[k]``: the cheap sufficient test ``(|r - m1| + R) |v| <= gamma`` of eq. 2
  over the whole surface (``R`` = bounding radius). ``bound_ok`` implies ``valid`` away
  from the surface; ``valid`` without ``bound_ok`` means the field is positive here but
  gamma leaves no guaranteed margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kssf_qp.errors import FieldInputError
from kssf_qp.field.backend import resolve_backend
from kssf_qp.field.evaluate import N_PARAMS, bound_ok_numpy, csf_numpy

_EMPTY_GRAD = np.empty((0, 3))


@dataclass(frozen=True, slots=True)
class FieldEvaluation:
    """Batched field values for ``K`` (point, source) pairs, body frames.

    ``value (K,)`` CSF [m^4/s] (true signed value); ``gradient (K, 3)`` dCSF/dr
    [m^3/s]; ``displacement (K, 3)`` eq. 11 before ``R_lw``, ``grad / (CSF |grad|)``
    [s/m^4], zero on rows that are not ``valid`` or whose gradient is zero;
    ``valid (K,)`` bool (finite and CSF > 0); ``bound_ok (K,)`` bool (eq. 2 guaranteed
    over the surface). ``gradient`` and ``displacement`` are ``None`` when the
    evaluation was called with ``gradient=False``.
    """

    value: np.ndarray
    gradient: np.ndarray | None
    displacement: np.ndarray | None
    valid: np.ndarray
    bound_ok: np.ndarray


def displacement_numpy(value: np.ndarray, grad: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Eq. 11 rows ``grad / (CSF |grad|)``, zero where not ``valid`` or ``|grad| = 0``."""
    norm = np.sqrt((grad * grad).sum(axis=1))
    ok = valid & (norm > 0.0)
    out = np.zeros_like(grad)
    out[ok] = grad[ok] / (value[ok] * norm[ok])[:, None]
    return out


def _float_rows(name: str, x, K: int) -> np.ndarray:
    """``x`` as a C-contiguous float64 ``(K, 3)`` array (no copy if it already is one)."""
    try:
        a = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FieldInputError(f"{name} must be a (K, 3) array of numbers: {exc}") from None
    if a.shape != (K, 3):
        raise FieldInputError(f"{name} must have shape (K, 3) = ({K}, 3), got {a.shape}")
    return a


class FieldBank:
    """Stacked fields for batched evaluation (see the module docstring).

    ``fields``: a non-empty sequence of :class:`~kssf_qp.field.SafetyField`; field ``j``
    is addressed by ``index == j``. ``backend``: ``"auto"``, ``"numba"`` or ``"numpy"``.
    """

    def __init__(self, fields, backend: str = "auto"):
        fields = list(fields)
        if not fields:
            raise FieldInputError("FieldBank needs at least one SafetyField, got none")
        for i, f in enumerate(fields):
            p = getattr(f, "params", None)
            if not isinstance(p, np.ndarray) or p.shape != (N_PARAMS,):
                raise FieldInputError(
                    f"FieldBank fields[{i}] must be a SafetyField, got {type(f).__name__}"
                )
        backend = resolve_backend(backend)
        if backend == "numba":
            from kssf_qp.field import _numba_kernel

            _numba_kernel.warm_up()
            self._kernel = _numba_kernel.csf_kernel
            #: ``csf_row(params, j, rx, ry, rz, vx, vy, vz) -> (value, gx, gy, gz)``, the
            #: njit per-row formula (:func:`kssf_qp.field._numba_kernel.csf_row`) over
            #: :attr:`params`, for callers' own compiled loops; ``None`` on the numpy backend.
            self.row_function = _numba_kernel.csf_row
        else:
            self._kernel = None
            self.row_function = None
        self.backend: str = backend
        self.fields = tuple(fields)
        self._params = np.ascontiguousarray(np.stack([f.params for f in fields]))
        view = self._params.view()
        view.setflags(write=False)
        #: Stacked parameter rows ``(F, N_PARAMS)`` (read-only view).
        self.params = view

    def __len__(self) -> int:
        return len(self.fields)

    def evaluate(self, index, r, v=None, gradient: bool = True) -> FieldEvaluation:
        """CSF (and dCSF/dr) of field ``index[k]`` at ``r[k]`` with velocity ``v[k]``.

        ``index (K,)`` int in ``[0, len(bank))``; ``r (K, 3)`` [m]; ``v (K, 3)`` [m/s] or
        ``None`` (static). Raises :class:`FieldInputError` for bad shapes, an index out of
        range or non-finite ``r``/``v`` (naming the first bad row).
        """
        idx = np.asarray(index)
        if idx.ndim != 1 or (idx.dtype.kind not in "iu" and idx.size):
            raise FieldInputError(
                f"index must be a (K,) integer array, got shape {idx.shape} dtype {idx.dtype}"
            )
        K = idx.shape[0]
        rr = _float_rows("r", r, K)
        vv = np.zeros((K, 3)) if v is None else _float_rows("v", v, K)
        if self._kernel is not None:
            return self._evaluate_numba(idx, rr, vv, gradient)
        return self._evaluate_numpy(idx, rr, vv, gradient)

    def _evaluate_numba(self, idx, rr, vv, gradient: bool) -> FieldEvaluation:
        K = idx.shape[0]
        idx64 = np.ascontiguousarray(idx, dtype=np.int64)
        value = np.empty(K)
        grad = np.empty((K, 3)) if gradient else _EMPTY_GRAD
        disp = np.empty((K, 3)) if gradient else _EMPTY_GRAD
        valid = np.empty(K, dtype=np.bool_)
        bound_ok = np.empty(K, dtype=np.bool_)
        status = np.empty(2, dtype=np.int64)
        self._kernel(
            self._params, idx64, rr, vv, gradient, value, grad, disp, valid, bound_ok, status
        )
        if status[0] != 0:
            self._raise_bad_row(int(status[0]), int(status[1]), idx, rr, vv)
        if not gradient:
            return FieldEvaluation(value, None, None, valid, bound_ok)
        return FieldEvaluation(value, grad, disp, valid, bound_ok)

    def _evaluate_numpy(self, idx, rr, vv, gradient: bool) -> FieldEvaluation:
        K = idx.shape[0]
        if K and (idx.min() < 0 or idx.max() >= len(self.fields)):
            k = int(np.flatnonzero((idx < 0) | (idx >= len(self.fields)))[0])
            self._raise_bad_row(1, k, idx, rr, vv)
        finite = np.isfinite(rr).all(axis=1) & np.isfinite(vv).all(axis=1)
        if not finite.all():
            self._raise_bad_row(2, int(np.flatnonzero(~finite)[0]), idx, rr, vv)
        p = self.params[idx]
        value, grad = csf_numpy(p, rr, vv, gradient)
        valid = np.isfinite(value) & (value > 0.0)
        disp = None
        if grad is not None:
            valid &= np.isfinite(grad).all(axis=1)
            disp = displacement_numpy(value, grad, valid)
        return FieldEvaluation(value, grad, disp, valid, bound_ok_numpy(p, rr, vv))

    def _raise_bad_row(self, code: int, k: int, idx, rr, vv):
        if code == 1:
            raise FieldInputError(
                f"index[{k}] = {int(idx[k])} is out of range: the bank has {len(self.fields)} "
                f"fields (allowed 0..{len(self.fields) - 1})"
            )
        raise FieldInputError(
            f"r and v must be finite; row {k} has r = {rr[k].tolist()}, v = {vv[k].tolist()}"
        )
