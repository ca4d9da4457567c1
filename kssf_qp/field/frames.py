"""World -> body-frame transformation of a point's position and velocity (eqs. 3-4).

The field is defined in the body frame ``l`` of the danger source, where the source is
at rest. A point with world position ``r_w`` [m] and velocity ``v_w`` [m/s], and a source
whose frame has pose ``T_wl`` (4x4, maps l to w; ``R = R_wl``, ``p = p_wl``), origin
velocity ``v_o_w`` [m/s] and angular velocity ``omega_w`` [rad/s], both world, give::

    r = R^T (r_w - p)                                   (eq. 3)
    v = R^T (v_w - v_o_w - omega_w x (r_w - p))         (eq. 4)

``v`` is the point's velocity relative to the source as seen by an observer fixed to the
source (``d r / dt`` of the body-frame coordinates).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from kssf_qp.errors import FieldInputError

#: Tolerance on ``|R^T R - I|`` and on the last row of ``T_wl``.
ROTATION_TOL = 1e-6


class LocalPoint(NamedTuple):
    """Body-frame position ``r`` [m] and velocity ``v`` [m/s], ``(3,)`` or ``(N, 3)``."""

    r: np.ndarray
    v: np.ndarray


def _vec(name: str, x, allow_batch: bool) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FieldInputError(f"{name} must be an array of numbers: {exc}") from None
    ok = a.shape == (3,) or (allow_batch and a.ndim == 2 and a.shape[1] == 3)
    if not ok:
        allowed = "(3,) or (N, 3)" if allow_batch else "(3,)"
        raise FieldInputError(f"{name} must have shape {allowed}, got {a.shape}")
    if not np.isfinite(a).all():
        raise FieldInputError(f"{name} must be finite, got {a.tolist()}")
    return a


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def check_pose(T_wl) -> np.ndarray:
    """Return ``T_wl`` as a (4, 4) float array, or raise :class:`FieldInputError`.

    Requires finite entries, an orthonormal right-handed rotation block and last row
    ``[0, 0, 0, 1]`` (to :data:`ROTATION_TOL`).
    """
    try:
        T = np.asarray(T_wl, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FieldInputError(f"T_wl must be a 4x4 array of numbers: {exc}") from None
    if T.shape != (4, 4):
        raise FieldInputError(f"T_wl must have shape (4, 4), got {T.shape}")
    rows = T.tolist()  # plain floats: cheaper than numpy ops on a 4x4
    if not all(math.isfinite(x) for row in rows for x in row):
        raise FieldInputError("T_wl must be finite")
    c0, c1, c2 = ([rows[0][j], rows[1][j], rows[2][j]] for j in range(3))
    err = max(
        abs(_dot(c0, c0) - 1.0),
        abs(_dot(c1, c1) - 1.0),
        abs(_dot(c2, c2) - 1.0),
        abs(_dot(c0, c1)),
        abs(_dot(c0, c2)),
        abs(_dot(c1, c2)),
        abs(rows[3][0]),
        abs(rows[3][1]),
        abs(rows[3][2]),
        abs(rows[3][3] - 1.0),
    )
    cross = (
        c0[1] * c1[2] - c0[2] * c1[1],
        c0[2] * c1[0] - c0[0] * c1[2],
        c0[0] * c1[1] - c0[1] * c1[0],
    )
    det = _dot(cross, c2)
    if err > ROTATION_TOL or det < 0:
        raise FieldInputError(
            "T_wl must be a rigid transform: rotation block orthonormal with det +1 and "
            f"last row [0, 0, 0, 1] (tolerance {ROTATION_TOL}), got {rows}"
        )
    return T


def to_local(T_wl, v_o_w, omega_w, r_w, v_w) -> LocalPoint:
    """Eqs. 3-4: body-frame position and velocity of world points.

    ``T_wl (4, 4)``, ``v_o_w (3,)`` [m/s], ``omega_w (3,)`` [rad/s], ``r_w (3,)`` or
    ``(N, 3)`` [m], ``v_w`` the same shape as ``r_w`` or ``(3,)`` (broadcast) [m/s].
    Returns :class:`LocalPoint` ``(r, v)`` with ``r_w``'s shape. Raises
    :class:`FieldInputError` for bad shapes, non-finite numbers or a non-rigid pose.
    """
    T = check_pose(T_wl)
    vo = _vec("v_o_w", v_o_w, allow_batch=False)
    om = _vec("omega_w", omega_w, allow_batch=False)
    rw = _vec("r_w", r_w, allow_batch=True)
    vw = _vec("v_w", v_w, allow_batch=True)
    if vw.ndim == 2 and (rw.ndim == 1 or vw.shape[0] != rw.shape[0]):
        raise FieldInputError(
            f"v_w must have shape (3,) or the shape of r_w {rw.shape}, got {vw.shape}"
        )
    R = T[:3, :3]
    rel = rw - T[:3, 3]
    r = rel @ R  # rows: R^T rel
    wx, wy, wz = om.tolist()
    skew_t = np.array([[0.0, wz, -wy], [-wz, 0.0, wx], [wy, -wx, 0.0]])  # S(omega)^T
    # v = R^T (v_w - v_o - omega x rel): as rows, (v_w - v_o) R - rel S^T R
    v = (vw - vo) @ R - rel @ (skew_t @ R)
    return LocalPoint(r, v)
