"""Per-tick pose and twist arithmetic of the rigid motions, written into preallocated rows.

Every built-in motion's pose is affine in three scalars of t once its constant factors are
precomputed (Rodrigues' formula ``exp(th [k]x) = I + sin(th) [k]x + (1 - cos(th)) [k]x^2``
for a unit axis k), and its twist is a constant times a fixed pair of vectors:

    T(t)           = A0 + sin(th) A1 + (1 - cos(th)) A2 + c A3          (4,4)
    [v_o; omega](t) = k_w [dv; dw]                                      [m/s; rad/s]

with the scalars ``th`` [rad], ``c`` and ``k_w`` from the motion's timing. The factors of a
motion (or of each waypoint segment) are packed in ``P`` (S,5,4,4): ``P[seg, 0:4]`` are
``A0..A3``, ``P[seg, 4, 0, :3]`` is ``dv`` and ``P[seg, 4, 1, :3]`` is ``dw``
(:func:`pack`). ``1 - cos(th)`` is evaluated as ``2 sin(th/2)^2`` (no cancellation at
small angles).

:class:`PoseRows` writes one sample per call into a row of a block ``B`` (N,6,4) --
``B[i, :4]`` the pose, ``B[i, 4, :3]`` v_o, ``B[i, 5, :3]`` omega -- and hands out
read-only views of it. A full block is replaced by a new one (the old one lives on as long
as a view of it does), so a row handed out is never written again. One numba call per
sample (:func:`fill_row`, two array arguments: the call overhead grows with their number);
``KSSF_QP_NO_NUMBA=1`` selects the numpy reference :func:`fill_row_numpy` (same formulas).
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp._jit import enabled, njit


def fill_row_numpy(P, seg, th, c, k_w, B, i):
    """Numpy reference of :func:`fill_row`: ``B[i, :4] = A0 + sin(th) A1 + 2 sin(th/2)^2 A2
    + c A3`` and ``B[i, 4:6, :3] = k_w [dv; dw]`` from ``P[seg]`` (module docstring)."""
    h = math.sin(0.5 * th)
    a = P[seg]
    B[i, :4] = a[0] + math.sin(th) * a[1] + (2.0 * h * h) * a[2] + c * a[3]
    B[i, 4:6] = k_w * a[4, :2]


def _fill_row_loops(P, seg, th, c, k_w, B, i):
    """:func:`fill_row_numpy` with explicit loops (compiled by numba)."""
    s1 = math.sin(th)
    h = math.sin(0.5 * th)
    s2 = 2.0 * h * h
    for r in range(4):
        for q in range(4):
            B[i, r, q] = P[seg, 0, r, q] + s1 * P[seg, 1, r, q] + s2 * P[seg, 2, r, q] + (
                c * P[seg, 3, r, q]
            )
    for r in range(2):
        for q in range(4):
            B[i, 4 + r, q] = k_w * P[seg, 4, r, q]


if enabled():
    fill_row = njit(_fill_row_loops)
else:  # KSSF_QP_NO_NUMBA=1 or no numba: the numpy reference
    fill_row = fill_row_numpy


def skew(k: np.ndarray) -> np.ndarray:
    """``[k]x`` (3,3) of a (3,) vector: ``[k]x a = k x a``."""
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def pack(
    T: np.ndarray,
    phi: np.ndarray,
    p_rate: np.ndarray,
    dv: np.ndarray,
    dw: np.ndarray,
    left: bool,
) -> tuple[np.ndarray, float]:
    """Factors ``P[seg]`` (5,4,4) of the pose ``exp(th [k]x) T`` (``left``) or
    ``T exp(th [k]x)`` (not ``left``) whose origin moves by ``c p_rate`` [m per unit of c],
    for the rotation vector ``phi = th k`` (3,) [rad], with twist vectors ``dv``, ``dw``
    (3,); and ``th = |phi|`` [rad] (zero rotation terms for ``phi = 0``)."""
    phi = np.asarray(phi, dtype=float)
    th = float(np.linalg.norm(phi))
    P = np.zeros((5, 4, 4))
    P[0] = T
    if th > 0.0:
        K = skew(phi / th)
        R = T[:3, :3]
        P[1, :3, :3] = K @ R if left else R @ K
        P[2, :3, :3] = K @ K @ R if left else R @ K @ K
    P[3, :3, 3] = p_rate
    P[4, 0, :3] = dv
    P[4, 1, :3] = dw
    return P, th


class PoseRows:
    """Blocks of ``rows`` samples of one motion (module docstring), filled one row per call
    and handed out as read-only views."""

    __slots__ = ("_B", "_i", "_ro", "rows")

    def __init__(self, rows: int = 128):
        self.rows = int(rows)
        self._new_block()

    def _new_block(self) -> int:
        self._B = np.zeros((self.rows, 6, 4))
        self._ro = self._B.view()
        self._ro.setflags(write=False)
        self._i = 0
        return 0

    def pose(self, P: np.ndarray, seg: int, th: float, c: float) -> np.ndarray:
        """Write the pose of ``P[seg]`` at ``th``, ``c``; its read-only (4,4) view."""
        i = self._i
        if i == self.rows:
            i = self._new_block()
        self._i = i + 1
        fill_row(P, seg, th, c, 0.0, self._B, i)
        return self._ro[i, :4]

    def pose_twist(self, P: np.ndarray, seg: int, th: float, c: float, k_w: float):
        """Write the pose and twist of ``P[seg]`` at ``th``, ``c``, ``k_w``; read-only views
        ``(T_wl (4,4), v_o (3,), omega (3,))``."""
        i = self._i
        if i == self.rows:
            i = self._new_block()
        self._i = i + 1
        fill_row(P, seg, th, c, k_w, self._B, i)
        ro = self._ro
        return ro[i, :4], ro[i, 4, :3], ro[i, 5, :3]
