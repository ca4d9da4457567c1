"""The relative speed above which the field's gradient points toward the source.

Eq. 11 moves a point along ``grad CSF``; the paper reads this as "a repulsive motion".
In the centred moment form (:mod:`kssf_qp.field.evaluate`, ``u = r - m1``, ``C`` the
surface covariance)::

    grad CSF(r, v) = 2 gamma u + 2 (v.u) u + (tr C + |u|^2) v + 2 C v

With ``v = s w`` (``s >= 0`` the relative speed, ``w`` a unit direction; ``v`` is the
velocity of the point relative to the source, body frame) the component of the gradient
along ``u_hat = u / |u|``, away from the source's centroid, is linear in ``s``::

    u_hat . grad = 2 gamma |u| + s beta,   beta = (3 |u|^2 + tr C) (w . u_hat) + 2 u_hat^T C w

so it turns negative -- the gradient, and eq. 11's displacement, point *toward* the
source -- exactly when ``beta < 0`` and ``s > 2 gamma |u| / (-beta)``. On the approach
line (``w = -u_hat``) the threshold is ``2 gamma |u| / (3 |u|^2 + tr C + 2 C_uu)`` with
``C_uu = u_hat^T C u_hat``. This has nothing to do with eq. 2: the field can be
positive (eq. 2 satisfied) and still have its gradient reversed; far from the source
the threshold falls like ``2 gamma / (3 |u|)``. The derivation is in
``docs/REPRODUCTION.md``.
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp.errors import FieldInputError
from kssf_qp.field.safety_field import _as_array


def gradient_reversal_speed(field, r, direction=None):
    """Relative speed [m/s] above which ``grad CSF`` points toward the source's centroid.

    ``field``: a :class:`~kssf_qp.field.SafetyField`; ``r`` (3,) or (N, 3): the point in
    the source's body frame [m] (as for ``field.gradient``, e.g. from
    :func:`~kssf_qp.field.to_local`); ``direction`` (3,) or (N, 3): the direction of the
    point's velocity relative to the source, body frame, any non-zero length (normalised
    here); ``None`` is the approach line, ``-(r - m1)``. Returns ``2 gamma |u| / (-beta)``
    (module docstring) as a float for one row, else ``(N,)``; ``inf`` where no speed
    reverses the radial component (``beta >= 0``, e.g. moving away). Raises
    :class:`~kssf_qp.errors.FieldInputError` for ``r`` at the centroid (no radial
    direction), a zero direction or mismatched shapes.
    """
    R = np.atleast_2d(_as_array("r", r))
    single = np.ndim(r) == 1
    u = R - np.asarray(field.m1)
    n_u = np.sqrt((u * u).sum(axis=1))
    if not (n_u > 0.0).all():
        k = int(np.flatnonzero(~(n_u > 0.0))[0])
        raise FieldInputError(f"r row {k} is the source's centroid m1: no radial direction")
    uh = u / n_u[:, None]
    if direction is None:
        w = -uh
    else:
        W = np.atleast_2d(_as_array("direction", direction))
        if W.shape[0] != R.shape[0] and W.shape[0] != 1:
            raise FieldInputError(
                f"direction must have shape (3,) or the shape of r {R.shape}, got {W.shape}"
            )
        if np.ndim(direction) == 2 and single:
            raise FieldInputError(f"direction must have shape (3,) for r (3,), got {W.shape}")
        n_w = np.sqrt((W * W).sum(axis=1))
        if not (n_w > 0.0).all():
            raise FieldInputError("direction must be a non-zero vector")
        w = np.broadcast_to(W / n_w[:, None], R.shape)
    C = np.asarray(field.cov)
    tr_c = float(np.trace(C))
    beta = (3.0 * n_u * n_u + tr_c) * (w * uh).sum(axis=1) + 2.0 * ((uh @ C) * w).sum(axis=1)
    s = np.full(R.shape[0], math.inf)
    rev = beta < 0.0
    s[rev] = 2.0 * field.gamma * n_u[rev] / -beta[rev]
    return float(s[0]) if single else s
