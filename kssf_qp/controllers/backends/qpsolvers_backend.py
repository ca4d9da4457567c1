"""qpsolvers level solver (comparison backends): the same level QP solved through
``qpsolvers.solve_problem`` with one of its installed solvers (osqp, proxqp, ...). Not
persistent (qpsolvers builds the solver's problem each call), so slower by design; names
are ``"qpsolvers-<solver>"``.
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.backends.base import QPResult, SolverSettings

PREFIX = "qpsolvers-"
#: solvers that take sparse matrices (converted here, as qpsolvers would, without a warning)
SPARSE_SOLVERS = ("osqp", "scs", "clarabel", "highs", "piqp", "qpalm")


def installed_solvers() -> list[str]:
    try:
        import qpsolvers
    except ImportError:  # pragma: no cover - qpsolvers is a dependency
        return []
    return sorted(qpsolvers.available_solvers)


def _one_sided(C, l, u) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``G x <= h`` for ``l <= C x <= u`` (rows of any count, the solver's ``n_in`` fixed or
    0 for a count that varies per call, as the cascade's row levels use it), without the
    sides that are infinite; (None, None) when no side is left."""
    if C is None:
        return None, None
    C, l, u = (np.asarray(a, dtype=float) for a in (C, l, u))
    up, lo = np.isfinite(u), np.isfinite(l)
    if not (up.any() or lo.any()):
        return None, None
    return np.vstack((C[up], -C[lo])), np.concatenate((u[up], -l[lo]))


class QpsolversLevelSolver:
    """Level solver through ``qpsolvers`` with solver ``solver`` (e.g. ``"osqp"``)."""

    def __init__(self, n: int, n_in: int, box: bool, settings: SolverSettings, solver: str):
        import qpsolvers

        self._qpsolvers = qpsolvers
        self.n, self.n_in, self.box = int(n), int(n_in), bool(box)
        self.solver = solver
        self.settings = settings
        if solver == "osqp":
            self._kw = {"eps_abs": settings.eps_abs, "eps_rel": 0.0,
                        "max_iter": max(settings.max_iter, 20000), "polishing": False,
                        "raise_error": False}
        elif solver == "proxqp":
            self._kw = {"eps_abs": settings.eps_abs, "eps_rel": 0.0}
        else:
            self._kw = {}
        self._sparse = solver in SPARSE_SOLVERS
        if self._sparse:
            from scipy.sparse import csc_matrix

            self._csc = csc_matrix

    def solve(self, H, g, C, l, u, lb, ub) -> QPResult:
        qps = self._qpsolvers
        G, h = _one_sided(C, l, u)
        if self._sparse:
            H = self._csc(H)
            G = self._csc(G) if G is not None else None
        try:
            prob = qps.Problem(H, g, G, h, None, None, lb if self.box else None,
                               ub if self.box else None)
            sol = qps.solve_problem(prob, solver=self.solver, **self._kw)
        except Exception as exc:  # any third-party failure becomes a typed result
            return QPResult(None, False, f"{self.solver} raised {exc}", -1)
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            return QPResult(None, False, f"{self.solver}: not found", -1)
        return QPResult(np.asarray(sol.x, dtype=float), True, "solved", -1)
