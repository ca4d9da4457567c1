"""Names of the available QP backends and the level-solver factory.

``"proxsuite"`` (default, persistent dense ProxQP) if proxsuite imports, ``"daqp"``
(dual active set, any row count: the solver of the levels with safety rows) if daqp
imports, and
``"qpsolvers-<solver>"`` for every solver qpsolvers reports installed (e.g.
``qpsolvers-osqp``, ``qpsolvers-proxqp``). An unknown name raises
:class:`~kssf_qp.errors.SolverError` listing the valid ones.
"""

from __future__ import annotations

from functools import lru_cache

from kssf_qp.controllers.backends.base import LevelSolver, SolverSettings
from kssf_qp.errors import SolverError


@lru_cache(maxsize=1)
def _proxsuite_ok() -> bool:
    try:
        import proxsuite  # noqa: F401
    except ImportError:  # pragma: no cover
        return False
    return True


@lru_cache(maxsize=1)
def _daqp_ok() -> bool:
    try:
        import daqp  # noqa: F401
    except ImportError:  # pragma: no cover
        return False
    return True


def available_backends() -> list[str]:
    """Backend names usable on this machine, default first."""
    from kssf_qp.controllers.backends.qpsolvers_backend import PREFIX, installed_solvers

    names = ["proxsuite"] if _proxsuite_ok() else []
    if _daqp_ok():
        names.append("daqp")
    return names + [PREFIX + s for s in installed_solvers()]


def make_level_solver(name: str, n: int, n_in: int, box: bool,
                      settings: SolverSettings) -> LevelSolver:
    """A level solver of backend ``name``: ``n`` variables, ``n_in`` two-sided inequality
    rows, a box on the variables if ``box``."""
    names = available_backends()
    if name not in names:
        raise SolverError(f"unknown or unavailable QP backend {name!r}; available: "
                          f"{', '.join(names) or '(none)'}")
    if name == "proxsuite":
        from kssf_qp.controllers.backends.proxsuite_backend import ProxsuiteLevelSolver

        return ProxsuiteLevelSolver(n, n_in, box, settings)
    if name == "daqp":
        from kssf_qp.controllers.backends.daqp_backend import DaqpLevelSolver

        return DaqpLevelSolver(n, n_in, box, settings)
    from kssf_qp.controllers.backends.qpsolvers_backend import PREFIX, QpsolversLevelSolver

    return QpsolversLevelSolver(n, n_in, box, settings, name[len(PREFIX):])
