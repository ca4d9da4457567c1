"""DAQP level solver: a dual active-set method for small dense QPs (Arnström et al.).

The level QPs that carry safety rows (``limits/constraint.py``) are small (7-14
variables) and dense, with a row count that changes from tick to tick as sources come
within range; only a few rows are active at the solution. An active-set method suits
them: it stops after a handful of iterations, it reports infeasibility instead of
running into an iteration cap, and it needs no persistent object of fixed size (each
call builds its work space). ``iter_limit`` bounds the work of one solve; an exhausted
limit is a failed solve (the caller falls back, see ``hqp.py``).

The box is passed as DAQP's simple bounds (the first ``n`` entries of the bound
vectors); infinite bounds are sent as +-1e30, DAQP's infinity. The primal tolerance is
1e-6 (a row may be exceeded by that much, m/s for distance rows): the null-space levels
have more rows than variables (the box as ``N z`` rows) and tighter tolerances made more
of those degenerate solves fail (in 100 random 3-level cascades with rows: 10, 30 and 39
lower-level failures at 1e-6, 1e-9 and 1e-12).
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.backends.base import QPResult, SolverSettings

NAME = "daqp"
_INF = 1e30


def _finite_bounds(v: np.ndarray) -> np.ndarray:
    return np.clip(v, -_INF, _INF)


class DaqpLevelSolver:
    """DAQP on ``min 1/2 x'Hx + g'x  s.t.  l <= C x <= u, lb <= x <= ub`` (any row count)."""

    def __init__(self, n: int, n_in: int, box: bool, settings: SolverSettings):
        import daqp

        self._daqp = daqp
        self.n, self.n_in, self.box = int(n), int(n_in), bool(box)
        self.settings = settings
        self.iter_limit = int(max(settings.max_iter, 1))
        self.last_iterations = 0

    def reset(self) -> None:  # stateless between calls
        self.last_iterations = 0

    def solve(self, H, g, C, l, u, lb, ub) -> QPResult:
        n = H.shape[0]
        parts_A, parts_u, parts_l = [], [], []
        if self.box and lb is not None:
            parts_u.append(ub)
            parts_l.append(lb)
        if C is not None and C.shape[0]:
            parts_A.append(C)
            parts_u.append(u)
            parts_l.append(l)
        A = parts_A[0] if parts_A else np.zeros((0, n))
        bu = np.concatenate(parts_u) if parts_u else np.zeros(0)
        bl = np.concatenate(parts_l) if parts_l else np.zeros(0)
        if not (np.isfinite(H).all() and np.isfinite(g).all() and np.isfinite(A).all()
                and not np.isnan(bu).any() and not np.isnan(bl).any()):
            return QPResult(None, False, "non-finite QP data", 0)
        if bu.shape[0] == 0:  # no constraint at all: the unconstrained minimiser
            try:
                return QPResult(np.linalg.solve(H, -g), True, "solved", 0)
            except np.linalg.LinAlgError:
                return QPResult(None, False, "singular Hessian", 0)
        try:
            x, _f, flag, info = self._daqp.solve(
                np.ascontiguousarray(H, dtype=float), np.ascontiguousarray(g, dtype=float),
                np.ascontiguousarray(A, dtype=float), _finite_bounds(bu), _finite_bounds(bl),
                iter_limit=self.iter_limit, primal_tol=max(self.settings.eps_abs, 1e-6))
        except (ValueError, RuntimeError, TypeError) as exc:
            return QPResult(None, False, f"daqp raised {exc}", -1)
        it = int(info.get("iterations", -1))
        self.last_iterations = it
        if flag < 1 or not np.isfinite(x).all():
            return QPResult(None, False, f"daqp exit flag {flag}", it)
        return QPResult(np.asarray(x, dtype=float).copy(), True, "solved", it)
