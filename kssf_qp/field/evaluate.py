"""On-line evaluation of the cumulative field in centred moment form (plain numpy).

With ``u = r - m1`` (position relative to the surface centroid, body frame [m]),
``C = cov = E[e e^T]``, ``k3 = E[|e|^2 e]``, ``e = r_s - m1``, ``d = r_s - r = e - u``,
the mean of eq. 1 over the surface (eqs. 6/8, docs/FIELD.md) is::

    E|d|^2       = tr C + |u|^2
    E[|d|^2 d]   = k3 - (tr C) u - 2 C u - |u|^2 u
    CSF(r, v)    = gamma E|d|^2 - v . E[|d|^2 d]
                 = gamma (tr C + |u|^2) - v.k3 + (tr C)(v.u) + 2 v.C u + |u|^2 (v.u)

and its partial derivative with respect to the position (Remark 2)::

    grad CSF     = 2 gamma u + (tr C) v + 2 C v + 2 (v.u) u + |u|^2 v

Units: ``r`` [m], ``v`` [m/s], ``gamma`` [m^2/s]; CSF is [m^4/s], grad [m^3/s].
Evaluating about ``m1`` keeps every term well conditioned far from the mesh (no
``|r|^2 - 2 r.m1 + |m1|^2`` cancellation). ``v = 0`` gives the static field of eq. 7,
``gamma (|r - m1|^2 + tr C)``.

Parameter rows (one per field), :data:`N_PARAMS` float64 entries in this order::

    m1 (3) | C_xx C_yy C_zz C_xy C_xz C_yz (6) | k3 (3) | tr C | gamma | bounding radius

This module is the reference implementation; :mod:`kssf_qp.field._numba_kernel`
compiles the same formulas and is tested against it.
"""

from __future__ import annotations

import numpy as np

#: Length of one parameter row (see the module docstring).
N_PARAMS = 15
M1, COV, K3, TRC, GAMMA, RADIUS = slice(0, 3), slice(3, 9), slice(9, 12), 12, 13, 14


def pack_params(m1, cov, k3, gamma: float, radius: float) -> np.ndarray:
    """Parameter row ``(N_PARAMS,)`` from centred moments, gamma and bounding radius."""
    p = np.empty(N_PARAMS)
    p[M1] = m1
    p[COV] = (cov[0, 0], cov[1, 1], cov[2, 2], cov[0, 1], cov[0, 2], cov[1, 2])
    p[K3] = k3
    p[TRC] = cov[0, 0] + cov[1, 1] + cov[2, 2]
    p[GAMMA] = gamma
    p[RADIUS] = radius
    return p


def csf_numpy(params: np.ndarray, r: np.ndarray, v: np.ndarray, gradient: bool = True):
    """CSF and optionally its gradient for ``K`` points, vectorised with numpy.

    ``params`` is ``(K, N_PARAMS)`` (row ``k`` is the field of point ``k``) or
    ``(1, N_PARAMS)`` (one field for all points); ``r``, ``v`` are ``(K, 3)`` float64
    (``v`` may be ``(1, 3)``). Returns ``(value (K,), grad (K, 3) or None)``. No input
    checks: callers validate; overflow gives inf/nan silently here and callers reject
    non-finite results.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        return _csf_numpy(params, r, v, gradient)


def _csf_numpy(params, r, v, gradient):
    u = r - params[:, M1]
    c = params[:, COV]
    k3 = params[:, K3]
    trc = params[:, TRC]
    gamma = params[:, GAMMA]
    ux, uy, uz = u[:, 0], u[:, 1], u[:, 2]
    vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
    cxx, cyy, czz, cxy, cxz, cyz = c[:, 0], c[:, 1], c[:, 2], c[:, 3], c[:, 4], c[:, 5]
    uu = ux * ux + uy * uy + uz * uz
    vu = vx * ux + vy * uy + vz * uz
    # C v (C symmetric), then v.C u = (C v).u
    cvx = cxx * vx + cxy * vy + cxz * vz
    cvy = cxy * vx + cyy * vy + cyz * vz
    cvz = cxz * vx + cyz * vy + czz * vz
    vcu = cvx * ux + cvy * uy + cvz * uz
    vk3 = vx * k3[:, 0] + vy * k3[:, 1] + vz * k3[:, 2]
    value = gamma * (trc + uu) - vk3 + trc * vu + 2.0 * vcu + uu * vu
    if not gradient:
        return value, None
    a = 2.0 * gamma + 2.0 * vu  # coefficient of u
    b = trc + uu  # coefficient of v
    grad = np.empty((u.shape[0], 3))
    grad[:, 0] = a * ux + b * vx + 2.0 * cvx
    grad[:, 1] = a * uy + b * vy + 2.0 * cvy
    grad[:, 2] = a * uz + b * vz + 2.0 * cvz
    return value, grad


def bound_ok_numpy(params: np.ndarray, r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cheap sufficient test of eq. 2 over the whole surface, ``(K,)`` bool.

    ``(|r - m1| + R) |v| <= gamma`` with ``R`` the bounding radius about ``m1``: every
    surface point is within ``|r - m1| + R`` of ``r``, so this implies eq. 2 for all of
    them (and hence ``CSF > 0`` wherever ``r`` is off the surface).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        u = r - params[:, M1]
        dist = np.sqrt((u * u).sum(1)) + params[:, RADIUS]
        speed = np.sqrt((v * v).sum(1))
        return dist * speed <= params[:, GAMMA]
