"""The persistent proxsuite level solver across ticks (``backends/proxsuite_backend.py``)."""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.backends.proxsuite_backend import ProxsuiteLevelSolver


def _level(rng, tiny_rows: np.ndarray, scale: float):
    """A 2-variable level QP of the cascade's shape: 14 rows N z within [lo, hi] around
    z = 0 (x sits on some bounds: one side tight at 1e-7), rows ``tiny_rows`` of size
    ``scale`` (a joint the null space barely moves)."""
    m = 14
    C = rng.standard_normal((m, 2)) * 0.3
    lo, hi = -rng.uniform(1.0, 8.0, m), rng.uniform(1.0, 8.0, m)
    tight = rng.random(m) < 0.5  # at an upper bound: rows pointing into a half-plane, so
    C[tight] = np.abs(C[tight]) * [1.0, 0.2]  # the feasible set is a wide cone, no sliver
    hi[tight] = 1e-7
    C[tiny_rows] *= scale
    H = 1.01 * np.eye(2)
    g = rng.standard_normal(2)
    return H, g, C, lo, hi


def test_solves_when_the_rows_change_scale_between_ticks():
    """Rows that are ~1e-12 on one tick and ~1e-3 on the next (the null-space basis of a
    joint the higher level pins, then frees): every solve succeeds and matches a fresh
    solver. With the equilibration of the first tick kept (update_preconditioner=False)
    the second solve ran into the iteration cap, and re-initialising the same object
    after that failure kept failing on every later tick."""
    rng = np.random.default_rng(5)
    tiny = np.array([1, 3, 5, 7])
    sol = ProxsuiteLevelSolver(2, 14, False, SolverSettings(eps_abs=1e-7, max_iter=200))
    for k in range(30):
        H, g, C, lo, hi = _level(rng, tiny, 1e-12 if k % 2 == 0 else 1e-3)
        res = sol.solve(H, g, C, lo, hi, None, None)
        ref = ProxsuiteLevelSolver(2, 14, False, SolverSettings(eps_abs=1e-7, max_iter=200))
        r2 = ref.solve(H, g, C, lo, hi, None, None)
        assert res.ok and r2.ok, (k, res.status, r2.status)
        assert np.abs(res.x - r2.x).max() < 1e-5, (k, res.x, r2.x)


def test_a_failed_solve_does_not_poison_the_next():
    """After a failure (here: an iteration cap of 1), the next solves start afresh."""
    rng = np.random.default_rng(6)
    sol = ProxsuiteLevelSolver(2, 14, False, SolverSettings(eps_abs=1e-7, max_iter=200))
    H, g, C, lo, hi = _level(rng, np.array([0]), 1.0)
    assert sol.solve(H, g, C, lo, hi, None, None).ok
    sol._qp.settings.max_iter = 1  # force MAX_ITER_REACHED once
    H2, g2, C2, lo2, hi2 = _level(rng, np.array([0]), 1.0)
    assert not sol.solve(H2, g2, C2, lo2, hi2, None, None).ok
    for _ in range(5):
        H3, g3, C3, lo3, hi3 = _level(rng, np.array([0]), 1.0)
        assert sol.solve(H3, g3, C3, lo3, hi3, None, None).ok
