"""The DAQP level solver's data packing (``backends/_daqp_kernels.py``) and its solves."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.backends._daqp_kernels import INF, _pack_bounds, pack_bounds
from kssf_qp.controllers.backends.daqp_backend import DaqpLevelSolver


def _problem(rng, n=7, m=6):
    A = rng.normal(size=(n + 2, n))
    H = A.T @ A + 1e-3 * np.eye(n)
    return H, rng.normal(size=n), rng.normal(size=(m, n)), rng.normal(size=m) - 0.5


def _expected(lb, ub, l, u, use_box):
    bu = np.concatenate([ub, u] if use_box else [u])
    bl = np.concatenate([lb, l] if use_box else [l])
    return np.clip(bu, -INF, INF), np.clip(bl, -INF, INF)


@pytest.mark.parametrize("fn", [pack_bounds, _pack_bounds], ids=["compiled", "python"])
@pytest.mark.parametrize("use_box", [True, False])
def test_pack_bounds_is_the_clipped_concatenation(fn, use_box):
    rng = np.random.default_rng(3)
    H, g, C, h = _problem(rng)
    n, m = len(g), len(h)
    lb, ub = np.full(n, -np.inf), rng.uniform(0.1, 1.0, n)
    lb[2], ub[4] = -0.5, np.inf
    l = np.full(m, -np.inf)
    l[1] = -2.0
    bu, bl = np.full(n + m + 3, 7.0), np.full(n + m + 3, 7.0)
    k = fn(H, g, C, l, h, lb, ub, use_box, bu, bl)
    eu, el = _expected(lb, ub, l, h, use_box)
    assert k == len(eu)
    np.testing.assert_array_equal(bu[:k], eu)
    np.testing.assert_array_equal(bl[:k], el)


@pytest.mark.parametrize("fn", [pack_bounds, _pack_bounds], ids=["compiled", "python"])
@pytest.mark.parametrize("where", ["H", "g", "C", "l", "u", "lb", "ub"])
def test_pack_bounds_refuses_bad_data(fn, where):
    rng = np.random.default_rng(4)
    H, g, C, h = _problem(rng)
    n, m = len(g), len(h)
    data = {"H": H, "g": g, "C": C, "l": np.full(m, -np.inf), "u": h,
            "lb": -np.ones(n), "ub": np.ones(n)}
    bad = data[where].copy()
    bad.flat[1] = np.nan if where in ("l", "u", "lb", "ub") else np.inf
    data[where] = bad
    buf = np.zeros(n + m)
    assert fn(data["H"], data["g"], data["C"], data["l"], data["u"], data["lb"],
              data["ub"], True, buf, buf.copy()) == -1


def test_solver_matches_daqp_called_directly():
    import daqp

    rng = np.random.default_rng(5)
    s = DaqpLevelSolver(7, 6, True, SolverSettings())
    for _ in range(50):
        H, g, C, h = _problem(rng)
        lb, ub = -rng.uniform(0.2, 2, 7), rng.uniform(0.2, 2, 7)
        res = s.solve(H, g, C, np.full(6, -np.inf), h, lb, ub)
        x, _f, flag, _info = daqp.solve(H, g, C, np.concatenate([ub, h]),
                                        np.concatenate([lb, np.full(6, -1e30)]),
                                        iter_limit=s.iter_limit, primal_tol=s.primal_tol,
                                        eps_prox=1e-6)
        assert res.ok == (flag >= 1)
        if res.ok:
            np.testing.assert_array_equal(res.x, x)
            assert np.all(C @ res.x <= h + 1e-6) and np.all(res.x <= ub + 1e-6)


def test_solver_without_rows_or_box():
    rng = np.random.default_rng(6)
    H, g, C, h = _problem(rng)
    free = DaqpLevelSolver(7, 0, False, SolverSettings())
    res = free.solve(H, g, None, None, None, None, None)  # no bound at all: H x = -g
    assert res.ok
    np.testing.assert_allclose(H @ res.x, -g, atol=1e-9)
    rows = free.solve(H, g, C, np.full(6, -np.inf), h, None, None)  # rows only
    assert rows.ok and np.all(C @ rows.x <= h + 1e-6)
    box = DaqpLevelSolver(7, 0, True, SolverSettings())
    lb, ub = -0.01 * np.ones(7), 0.01 * np.ones(7)
    res = box.solve(H, g, None, None, None, lb, ub)  # box only
    assert res.ok and np.all(np.abs(res.x) <= 0.01 + 1e-9)
    assert not box.solve(H * np.nan, g, None, None, None, lb, ub).ok
