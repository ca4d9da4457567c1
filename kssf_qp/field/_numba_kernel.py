"""numba-compiled batch kernel: the formulas of :mod:`kssf_qp.field.evaluate`, one loop.

Importing this module imports numba; the kernel is compiled on its first call for the
argument types seen (read-only inputs, as handed out by other layers, are a distinct
type) and cached on disk (:mod:`kssf_qp._jit`), so later processes load it in milliseconds.
:func:`warm_up` (called by ``FieldBank``) keeps that first call out of the control loop.
It is optional: :class:`~kssf_qp.field.bank.FieldBank` falls back
to the numpy implementation when numba is missing or ``KSSF_QP_NO_NUMBA=1`` is set.

The kernel also validates its inputs (finite ``r``/``v``, index in range; a cheap
reduction pass before the main loop) and reports the first bad row, so the caller needs
no separate numpy checks.

:func:`csf_row` is the kernel's per-row formula as a scalar njit function, for other
compiled loops that evaluate the field row by row (exposed as ``FieldBank.row_function``).
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import njit
from kssf_qp.field.evaluate import GAMMA, N_PARAMS, RADIUS, TRC

#: Status codes returned by :func:`csf_kernel` and :func:`csf_points` in ``status[0]``
#: (row in ``status[1]``): a bad index, a non-finite input, a non-finite result.
OK, BAD_INDEX, NON_FINITE, NON_FINITE_RESULT = 0, 1, 2, 3


@njit
def check_rows(n_fields, index, r, v, status):
    """Validation pass: ``status = (code, first bad row)``; cheap reductions first."""
    status[0] = OK
    status[1] = -1
    K = index.shape[0]
    lo = 0
    hi = 0
    for k in range(K):
        lo = min(lo, index[k])
        hi = max(hi, index[k])
    if lo < 0 or hi >= n_fields:
        for k in range(K):
            if index[k] < 0 or index[k] >= n_fields:
                status[0] = BAD_INDEX
                status[1] = k
                return
    acc = 0.0  # 0 * x is nan for x = +-inf or nan, 0 otherwise
    for k in range(K):
        acc += 0.0 * (r[k, 0] + r[k, 1] + r[k, 2] + v[k, 0] + v[k, 1] + v[k, 2])
    if acc != 0.0:
        for k in range(K):
            if not (
                math.isfinite(r[k, 0])
                and math.isfinite(r[k, 1])
                and math.isfinite(r[k, 2])
                and math.isfinite(v[k, 0])
                and math.isfinite(v[k, 1])
                and math.isfinite(v[k, 2])
            ):
                status[0] = NON_FINITE
                status[1] = k
                return


@njit(error_model="numpy")
def csf_row(params, j, rx, ry, rz, vx, vy, vz):
    """CSF and dCSF/dr of the field in row ``j`` of the stacked ``params (F, N_PARAMS)``
    (:mod:`kssf_qp.field.evaluate`: eqs. 6/8 in centred moment form, Remark 2) at the
    body-frame point ``r = (rx, ry, rz)`` [m] with relative velocity ``v = (vx, vy, vz)``
    [m/s] (zero: the static field, eq. 7).

    Returns ``(value [m^4/s], gx, gy, gz [m^3/s])``; no checks (the caller validates
    ``j`` and finiteness). A scalar function callable from other njit code, so a caller
    that produces ``r``, ``v`` in its own loop can evaluate the field without building
    the ``(K, 3)`` arrays of :func:`csf_kernel` (``FieldBank.row_function`` hands it out
    together with ``FieldBank.params``). :func:`csf_kernel` is its batched loop.
    """
    ux = rx - params[j, 0]
    uy = ry - params[j, 1]
    uz = rz - params[j, 2]
    cxx = params[j, 3]
    cyy = params[j, 4]
    czz = params[j, 5]
    cxy = params[j, 6]
    cxz = params[j, 7]
    cyz = params[j, 8]
    trc = params[j, TRC]
    gamma = params[j, GAMMA]
    uu = ux * ux + uy * uy + uz * uz
    vu = vx * ux + vy * uy + vz * uz
    cvx = cxx * vx + cxy * vy + cxz * vz
    cvy = cxy * vx + cyy * vy + cyz * vz
    cvz = cxz * vx + cyz * vy + czz * vz
    vcu = cvx * ux + cvy * uy + cvz * uz
    vk3 = vx * params[j, 9] + vy * params[j, 10] + vz * params[j, 11]
    val = gamma * (trc + uu) - vk3 + trc * vu + 2.0 * vcu + uu * vu
    a = 2.0 * gamma + 2.0 * vu
    b = trc + uu
    return (val, a * ux + b * vx + 2.0 * cvx, a * uy + b * vy + 2.0 * cvy,
            a * uz + b * vz + 2.0 * cvz)


@njit(error_model="numpy")
def csf_kernel(params, index, r, v, want_grad, value, grad, disp, valid, bound_ok, status):
    """CSF, gradient and eq. 11 displacement, ``valid``, eq.-2 sufficient test, per row.

    Outputs ``value (K,)``, ``grad (K, 3)``, ``disp (K, 3)`` (the last two untouched when
    ``want_grad`` is false), ``valid (K,)``, ``bound_ok (K,)``; ``status (2,)`` =
    (code, first bad row) with codes ``OK``, ``BAD_INDEX``, ``NON_FINITE``; on an error
    code nothing is computed. The inputs are validated in a separate pass
    (:func:`check_rows`) so the main loop has no early exits.
    """
    check_rows(params.shape[0], index, r, v, status)
    if status[0] != OK:
        return
    for k in range(index.shape[0]):
        j = index[k]
        vx = v[k, 0]
        vy = v[k, 1]
        vz = v[k, 2]
        val, gx, gy, gz = csf_row(params, j, r[k, 0], r[k, 1], r[k, 2], vx, vy, vz)
        value[k] = val
        ok = (val > 0.0) and (val - val == 0.0)  # x - x == 0 <=> x finite
        if want_grad:
            grad[k, 0] = gx
            grad[k, 1] = gy
            grad[k, 2] = gz
            ok = ok and ((gx - gx) + (gy - gy) + (gz - gz) == 0.0)
            n2 = gx * gx + gy * gy + gz * gz
            s = 1.0 / (val * math.sqrt(n2)) if (ok and n2 > 0.0) else 0.0
            disp[k, 0] = gx * s
            disp[k, 1] = gy * s
            disp[k, 2] = gz * s
        valid[k] = ok
        ux = r[k, 0] - params[j, 0]
        uy = r[k, 1] - params[j, 1]
        uz = r[k, 2] - params[j, 2]
        dist = math.sqrt(ux * ux + uy * uy + uz * uz) + params[j, RADIUS]
        bound_ok[k] = dist * math.sqrt(vx * vx + vy * vy + vz * vz) <= params[j, GAMMA]


@njit(error_model="numpy")
def csf_points(params, r, v, want_grad, value, grad, status):
    """One field (row 0 of ``params (1, N_PARAMS)``) at ``N`` points: the batch path of
    :meth:`SafetyField.value` / ``.gradient`` / ``.value_and_gradient``.

    ``r (N, 3)``; ``v (N, 3)`` or ``(1, 3)`` (one velocity for every point). Writes
    ``value (N,)`` and, when ``want_grad``, ``grad (N, 3)``. ``status (2,)`` = (code, row):
    ``NON_FINITE`` for the first row whose ``r`` or ``v`` is not finite (checked before
    that row is evaluated), ``NON_FINITE_RESULT`` for the first row whose value or
    gradient overflowed; the loop stops at the first error.
    """
    status[0] = OK
    status[1] = -1
    vstep = 1 if v.shape[0] == r.shape[0] else 0
    for k in range(r.shape[0]):
        kv = k * vstep
        rx = r[k, 0]
        ry = r[k, 1]
        rz = r[k, 2]
        vx = v[kv, 0]
        vy = v[kv, 1]
        vz = v[kv, 2]
        s = 0.0 * (rx + ry + rz + vx + vy + vz)  # nan iff an input is inf or nan
        if s != 0.0:
            if not (math.isfinite(rx) and math.isfinite(ry) and math.isfinite(rz)
                    and math.isfinite(vx) and math.isfinite(vy) and math.isfinite(vz)):
                status[0] = NON_FINITE
                status[1] = k
                return
        val, gx, gy, gz = csf_row(params, 0, rx, ry, rz, vx, vy, vz)
        value[k] = val
        check = val - val  # 0 iff finite
        if want_grad:
            grad[k, 0] = gx
            grad[k, 1] = gy
            grad[k, 2] = gz
            check += (gx - gx) + (gy - gy) + (gz - gz)
        if check != 0.0:
            status[0] = NON_FINITE_RESULT
            status[1] = k
            return


def warm_up() -> None:
    """Compile (or load from cache) the kernel for writable and read-only inputs."""
    params = np.zeros((1, N_PARAMS))
    params[0, GAMMA] = 1.0
    for writeable in (True, False):
        one = np.zeros((1, 3))
        one.setflags(write=writeable)
        csf_kernel(
            params,
            np.zeros(1, np.int64),
            one,
            one,
            True,
            np.empty(1),
            np.empty((1, 3)),
            np.empty((1, 3)),
            np.empty(1, np.bool_),
            np.empty(1, np.bool_),
            np.empty(2, np.int64),
        )
