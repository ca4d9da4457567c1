"""proxsuite (ProxQP dense) level solver: one ``proxqp.dense.QP`` per level, created once
with fixed sizes (n variables, n_in two-sided inequalities, optional box), then
``update`` + warm start from the previous tick's solution every tick. After a failure
the next solve starts on a new QP object (cold start), so a bad iterate is not reused.
The preconditioner is recomputed at every update of a QP with constraint rows: a lower
level's constraint matrix (its null-space basis) changes from tick to tick, and a stale
equilibration made ProxQP run into its iteration cap on well-posed 2-variable levels.
(A box-only level 1 keeps the one from its first solve.)
Only ``PROXQP_SOLVED`` counts as success.
"""

from __future__ import annotations

import numpy as np
from proxsuite import proxqp

from kssf_qp.controllers.backends.base import QPResult, SolverSettings

NAME = "proxsuite"
_OK = proxqp.QPSolverOutput.PROXQP_SOLVED


class ProxsuiteLevelSolver:
    """Persistent dense ProxQP: n variables, no equalities, n_in inequalities, optional box.
    Built with ``n_in = 0`` it takes rows of any count and any number of variables per call
    (a new QP object when the variable count changes; rows padded to a capacity)."""

    def __init__(self, n: int, n_in: int, box: bool, settings: SolverSettings):
        self.n, self.n_in, self.box = int(n), int(n_in), bool(box)
        #: built with 0 rows but handed rows: a level with general rows (``_padded``)
        self.variable_rows = self.n_in == 0
        self.settings = settings
        self._qp = self._new_qp()
        self._initialised = False

    def _new_qp(self):
        """A fresh ``proxqp.dense.QP`` with this solver's settings."""
        qp = proxqp.dense.QP(self.n, 0, self.n_in, self.box)
        s = qp.settings
        s.eps_abs = self.settings.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.settings.max_iter
        s.max_iter_in = 50  # cap the inner loop too, else a cap is no cap
        s.verbose = False
        # every level QP of the cascade is feasible by construction (the previous level's
        # solution satisfies all its constraints); ProxQP's infeasibility test reports
        # false positives on these thin feasible sets, so it is effectively disabled:
        # a genuinely infeasible QP ends as MAX_ITER_REACHED, still a failed solve.
        s.eps_primal_inf = 1e-14
        if self.settings.warm_start:
            s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def _fail(self) -> None:
        """After a failed solve: a new QP object, initialised afresh at the next solve.
        (Re-initialising the same object kept the failed iterate as its warm start, and
        every later solve failed too: 1,369 of 1,370 level-2 solves in a randomized
        Baxter run.)"""
        self._qp = self._new_qp()
        self._initialised = False

    def reset(self) -> None:
        """Drop the warm start: the next solve initialises a fresh QP."""
        self._fail()

    def _padded(self, C, l, u):
        """Rows of a level whose row count changes from tick to tick (general rows): the
        QP keeps a capacity of rows (grown, with a new QP object, when exceeded) and
        unused rows are zero with bounds +-1e20."""
        m = 0 if C is None else C.shape[0]
        if m > self.n_in:
            self.n_in = max(m, 2 * self.n_in, 8)
            self._fail()  # a new QP object of the new size
        if m == self.n_in:
            return C, l, u
        Cp = np.zeros((self.n_in, self.n))
        lp, up = np.full(self.n_in, -1e20), np.full(self.n_in, 1e20)
        if m:
            Cp[:m], lp[:m], up[:m] = C, np.maximum(l, -1e20), np.minimum(u, 1e20)
        return Cp, lp, up

    def solve(self, H, g, C, l, u, lb, ub) -> QPResult:
        if self.variable_rows:
            if H.shape[0] != self.n:  # the slack level: n + its softened rows variables
                self.n = H.shape[0]
                self._fail()
            C, l, u = self._padded(C, l, u)
        if self.n_in == 0:
            C = l = u = None
        if not (np.isfinite(H).all() and np.isfinite(g).all()
                and (C is None or (np.isfinite(C).all() and not np.isnan(l).any()
                                   and not np.isnan(u).any()))
                and (lb is None or (not np.isnan(lb).any() and not np.isnan(ub).any()))):
            return QPResult(None, False, "non-finite QP data", 0)  # solver state untouched
        qp = self._qp
        try:
            if not self._initialised:
                if self.box:
                    qp.init(H, g, None, None, C, l, u, lb, ub)
                else:
                    qp.init(H, g, None, None, C, l, u)
                self._initialised = True
            elif self.box:
                qp.update(H=H, g=g, C=C, l=l, u=u, l_box=lb, u_box=ub,
                          update_preconditioner=self.n_in > 0)
            else:
                qp.update(H=H, g=g, C=C, l=l, u=u, update_preconditioner=self.n_in > 0)
            qp.solve()
        except (ValueError, RuntimeError, TypeError) as exc:
            self._fail()
            return QPResult(None, False, f"proxsuite raised {exc}", -1)
        info = qp.results.info
        if info.status != _OK or not np.isfinite(qp.results.x).all():
            status, iters = str(info.status).split(".")[-1], int(info.iter)
            self._fail()
            return QPResult(None, False, status, iters)
        return QPResult(qp.results.x.copy(), True, "solved", int(info.iter))
