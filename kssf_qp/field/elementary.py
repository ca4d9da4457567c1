"""The elementary kinetostatic safety field of one source point, eq. 1.

``SF(r_s, r, v) = |r_s - r|^2 (gamma - (r_s - r).v)`` with ``r_s`` the source point,
``r`` the field point [m] and ``v`` its velocity relative to the source [m/s], all in
the source's body frame; gamma [m^2/s]. It is positive when eq. 2,
``gamma >= |r_s - r| |v|``, holds strictly and ``r != r_s``. This is the integrand of
eq. 5, used by the tests as the independent reference for the closed forms.
"""

from __future__ import annotations

import numpy as np


def elementary_field(r_s, r, v, gamma: float) -> np.ndarray:
    """Eq. 1, broadcasting over leading dimensions of ``r_s``, ``r``, ``v`` (``(..., 3)``)."""
    d = np.asarray(r_s, dtype=np.float64) - np.asarray(r, dtype=np.float64)
    dd = (d * d).sum(axis=-1)
    return dd * (gamma - (d * np.asarray(v, dtype=np.float64)).sum(axis=-1))


def elementary_gradient(r_s, r, v, gamma: float) -> np.ndarray:
    """``d SF / d r = -2 d (gamma - d.v) + |d|^2 v`` with ``d = r_s - r``, ``(..., 3)``."""
    d = np.asarray(r_s, dtype=np.float64) - np.asarray(r, dtype=np.float64)
    vv = np.asarray(v, dtype=np.float64)
    dd = (d * d).sum(axis=-1)[..., None]
    dv = (d * vv).sum(axis=-1)[..., None]
    return -2.0 * d * (gamma - dv) + dd * vv
