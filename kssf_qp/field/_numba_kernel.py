"""numba-compiled batch kernel: the formulas of :mod:`kssf_qp.field.evaluate`, one loop.

Importing this module imports numba; the kernel is compiled on its first call for the
argument types seen (read-only inputs, as handed out by other layers, are a distinct
type) and cached on disk (``cache=True``), so later processes load it in milliseconds.
:func:`warm_up` (called by ``FieldBank``) keeps that first call out of the control loop.
It is optional: :class:`~kssf_qp.field.bank.FieldBank` falls back
to the numpy implementation when numba is missing or ``KSSF_QP_NO_NUMBA=1`` is set.

The kernel also validates its inputs in the same pass (finite ``r``/``v``, index in
range) and reports the first bad row, so the caller needs no separate numpy checks.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Status codes returned by :func:`csf_kernel` in ``status[0]`` (row in ``status[1]``).
OK, BAD_INDEX, NON_FINITE = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def csf_kernel(params, index, r, v, want_grad, value, grad, disp, valid, bound_ok, status):
    """CSF, gradient and eq. 11 displacement, ``valid``, eq.-2 sufficient test, per row.

    Outputs ``value (K,)``, ``grad (K, 3)``, ``disp (K, 3)`` (the last two untouched when
    ``want_grad`` is false), ``valid (K,)``, ``bound_ok (K,)``; ``status (2,)`` =
    (code, first bad row) with codes ``OK``, ``BAD_INDEX``, ``NON_FINITE``.
    """
    n_fields = params.shape[0]
    status[0] = OK
    status[1] = -1
    for k in range(index.shape[0]):
        j = index[k]
        if j < 0 or j >= n_fields:
            status[0] = BAD_INDEX
            status[1] = k
            return
        x = r[k, 0]
        y = r[k, 1]
        z = r[k, 2]
        vx = v[k, 0]
        vy = v[k, 1]
        vz = v[k, 2]
        if not (
            math.isfinite(x)
            and math.isfinite(y)
            and math.isfinite(z)
            and math.isfinite(vx)
            and math.isfinite(vy)
            and math.isfinite(vz)
        ):
            status[0] = NON_FINITE
            status[1] = k
            return
        p = params[j]
        ux = x - p[0]
        uy = y - p[1]
        uz = z - p[2]
        cxx = p[3]
        cyy = p[4]
        czz = p[5]
        cxy = p[6]
        cxz = p[7]
        cyz = p[8]
        trc = p[12]
        gamma = p[13]
        uu = ux * ux + uy * uy + uz * uz
        vu = vx * ux + vy * uy + vz * uz
        cvx = cxx * vx + cxy * vy + cxz * vz
        cvy = cxy * vx + cyy * vy + cyz * vz
        cvz = cxz * vx + cyz * vy + czz * vz
        vcu = cvx * ux + cvy * uy + cvz * uz
        vk3 = vx * p[9] + vy * p[10] + vz * p[11]
        val = gamma * (trc + uu) - vk3 + trc * vu + 2.0 * vcu + uu * vu
        value[k] = val
        ok = math.isfinite(val) and val > 0.0
        if want_grad:
            a = 2.0 * gamma + 2.0 * vu
            b = trc + uu
            gx = a * ux + b * vx + 2.0 * cvx
            gy = a * uy + b * vy + 2.0 * cvy
            gz = a * uz + b * vz + 2.0 * cvz
            grad[k, 0] = gx
            grad[k, 1] = gy
            grad[k, 2] = gz
            ok = ok and math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz)
            norm = math.sqrt(gx * gx + gy * gy + gz * gz)
            if ok and norm > 0.0:
                s = 1.0 / (val * norm)
                disp[k, 0] = gx * s
                disp[k, 1] = gy * s
                disp[k, 2] = gz * s
            else:
                disp[k, 0] = 0.0
                disp[k, 1] = 0.0
                disp[k, 2] = 0.0
        valid[k] = ok
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        bound_ok[k] = (math.sqrt(uu) + p[14]) * speed <= gamma


def warm_up() -> None:
    """Compile (or load from cache) the kernel for writable and read-only inputs."""
    params = np.zeros((1, 15))
    params[0, 13] = 1.0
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
