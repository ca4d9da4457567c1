"""Right pseudo-inverse of a task Jacobian, optionally damped.

    J^+      = J^T (J J^T)^{-1}                 (paper, sec. 3.2; damping = 0)
    J^+_lam  = J^T (J J^T + lam^2 I)^{-1}       (damped least squares, lam = damping)

``J`` is (r, n) with r <= n. With ``damping == 0`` the Moore-Penrose inverse
``numpy.linalg.pinv`` is used (SVD, cut-off ``rcond``), which equals ``J^T (J J^T)^{-1}``
whenever J has full row rank and stays finite at singularities. Damping trades tracking
accuracy for bounded joint velocities near singularities (gain ``sigma / (sigma^2 + lam^2)``
per singular value instead of ``1 / sigma``); it is unitless when all task rows share a
unit, and [m] on the position rows otherwise -- keep it small (1e-3 .. 5e-2).

This is the reference. The controllers' per-tick solve ``J^+ b`` runs compiled
(``_clik_kernels.pinv_solve``: Cholesky when damped, Householder QR of ``J^T`` when
undamped and J is well conditioned) and falls back to this function otherwise.
"""

from __future__ import annotations

import numpy as np

#: default relative cut-off of the singular values in :func:`right_pinv` (undamped)
RCOND = 1e-10


def right_pinv(J: np.ndarray, damping: float = 0.0, rcond: float = RCOND) -> np.ndarray:
    """(n, r) (damped) right pseudo-inverse of ``J`` (r, n)."""
    if damping <= 0.0:
        return np.linalg.pinv(J, rcond=rcond)
    r = J.shape[0]
    A = J @ J.T
    A[np.diag_indices(r)] += damping * damping
    return np.linalg.solve(A, J).T
