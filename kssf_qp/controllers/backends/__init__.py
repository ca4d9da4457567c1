"""QP backends, one per file, registered only if their package imports.

Every backend builds *level solvers*: objects that solve, tick after tick, one QP of a
fixed size

    min_x  1/2 x^T H x + g^T x   s.t.  l <= C x <= u  (n_in rows),  lb <= x <= ub

and return a :class:`~kssf_qp.controllers.backends.base.QPResult`. See
``registry.available_backends()`` for the names.
"""

from kssf_qp.controllers.backends.base import QPResult, SolverSettings
from kssf_qp.controllers.backends.registry import available_backends, make_level_solver

__all__ = ["QPResult", "SolverSettings", "available_backends", "make_level_solver"]
