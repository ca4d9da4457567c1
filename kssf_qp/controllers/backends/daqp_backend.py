"""DAQP level solver: a dual active-set method for small dense QPs (Arnström et al.).

The level QPs that carry safety rows (``limits/constraint.py``) are small (7-14
variables) and dense, with a row count that changes from tick to tick as sources come
within range; only a few rows are active at the solution. An active-set method suits
them: it stops after a handful of iterations, it reports infeasibility instead of
running into an iteration cap, and it needs no persistent object of fixed size (each
call builds its work space). ``iter_limit`` bounds the work of one solve; an exhausted
limit is a failed solve (the caller falls back, see ``hqp.py``).

The box is passed as DAQP's simple bounds (the first ``n`` entries of the bound
vectors); infinite bounds are sent as +-1e30, DAQP's infinity (checked and packed in one
compiled pass, ``_daqp_kernels.py``). The level Hessians are
only positive semidefinite up to the cascade's 1e-9 regularisation (a 6-D task on 7
joints, cond(H) ~ 4e9): DAQP's proximal-point mode (``eps_prox`` 1e-6) solves the
original problem on them, where its plain mode reported false infeasibility (exp3's
level 1 with 48 rows). The primal tolerance is 1e-6 (a row may be exceeded by that
much, m/s for distance rows). Measured on 100 random 3-level cascades with 1-11 rows
(``tests/controllers/test_cascade_constraints.py``'s problems): DAQP solved every level,
ProxQP (padded rows) left 12 lower levels degraded.

With numba on and a DAQP version whose C structs ``_daqp_c.py`` knows, a solve is one
compiled call (check, pack, ``daqp_quadprog``, check: ``_daqp_c.solve_packed``) instead
of the packing kernel, the Cython wrapper and the Python checks around them; its
results are the same bits (``direct`` says which path runs).
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers._finite import all_finite
from kssf_qp.controllers.backends import _daqp_c
from kssf_qp.controllers.backends._daqp_kernels import pack_bounds
from kssf_qp.controllers.backends.base import QPResult, SolverSettings

NAME = "daqp"
#: DAQP's proximal-point regularisation (see above)
EPS_PROX = 1e-6


class DaqpLevelSolver:
    """DAQP on ``min 1/2 x'Hx + g'x  s.t.  l <= C x <= u, lb <= x <= ub`` (any row count)."""

    def __init__(self, n: int, n_in: int, box: bool, settings: SolverSettings):
        import daqp

        self._daqp = daqp
        self.n, self.n_in, self.box = int(n), int(n_in), bool(box)
        self.settings = settings
        self.iter_limit = int(max(settings.max_iter, 1))
        self.primal_tol = max(settings.eps_abs, 1e-6)
        self.last_iterations = 0
        self._no_rows = np.zeros((0, self.n))
        self._bu = self._bl = np.zeros(0)
        #: True when a solve calls DAQP's C entry point from compiled code
        self.direct = _daqp_c.available()
        if self.direct:
            self._settings = _daqp_c.settings_words(self.iter_limit, self.primal_tol,
                                                    EPS_PROX)
            self._prob = np.zeros(_daqp_c.PROBLEM_WORDS, dtype=np.int64)
            self._res = np.zeros(_daqp_c.RESULT_WORDS, dtype=np.int64)
            self._x = self._lam = np.zeros(0)
            self._sense = np.zeros(0, dtype=np.intc)

    def reset(self) -> None:  # stateless between calls
        self.last_iterations = 0

    def solve(self, H, g, C, l, u, lb, ub) -> QPResult:
        H = np.ascontiguousarray(H, dtype=float)
        g = np.ascontiguousarray(g, dtype=float)
        n = H.shape[0]
        # absent rows / box: typed stand-ins (g) that pack_bounds does not read
        if C is None or C.shape[0] == 0:
            A, l, u = (self._no_rows if n == self.n else np.zeros((0, n))), g, g
        else:
            A = np.ascontiguousarray(C, dtype=float)
        use_box = self.box and lb is not None
        if not use_box:
            lb = ub = g
        mA = A.shape[0]
        if (H.shape != (n, n) or g.shape != (n,) or A.shape[1] != n
                or (mA and (np.shape(l) != (mA,) or np.shape(u) != (mA,)))
                or (use_box and (np.shape(lb) != (n,) or np.shape(ub) != (n,)))):
            # (DAQP reads n doubles per row and bound: a mismatch would read past the data)
            return QPResult(None, False, "QP data of inconsistent shapes", 0)
        size = n + mA
        if len(self._bu) < size:
            self._bu, self._bl = np.empty(size), np.empty(size)
        if self.direct:
            return self._solve_direct(H, g, A, l, u, lb, ub, use_box, n, size)
        m = pack_bounds(H, g, A, l, u, lb, ub, use_box, self._bu, self._bl)
        if m < 0:
            return QPResult(None, False, "non-finite QP data", 0)
        if m == 0:  # no constraint at all: the unconstrained minimiser
            try:
                return QPResult(np.linalg.solve(H, -g), True, "solved", 0)
            except np.linalg.LinAlgError:
                return QPResult(None, False, "singular Hessian", 0)
        try:
            x, _f, flag, info = self._daqp.solve(
                H, g, A, self._bu[:m], self._bl[:m], iter_limit=self.iter_limit,
                primal_tol=self.primal_tol, eps_prox=EPS_PROX)
        except (ValueError, RuntimeError, TypeError) as exc:
            return QPResult(None, False, f"daqp raised {exc}", -1)
        it = int(info.get("iterations", -1))
        self.last_iterations = it
        x = np.asarray(x, dtype=float)
        if flag < 1 or not all_finite(x):
            return QPResult(None, False, f"daqp exit flag {flag}", it)
        return QPResult(x.copy(), True, "solved", it)

    def _solve_direct(self, H, g, A, l, u, lb, ub, use_box, n, size) -> QPResult:
        """:meth:`solve` in one compiled call (``_daqp_c.solve_packed``)."""
        if len(self._lam) < size:
            self._lam, self._sense = np.empty(size), np.zeros(size, dtype=np.intc)
        if len(self._x) != n:
            self._x = np.empty(n)
        flag = _daqp_c.solve_packed(H, g, A, l, u, lb, ub, use_box, self._bu, self._bl,
                                    self._x, self._lam, self._sense, self._prob, self._res,
                                    self._settings)
        if flag == _daqp_c.BAD_DATA:
            return QPResult(None, False, "non-finite QP data", 0)
        if flag == _daqp_c.NO_BOUNDS:  # no constraint at all: the unconstrained minimiser
            try:
                return QPResult(np.linalg.solve(H, -g), True, "solved", 0)
            except np.linalg.LinAlgError:
                return QPResult(None, False, "singular Hessian", 0)
        it = int(self._res[4] >> 32)
        self.last_iterations = it
        if flag == _daqp_c.BAD_SOLUTION:
            return QPResult(None, False, "daqp exit flag 1 with a non-finite solution", it)
        if flag < 1:
            return QPResult(None, False, f"daqp exit flag {flag}", it)
        return QPResult(self._x.copy(), True, "solved", it)
