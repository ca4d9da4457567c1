"""The CLIK command shared by ``none`` and ``pinv``: stacked task Jacobian, pose errors,
pseudo-inverse.

For the A arms (``robot.arms`` order), references ``(x_ref, xdot_ref)`` per arm, gains
``K_e`` (6,) [1/s], relaxation ``m_a`` and evasive velocity ``qdot0`` (n,) [rad/s]:

    J = [J_1; ...; J_A] (6A, n),   v_a = xdot_ref_a + K_e e_a   (e: ``pose_error.py``)
    qdot = J^+ M v + (I - J^+ M J) qdot0       M = diag(m_a on arm a's six rows)

(``pinv``, eq. 13 with M) and ``qdot = J^+ v`` without ``m``/``qdot0`` (``none``).
``J^+`` is ``pseudo_inverse.right_pinv(J, damping)``. The command is in [rad/s].

:class:`ClikCommand` computes it in one compiled call per tick (``_clik_kernels.py``,
which evaluates ``qdot0 + J^+ M (v - J qdot0)``, equal up to round-off) or, with
``use_numba=False`` / ``KSSF_QP_NO_NUMBA=1``, with the numpy expressions above (the
reference). Singular or ill-conditioned J take the SVD reference on either path.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers.pose_error import pose_error
from kssf_qp.controllers.pseudo_inverse import RCOND, right_pinv

_kk = kernels("kssf_qp.controllers._clik_kernels")


class ClikCommand:
    """The module docstring's ``qdot`` for one robot (arms ``arms``, ``n`` joints), gains
    ``gain`` (6,) and pseudo-inverse ``damping``; holds its own work buffers."""

    def __init__(self, arms: list[str], n: int, gain: np.ndarray, damping: float,
                 use_numba: bool | None = None):
        self.arms = list(arms)
        self.n = n = int(n)
        self.gain = np.asarray(gain, dtype=float)
        self.damping = float(damping)
        self.use_numba = _kk is not None if use_numba is None else (use_numba and _kk is not None)
        A = len(self.arms)
        self._ref_T, self._ref_tw = np.zeros((A, 4, 4)), np.zeros((A, 6))
        self._m, self._ones = np.ones(A), np.ones(A)
        self._zero_n = np.zeros(n)
        self._J, self._rhs = np.zeros((6 * A, n)), np.zeros(6 * A)

    def __call__(self, kin: Any, pose: Mapping[str, np.ndarray], twist: Mapping[str, Any],
                 m: Mapping[str, float] | None = None,
                 qdot0: np.ndarray | None = None) -> np.ndarray | None:
        """``qdot`` (n,) [rad/s] for the kinematics ``kin``, reference poses ``pose`` (arm ->
        (4, 4)) and twists ``twist`` (arm -> (6,)); ``m``/``qdot0`` None: ``J^+ v``.
        None when J or v has a non-finite entry (the caller stops)."""
        if self.use_numba:
            return self._numba(kin, pose, twist, m, qdot0)
        return self._numpy(kin, pose, twist, m, qdot0)

    def _numpy(self, kin, pose, twist, m, qdot0) -> np.ndarray | None:
        """The reference (``KSSF_QP_NO_NUMBA=1``)."""
        A = len(self.arms)
        J = np.empty((6 * A, self.n))
        v = np.empty(6 * A)
        for i, arm in enumerate(self.arms):
            s = slice(6 * i, 6 * i + 6)
            J[s] = kin.ee_jacobian(arm)
            v[s] = twist[arm] + self.gain * pose_error(pose[arm], kin.ee_pose(arm)).error
        if not (np.isfinite(J).all() and np.isfinite(v).all()):
            return None
        Jp = right_pinv(J, self.damping)
        if m is None and qdot0 is None:
            return Jp @ v
        mrow = np.repeat([1.0 if m is None else m[a] for a in self.arms], 6)
        q0 = self._zero_n if qdot0 is None else qdot0
        return Jp @ (mrow * v) + q0 - Jp @ (mrow * (J @ q0))  # eq. 13 with M

    def _numba(self, kin, pose, twist, m, qdot0) -> np.ndarray | None:
        """:meth:`_numpy` in one ``_clik_kernels.clik_tick`` call (SVD fallback in Python)."""
        ee_T, ee_J = kin.ee_poses, kin.ee_jacobians  # (A, 4, 4), (A, 6, n), arm order
        ref_T, ref_tw = self._ref_T, self._ref_tw
        for i, a in enumerate(self.arms):
            ref_T[i] = pose[a]
            ref_tw[i] = twist[a]
        if m is None:
            mv = self._ones
        else:
            mv = self._m
            for i, a in enumerate(self.arms):
                mv[i] = m[a]
        q0 = self._zero_n if qdot0 is None else qdot0
        qdot = np.empty(self.n)
        st = _kk.clik_tick(ee_T, ee_J, ref_T, ref_tw, self.gain, mv, q0, self.damping, RCOND,
                           self._J, self._rhs, qdot)
        if st == _kk.OK:
            return qdot
        if st == _kk.NONFINITE:
            return None
        # singular / ill-conditioned J: the SVD reference on the kernel's J and M (v - J q0)
        return q0 + right_pinv(self._J, self.damping) @ self._rhs
