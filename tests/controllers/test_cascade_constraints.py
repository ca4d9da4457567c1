"""The cascade with general rows ``G qdot <= h`` (``limits/constraint.py``) on every level:
each level's result against an independent solve of the same lexicographic problem in
the full variable (a second QP with the higher levels' task values as equalities), both
compiled and numpy paths; strict priority; rows never violated beyond tolerance; the
slack level's least violation."""

from __future__ import annotations

import numpy as np
import pytest
import quadprog

from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.cascade import Cascade
from kssf_qp.controllers.limits import Constraint
from kssf_qp.controllers.tasks import Task, TaskRows


class _Rows(Task):
    def __init__(self, A, b, weight=1.0, identity=False):
        self.A, self.b, self.n_rows, self.weight = A, b, A.shape[0], weight
        self.identity_jacobian = identity
        self.w = np.full(self.n_rows, weight)

    def rows(self, ctx):
        return TaskRows(self.A, self.b, self.w)


def _reference_level(H, g, Aeq, beq, G, h, lb, ub, tol):
    """min 1/2 x'Hx + g'x s.t. Aeq x = beq, G x <= h, lb <= x <= ub: one QP in the full
    variable with exact equalities (quadprog, Goldfarb-Idnani), independent of the
    cascade's null-space elimination, shortcut, small-QP enumeration and solvers. The
    inequalities are widened by ``tol``: the cascade's lower levels see their rows widened
    by 1e-7 (``Cascade.relax``) and then clip into the box, so its solutions sit up to
    about 2e-7 outside active rows."""
    n = H.shape[0]
    # quadprog: min 1/2 x'Hx - a'x s.t. C^T x >= b, the first meq rows as equalities
    rows = [] if Aeq is None else [Aeq]
    rhs = [] if Aeq is None else [beq]
    rows += [-G, np.eye(n), -np.eye(n)]
    rhs += [-(h + tol), lb - tol, -(ub + tol)]
    C, b = np.vstack(rows), np.concatenate(rhs)
    meq = 0 if Aeq is None else Aeq.shape[0]
    x = quadprog.solve_qp(H + 1e-10 * np.eye(n), -g, C.T, b, meq)[0]
    return np.asarray(x)


def _problem(rng, n):
    levels = [[_Rows(rng.standard_normal((3, n)), 2.0 * rng.standard_normal(3))],
              [_Rows(rng.standard_normal((2, n)), 2.0 * rng.standard_normal(2), 0.5)],
              [_Rows(np.eye(n), rng.standard_normal(n), 1.0, identity=True)]]
    half = rng.choice([0.3, 1.0, 3.0])
    lb, ub = -half * rng.uniform(0.3, 1.0, n), half * rng.uniform(0.3, 1.0, n)
    m = int(rng.integers(1, 12))
    G = rng.standard_normal((m, n))
    x_feas = rng.uniform(0.5, 0.9, n) * np.where(rng.random(n) < 0.5, lb, ub)
    h = G @ x_feas + rng.uniform(0.0, 0.5, m)  # x_feas is feasible: the rows are consistent
    return levels, lb, ub, Constraint(G, h, np.zeros(m))


@pytest.mark.parametrize("use_numba", [True, False])
def test_cascade_with_rows_equals_independent_lexicographic_solve(use_numba):
    rng = np.random.default_rng(31)
    n, lam = 7, 1e-9
    worst = 0.0
    for trial in range(40):
        levels, lb, ub, c = _problem(rng, n)
        cas = Cascade(levels, n, "proxsuite", SolverSettings(eps_abs=1e-9, max_iter=2000), lam,
                      use_numba=use_numba)
        res = cas.solve(None, lb, ub, c)
        assert res.reason is None, f"trial {trial}: {res.reason}"
        Aeq, beq = None, None
        for k, lv in enumerate(levels):
            H, g = lam * np.eye(n), np.zeros(n)
            for t in lv:
                H += (t.A.T * t.w) @ t.A
                g -= (t.A.T * t.w) @ t.b
            x_k = np.asarray(res.level_x[k])
            f = 0.5 * x_k @ H @ x_k + g @ x_k
            # the level's optimum is reached (the minimiser may not be unique at lam ~ 0):
            # the cascade's feasible set lies between the exact one and the one widened by
            # 2e-7 (its relax 1e-7 on the lower levels, plus its clip into the box), so its
            # cost is sandwiched between the reference optima on those two sets (the
            # tightest widening on which the reference is feasible; active-row
            # multipliers here reach ~1e3, so the sets' optima differ by ~1e-4)
            ladder = [1e-9] if k == 0 else [1e-9, 1e-8, 1e-7, 2e-7, 5e-7, 1e-6]
            costs = []
            for tol in ladder:
                try:
                    xr = _reference_level(H, g, Aeq, beq, c.G, c.h, lb, ub, tol)
                except ValueError:  # quadprog: inconsistent (x_k-1 sits just outside)
                    continue
                costs.append(0.5 * xr @ H @ xr + g @ xr)
            assert costs, f"trial {trial} level {k}: no reference solve"
            f_hi, f_lo = costs[0], costs[-1]  # tightest and widest feasible widening
            eps = 5e-6 * max(1.0, abs(f_hi))  # the row solver's primal tolerance is 1e-6
            assert f_lo - eps <= f <= f_hi + eps, (
                f"trial {trial} level {k}: cost {f} outside [{f_lo}, {f_hi}]")
            f_ref = f_hi
            worst = max(worst, abs(f - f_ref) / max(1.0, abs(f_ref)))
            # rows and box hold at every level
            assert np.all(c.G @ x_k <= c.h + 1e-6), f"trial {trial} level {k}: row violated"
            assert np.all(x_k >= lb - 1e-12) and np.all(x_k <= ub + 1e-12)
            # strict priority: the final command keeps this level's task values
            A_k = np.vstack([t.A for t in lv])
            if k < len(levels) - 1:
                Aeq = A_k if Aeq is None else np.vstack((Aeq, A_k))
                beq = Aeq @ x_k
        x = np.asarray(res.qdot)
        assert np.allclose(Aeq @ x, beq, atol=1e-5), f"trial {trial}: priority broken"
    assert worst < 1e-3


def test_compiled_and_numpy_paths_agree_with_rows():
    rng = np.random.default_rng(32)
    n = 7
    for trial in range(30):
        levels, lb, ub, c = _problem(rng, n)
        xs = []
        for use_numba in (True, False):
            cas = Cascade(levels, n, "proxsuite", SolverSettings(eps_abs=1e-10, max_iter=4000),
                          1e-9, use_numba=use_numba)
            res = cas.solve(None, lb, ub, c)
            assert res.reason is None
            xs.append(np.asarray(res.qdot))
        assert np.allclose(xs[0], xs[1], atol=1e-5), f"trial {trial}: {xs[0]} vs {xs[1]}"


def test_no_rows_is_the_plain_cascade():
    rng = np.random.default_rng(33)
    n = 7
    levels, lb, ub, _c = _problem(rng, n)
    a = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9).solve(None, lb, ub)
    b = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9).solve(
        None, lb, ub, Constraint.empty(n))
    # the same algorithm; to round-off (BLAS may sum in another order across runs)
    np.testing.assert_allclose(np.asarray(a.qdot), np.asarray(b.qdot), rtol=0, atol=1e-12)


@pytest.mark.parametrize("use_numba", [True, False])
def test_slack_level_softens_only_what_no_command_can_meet(use_numba):
    """Rows that no command in the box satisfies are softened by the least amount: the
    result satisfies the softened rows, the slack equals the exact least violation
    (1-D: a row -qdot_0 <= h with h < -ub_0 needs slack -h - ub_0), and rows that can be
    met stay hard."""
    n = 3
    levels = [[_Rows(np.eye(n), np.array([0.2, -0.1, 0.05]), 1.0, identity=True)]]
    lb, ub = -np.ones(n), np.ones(n)
    G = np.array([[-1.0, 0.0, 0.0],    # qdot_0 >= 1.5: impossible, least violation 0.5
                  [0.0, 1.0, 0.0],     # qdot_1 <= -0.4: possible (h < 0, no slack needed)
                  [0.0, 0.0, 1.0]])    # qdot_2 <= 0.5: hard, met by qdot = 0
    h = np.array([-1.5, -0.4, 0.5])
    c = Constraint(G, h, np.array([1e4, 1e4, 0.0]))
    cas = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9, use_numba=use_numba)
    res = cas.solve(None, lb, ub, c)
    assert res.reason is None
    x = np.asarray(res.qdot)
    assert cas.last_slack == pytest.approx(0.5, abs=1e-6)
    # as far as the box allows, less the tolerance the lower levels get (slack_tol)
    assert 1.0 - cas.slack_tol - 1e-9 <= x[0] <= 1.0
    assert x[1] <= -0.4 + cas.slack_tol + 1e-9             # met (no slack counted)
    assert x[2] == pytest.approx(0.05, abs=1e-9)           # the task, row inactive
    # every row is feasible when a command exists: no slack
    c2 = Constraint(G[1:], h[1:], np.array([1e4, 0.0]))
    cas.solve(None, lb, ub, c2)
    assert cas.last_slack == 0.0


def test_row_solvers_agree_where_both_solve():
    """The levels with rows solved by DAQP (default) and by ProxQP (padded rows): where both
    solve every level (no failed or degraded level), they give the same command."""
    rng = np.random.default_rng(34)
    n = 7
    agreed = 0
    for trial in range(20):
        levels, lb, ub, c = _problem(rng, n)
        out = {}
        for rb in ("daqp", "proxsuite"):
            cas = Cascade(levels, n, "proxsuite", SolverSettings(eps_abs=1e-10, max_iter=4000),
                          1e-9, row_backend=rb)
            res = cas.solve(None, lb, ub, c)
            out[rb] = (res.qdot, cas.degraded)
        if any(x is None or deg for x, deg in out.values()):
            continue
        agreed += 1
        a, b = np.asarray(out["daqp"][0]), np.asarray(out["proxsuite"][0])
        assert np.allclose(a, b, atol=1e-5), f"trial {trial}: {a} vs {b}"
    assert agreed >= 10


def test_box_infeasible_is_the_rows_own_least_value_over_the_box():
    """``box_infeasible`` says True exactly when some row alone has no solution in the box:
    checked row by row against an LP (scipy's HiGHS: min G_i x over the box), on random
    rows near the boundary of feasibility; non-finite data is never called infeasible."""
    from scipy.optimize import linprog

    from kssf_qp.controllers.cascade import INFEASIBLE_MARGIN, box_infeasible

    rng = np.random.default_rng(35)
    n, seen = 7, {True: 0, False: 0}
    for trial in range(200):
        lb, ub = -rng.uniform(0.2, 2.0, n), rng.uniform(0.2, 2.0, n)
        m = int(rng.integers(1, 6))
        G = rng.standard_normal((m, n))
        least = np.array([linprog(G[i], bounds=list(zip(lb, ub, strict=True)), method="highs").fun
                          for i in range(m)])
        h = least + rng.choice([-1.0, 1.0], m) * rng.uniform(10 * INFEASIBLE_MARGIN, 0.3, m)
        want = bool(np.any(least > h))
        assert box_infeasible(G, h, lb, ub) is want, f"trial {trial}"
        seen[want] += 1
    assert min(seen.values()) > 30  # both answers were exercised
    G, h = np.ones((1, n)), np.array([-1.0])
    assert not box_infeasible(G, h, np.full(n, -np.inf), np.full(n, np.inf))
    assert not box_infeasible(np.full((1, n), np.nan), h, -np.ones(n), np.ones(n))
    assert not box_infeasible(np.zeros((0, n)), np.zeros(0), -np.ones(n), np.ones(n))


def test_compiled_soft_rows_equal_box_infeasible_on_the_softened_rows():
    """The compiled pass (``_cascade_kernels.soft_rows``) counts the rows with weight > 0
    and h < 0 and calls one out of reach exactly when ``box_infeasible`` does on them, on
    random rows near the boundary, with zero weights, infinite bounds and NaN entries."""
    from kssf_qp.controllers import _cascade_kernels as ck
    from kssf_qp.controllers.cascade import INFEASIBLE_MARGIN, box_infeasible

    rng = np.random.default_rng(37)
    n, seen = 7, {True: 0, False: 0}
    for trial in range(400):
        m = int(rng.integers(1, 12))
        lb, ub = -rng.uniform(0.0, 2.0, n), rng.uniform(0.0, 2.0, n)
        if trial % 7 == 0:
            lb[int(rng.integers(n))] = -np.inf
        G = rng.standard_normal((m, n))
        G[rng.random((m, n)) < 0.2] = 0.0
        if trial % 11 == 0:
            G[int(rng.integers(m)), int(rng.integers(n))] = np.nan
        with np.errstate(invalid="ignore"):  # 0 * inf and NaN rows
            least = np.minimum(G * lb, G * ub).sum(axis=1)
        h = np.where(np.isfinite(least), least, -1.0) + rng.uniform(-0.3, 0.3, m)
        w = np.where(rng.random(m) < 0.8, 1e4, 0.0)
        soft = (w > 0.0) & (h < 0.0)
        k, out = ck.soft_rows(G, h, w, lb, ub, INFEASIBLE_MARGIN)
        want = box_infeasible(G[soft], h[soft], lb, ub)
        assert (k, out) == (int(soft.sum()), want), f"trial {trial}"
        seen[want] += 1
    assert min(seen.values()) > 50


@pytest.mark.parametrize("use_numba", [True, False])
def test_skipping_the_certain_failure_gives_the_same_command(use_numba, monkeypatch):
    """With a row no command in the box meets, the cascade goes straight to the slack
    level; the command equals that of the cascade that first tries the rows as they are
    (its level 1 fails, then the same slack level), on random problems."""
    import kssf_qp.controllers.cascade as cascade_mod

    rng = np.random.default_rng(36)
    n, compared = 7, 0
    for trial in range(30):
        levels, lb, ub, c = _problem(rng, n)
        G, h = c.G.copy(), c.h.copy()
        i = int(rng.integers(len(h)))
        least = np.minimum(G[i] * lb, G[i] * ub).sum()
        h[i] = least - rng.uniform(0.01, 0.5)  # row i: out of the box's reach
        c = Constraint(G, h, np.full(len(h), 1e4))
        out = []
        for skip in (True, False):
            if not skip:  # every softened row reported within reach
                monkeypatch.setattr(cascade_mod.Cascade, "_soft_rows", lambda self, G, h, w, lb, ub:
                                    (int(((w > 0.0) & (h < 0.0)).sum()), False))
            cas = Cascade(levels, n, "proxsuite", SolverSettings(eps_abs=1e-9, max_iter=2000),
                          1e-9, use_numba=use_numba)
            calls = []
            levels_of = cas._levels
            cas._levels = lambda *a, _f=levels_of, _c=calls: _c.append(1) or _f(*a)
            res = cas.solve(None, lb, ub, c)
            # the levels run once on the softened rows; trying first adds the failed run
            assert len(calls) == (1 if skip else 2), f"trial {trial}: {len(calls)} runs"
            out.append((None if res.qdot is None else np.asarray(res.qdot), cas.last_slack))
            monkeypatch.undo()
        (a, sa), (b, sb) = out
        assert (a is None) == (b is None), f"trial {trial}"
        assert sa > 0.0 and sa == sb, f"trial {trial}"
        if a is not None:
            np.testing.assert_array_equal(a, b, err_msg=f"trial {trial}")
            compared += 1
    assert compared >= 20
