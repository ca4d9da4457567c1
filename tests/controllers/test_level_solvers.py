"""Every backend's level solver honours the rows it is handed, with a fixed row count
and with the varying one (``n_in = 0``) that the cascade's row levels and slack level
use."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers.backends import SolverSettings, make_level_solver
from kssf_qp.controllers.backends.registry import available_backends
from kssf_qp.controllers.cascade import Cascade
from kssf_qp.controllers.limits import Constraint

from .fakes import rows_task

BACKENDS = available_backends()



@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("n_in", [0, 2])
def test_rows_are_honoured(name, n_in):
    s = make_level_solver(name, 3, n_in, True, SolverSettings(eps_abs=1e-9, max_iter=10000))
    H, g = 2.0 * np.eye(3), -2.0 * np.ones(3)  # min |x - 1|^2
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
    l, u = np.array([-np.inf, 1.5]), np.array([0.2, np.inf])  # x0 <= 0.2, x1 + x2 >= 1.5
    lb, ub = np.full(3, -5.0), np.full(3, 5.0)
    res = s.solve(H, g, C, l, u, lb, ub)
    assert res.ok, res.status
    assert res.x[0] == pytest.approx(0.2, abs=1e-4)  # the unconstrained minimiser has 1
    assert res.x[1:] == pytest.approx([1.0, 1.0], abs=1e-4)  # the other row is inactive
    if n_in == 0:  # the same solver, called next with other rows and with none
        res = s.solve(H, g, C[1:], np.array([2.4]), np.array([np.inf]), lb, ub)
        assert res.ok and res.x[1] + res.x[2] == pytest.approx(2.4, abs=1e-4)
        res = s.solve(H, g, None, None, None, lb, ub)
        assert res.ok and res.x == pytest.approx(np.ones(3), abs=1e-4)


@pytest.mark.parametrize("name", BACKENDS)
def test_cascade_keeps_its_rows_with_every_row_backend(name):
    """A posture task that wants qdot = 1 against rows that allow at most 0.3 on joint 0
    and a slack-softened row that qdot = 0 violates: the command keeps the hard row and the
    least violation of the soft one, whatever solver the rows go to."""
    n = 3
    task = rows_task(np.eye(n), np.ones(n))
    c = Cascade([[task]], n, "proxsuite", SolverSettings(eps_abs=1e-7, max_iter=10000), 1e-9,
                row_backend=name, shortcut=False)
    G = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    h = np.array([0.3, -9.0])  # qdot0 <= 0.3 (hard); qdot1 >= 9 (soft: beyond the box)
    w = np.array([0.0, 1e4])
    lb, ub = np.full(n, -2.0), np.full(n, 2.0)
    res = c.solve(None, lb, ub, Constraint(G, h, w))
    if name == "qpsolvers-osqp" and res.qdot is None:
        # ADMM stops at its iteration cap on the slack level (its Hessian has 2e-6 on qdot
        # beside 2e4 on the slack): a reported failure, which hqp turns into a counted
        # fallback -- never rows silently dropped
        assert res.reason is not None and "slack level failed" in res.reason.detail
        return
    assert res.qdot is not None, res.reason
    assert res.qdot[0] <= 0.3 + 1e-6
    # as far as the box allows, less the slack level's tolerance (1e-4) that the task
    # level may use
    assert res.qdot[1] == pytest.approx(2.0, abs=2e-4)
    assert res.qdot[2] == pytest.approx(1.0, abs=1e-5)
    assert c.last_slack == pytest.approx(7.0, abs=1e-3)
