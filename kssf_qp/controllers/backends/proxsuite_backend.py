"""proxsuite (ProxQP dense) level solver: one ``proxqp.dense.QP`` per level, created once
with fixed sizes (n variables, n_eq equalities, box constraints), then ``update`` + warm
start from the previous tick's solution every tick. After a failure the next solve
re-initialises the QP (cold start) so a bad iterate is not reused.
"""

from __future__ import annotations

from proxsuite import proxqp

from kssf_qp.controllers.backends.base import QPResult, SolverSettings

NAME = "proxsuite"
_OK = proxqp.QPSolverOutput.PROXQP_SOLVED


class ProxsuiteLevelSolver:
    """Persistent dense ProxQP of size (n, n_eq) with box constraints."""

    def __init__(self, n: int, n_eq: int, settings: SolverSettings):
        self.n, self.n_eq = int(n), int(n_eq)
        self.settings = settings
        self._qp = proxqp.dense.QP(self.n, self.n_eq, 0, True)
        s = self._qp.settings
        s.eps_abs = settings.eps_abs
        s.eps_rel = 0.0
        s.max_iter = settings.max_iter
        s.verbose = False
        if settings.warm_start:
            s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._initialised = False

    def solve(self, H, g, A, b, lb, ub) -> QPResult:
        if self.n_eq == 0:
            A = b = None
        qp = self._qp
        try:
            if not self._initialised:
                qp.init(H, g, A, b, None, None, None, lb, ub)
                self._initialised = True
            else:
                qp.update(H=H, g=g, A=A, b=b, l_box=lb, u_box=ub, update_preconditioner=False)
            qp.solve()
        except (ValueError, RuntimeError, TypeError) as exc:
            self._initialised = False
            return QPResult(None, False, f"proxsuite raised {exc}", -1)
        info = qp.results.info
        if info.status != _OK:
            self._initialised = False
            return QPResult(None, False, str(info.status).split(".")[-1], int(info.iter))
        return QPResult(qp.results.x.copy(), True, "solved", int(info.iter))
