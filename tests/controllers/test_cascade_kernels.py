"""The numba cascade kernels (``_cascade_kernels.py``) against the numpy reference path of
``cascade.Cascade`` and independent numpy formulas."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers import _cascade_kernels as ck
from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.cascade import Cascade, null_space_svd
from kssf_qp.controllers.stops import StopReason
from kssf_qp.controllers.tasks import Task, TaskRows


def test_level_objective_matches_numpy():
    rng = np.random.default_rng(11)
    for trial in range(20):
        n, r, m = int(rng.integers(2, 15)), int(rng.integers(0, 13)), int(rng.integers(0, 3))
        A, b, w = rng.standard_normal((r, n)), rng.standard_normal(r), rng.uniform(0, 3, r)
        Ib, Iw = rng.standard_normal((m, n)), rng.uniform(0, 3, (m, n))
        lam = 1e-9
        H, g = np.full((n, n), np.nan), np.full(n, np.nan)
        ck.level_objective(lam, A, b, w, Ib, Iw, H, g)
        H_ref = lam * np.eye(n) + (A.T * w) @ A + np.diag(Iw.sum(axis=0))
        g_ref = -(A.T * w) @ b - (Iw * Ib).sum(axis=0)
        err = max(np.abs(H - H_ref).max(), np.abs(g - g_ref).max())
        assert err < 1e-12, f"trial {trial} n={n} r={r} m={m}: err {err}"


def test_project_matches_numpy():
    rng = np.random.default_rng(12)
    for trial in range(20):
        n, d = int(rng.integers(2, 15)), 0
        d = int(rng.integers(1, n + 1))
        M = rng.standard_normal((n, n))
        H, g, x = M @ M.T, rng.standard_normal(n), rng.standard_normal(n)
        N = np.linalg.qr(rng.standard_normal((n, d)))[0]
        Hz, gz = np.empty((d, d)), np.empty(d)
        ck.project(H, g, x, np.ascontiguousarray(N), Hz, gz)
        err = max(np.abs(Hz - N.T @ H @ N).max(), np.abs(gz - N.T @ (H @ x + g)).max())
        assert err < 1e-11, f"trial {trial} n={n} d={d}: err {err}"


def _ref_cascade(n=5):
    return Cascade([[_RandomTask(np.eye(n), np.zeros(n))]], n, "proxsuite", SolverSettings(),
                   1e-9, use_numba=False)


def test_shortcut_matches_reference_accept_and_reject():
    """Same accept/reject decision and minimiser as ``Cascade._shortcut`` (Cholesky
    pivot test, then the constraint test), with and without a constraint matrix."""
    rng = np.random.default_rng(13)
    n_acc = n_rej = 0
    for trial in range(200):
        d = int(rng.integers(1, 10))
        M = rng.standard_normal((d, d))
        H = M @ M.T + rng.choice([1e-14, 1e-3, 1.0]) * np.eye(d)
        g = rng.standard_normal(d)
        x_true = np.linalg.solve(H, -g)
        width = rng.choice([0.1, 1.0, 100.0])
        if rng.random() < 0.5:
            C = rng.standard_normal((int(rng.integers(1, 8)), d))
            y = C @ x_true
            C_arg = C
        else:
            C, y, C_arg = None, x_true, np.zeros((0, d))
        lo = y - rng.uniform(-0.1, 1.0, y.shape) * width
        hi = y + rng.uniform(-0.1, 1.0, y.shape) * width
        ref = _ref_cascade()._shortcut(H, g, C, lo, hi)
        x = np.empty(d)
        ok = ck.shortcut(H, g, C_arg, lo, hi, x)
        cond = np.linalg.cond(H)
        if cond > 1e10:  # pivot test at its threshold: LU vs Cholesky round-off, skip
            continue
        assert ok == (ref is not None), (f"trial {trial}: kernel {ok}, reference "
                                         f"{ref is not None}, cond {cond:.2e}")
        if ok:
            n_acc += 1
            assert np.allclose(x, ref, rtol=1e-8, atol=1e-10), f"trial {trial}: {x} vs {ref}"
        else:
            n_rej += 1
    assert n_acc > 20 and n_rej > 20, (n_acc, n_rej)


def test_shortcut_rejects_indefinite_and_nan():
    H = np.diag([1.0, -1.0])
    x = np.empty(2)
    assert not ck.shortcut(H, np.zeros(2), np.zeros((0, 2)), -np.ones(2), np.ones(2), x)
    H = np.eye(2)
    assert not ck.shortcut(H, np.array([np.nan, 0.0]), np.zeros((0, 2)), -np.ones(2),
                           np.ones(2), x)
    assert not ck.shortcut(np.diag([1.0, 1e-13]), np.zeros(2), np.zeros((0, 2)), -np.ones(2),
                           np.ones(2), x)  # pivot ratio 3e-7 < 1e-6: ill conditioned


def test_null_space_svd_spans_the_smallest_singular_directions():
    """Projector ``N N^T`` equals the one from numpy's SVD; ``A N = 0`` at full rank."""
    rng = np.random.default_rng(14)
    for trial in range(30):
        n = int(rng.integers(3, 15))
        r = int(rng.integers(1, n))
        A = rng.standard_normal((r, n))
        if trial % 3 == 0:  # rank deficient: a repeated row
            A[-1] = A[0]
        N0 = np.zeros((n, 0))
        N1 = null_space_svd(A, N0, n - r)
        Vt = np.linalg.svd(A, full_matrices=True)[2]
        Z = Vt[n - (n - r):].T
        err = np.abs(N1 @ N1.T - Z @ Z.T).max()
        assert err < 1e-9, f"trial {trial} n={n} r={r}: projector err {err}"
        if trial % 3:
            assert np.abs(A @ N1).max() < 1e-10, f"trial {trial}: A N != 0"
        # second level: inside N1
        r2 = int(rng.integers(1, n - r + 1))
        A2 = rng.standard_normal((r2, n))
        d2 = max(n - r - r2, 0)
        N2 = null_space_svd(A2, N1, d2)
        Vt2 = np.linalg.svd(A2 @ N1, full_matrices=True)[2]
        N2_ref = N1 @ Vt2[Vt2.shape[0] - d2:].T
        err = np.abs(N2 @ N2.T - N2_ref @ N2_ref.T).max()
        assert err < 1e-9, f"trial {trial} level 2: projector err {err}"


class _RandomTask(Task):
    def __init__(self, A, b, weight=1.0, identity=False):
        self.A, self.b = A, b
        self.n_rows = A.shape[0]
        self.weight = weight
        self.identity_jacobian = identity
        self.w = np.full(self.n_rows, weight)

    def rows(self, tick):
        return TaskRows(self.A, self.b, self.w)


@pytest.mark.parametrize("shortcut", [True, False])
def test_cascade_numba_equals_numpy_reference(shortcut):
    """Whole cascades (3 levels, identity tasks, tight and loose boxes so both the
    shortcut and the solver are used) give the same qdot on both paths."""
    rng = np.random.default_rng(15)
    n = 7
    for trial in range(25):
        q_t = rng.standard_normal(n)
        levels = [[_RandomTask(rng.standard_normal((3, n)), rng.standard_normal(3))],
                  [_RandomTask(rng.standard_normal((2, n)), rng.standard_normal(2), 0.5)],
                  [_RandomTask(np.eye(n), q_t, 2.0, identity=True),
                   _RandomTask(np.eye(n), np.zeros(n), 0.1, identity=True)]]
        half = rng.choice([0.05, 0.5, 100.0])
        lb, ub = -half * rng.uniform(0.2, 1.0, n), half * rng.uniform(0.2, 1.0, n)
        out = []
        for use in (True, False):
            c = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9, shortcut,
                        use_numba=use)
            out.append(c.solve(None, lb, ub))
        a, b = out
        assert (a.qdot is None) == (b.qdot is None), f"trial {trial}: {a.reason} {b.reason}"
        if a.qdot is not None:
            err = np.abs(a.qdot - b.qdot).max()
            assert err < 1e-6, f"trial {trial} half {half}: numba {a.qdot} numpy {b.qdot}"
            assert len(a.level_x) == len(b.level_x) == 3


def _random_pose(rng):
    from kssf_qp.world.rotation import exp_so3

    T = np.eye(4)
    T[:3, :3] = exp_so3(rng.standard_normal(3) * rng.choice([1e-3, 1.0, 3.0]))
    T[:3, 3] = rng.standard_normal(3)
    return T


def test_pose_error6_matches_pose_error():
    """The compiled pose error equals ``pose_error.pose_error`` at random poses, tiny
    errors and half-turns (all four branches of Shepperd's method)."""
    from kssf_qp.controllers.pose_error import pose_error

    rng = np.random.default_rng(21)
    e = np.empty(6)
    for trial in range(300):
        T = _random_pose(rng)
        Td = _random_pose(rng) if trial % 3 else T.copy()
        if trial % 7 == 0:  # a half-turn about a random axis
            from kssf_qp.world.rotation import exp_so3

            ax = rng.standard_normal(3)
            Td[:3, :3] = exp_so3(np.pi * ax / np.linalg.norm(ax)) @ T[:3, :3]
        ck.pose_error6(Td, T, e)
        ref = pose_error(Td, T).error
        assert np.abs(e - ref).max() < 1e-14, f"trial {trial}: {e} vs {ref}"


def test_box_bounds_matches_limits():
    from kssf_qp.controllers.limits import PositionLimit, VelocityLimit, intersect

    rng = np.random.default_rng(22)
    for trial in range(50):
        n = int(rng.integers(1, 15))
        qmin = -rng.uniform(0.5, 3.0, n)
        qmax = rng.uniform(0.5, 3.0, n)
        vel = VelocityLimit(rng.uniform(0.5, 2.0, n), rng.uniform(0.2, 1.0))
        pos = PositionLimit(qmin, qmax, 0.01, rng.uniform(0.1, 1.0), 0.004)
        q = rng.uniform(qmin - 0.1, qmax + 0.1)
        lb, ub = np.full(n, np.nan), np.full(n, np.nan)
        ck.box_bounds(q, vel.box.lower, vel.box.upper, pos.lo, pos.hi, pos.k, lb, ub)
        ref = intersect(vel.compute(q), pos.compute(q))
        assert np.array_equal(lb, ref.lower) and np.array_equal(ub, ref.upper), trial


class _Kin:
    """Minimal kinematics for the compiled task rows: two arms, P control points."""

    def __init__(self, rng, n, P):
        self.T = {a: _random_pose(rng) for a in ("l", "r")}
        self.J = {a: rng.standard_normal((6, n)) for a in ("l", "r")}
        self.cp_jacobians = rng.standard_normal((P, 3, n))
        self.ee_poses = np.array([self.T[a] for a in ("l", "r")])
        self.ee_jacobians = np.array([self.J[a] for a in ("l", "r")])

    def ee_pose(self, a):
        return self.T[a]

    def ee_jacobian(self, a):
        return self.J[a]


_NO_COMPILED = pytest.mark.skipif(
    __import__("kssf_qp.controllers.cascade", fromlist=["_ck"])._ck is None,
    reason="compiled cascade disabled (KSSF_QP_NO_NUMBA=1)")


@_NO_COMPILED
@pytest.mark.parametrize("relaxed", [False, True])
def test_compiled_task_rows_equal_task_rows(relaxed):
    """``fill_rows`` gives every built-in task exactly the rows of its ``Task.rows``, and
    the compiled cascade with them equals the numpy reference cascade."""
    from kssf_qp.controllers.cascade import Cascade
    from kssf_qp.controllers.tasks import (
        CartesianRepulsionTask,
        DampingTask,
        EEPoseTask,
        JointRepulsionTask,
        PostureTask,
        make_tick,
    )

    rng = np.random.default_rng(23 + relaxed)
    n, P = 14, 4
    for trial in range(10):
        kin = _Kin(rng, n, P)
        gain = rng.uniform(0.5, 20.0, 6)
        tick = make_tick(
            kin, ("l", "r"), rng.standard_normal(n),
            ref_pose={a: _random_pose(rng) for a in ("l", "r")},
            ref_twist={a: rng.standard_normal(6) for a in ("l", "r")},
            m={"l": float(rng.uniform(0, 1)) if relaxed else 1.0, "r": 1.0},
            dp0=rng.standard_normal((P, 3)), qdot0=rng.standard_normal(n))
        levels = [[EEPoseTask("l", gain, 2.0), EEPoseTask("r", gain, 1.0)],
                  [CartesianRepulsionTask(P, n, 0.3, 0.5)],
                  [JointRepulsionTask(n, 1.5), PostureTask(rng.standard_normal(n), 2.0, 0.1),
                   DampingTask(n, 0.01)]]
        lb, ub = -rng.uniform(0.05, 3.0, n), rng.uniform(0.05, 3.0, n)
        fast = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9, True, use_numba=True,
                       arms=["l", "r"])
        res = fast.solve(tick, lb, ub)
        p = fast._prog
        for i, t in enumerate(t for lv in fast.levels for t in lv):
            A, b, w = t.rows(tick)
            k, s = p.level[i], p.slot[i]
            if t.identity_jacobian:
                assert np.allclose(p.Ib[k, s], b, rtol=0, atol=1e-14), (trial, t.name)
                assert np.array_equal(p.Iw[k, s], w), (trial, t.name)
            else:
                r = t.n_rows
                assert np.array_equal(p.A[k, s:s + r], A), (trial, t.name)
                assert np.abs(p.b[k, s:s + r] - b).max() < 1e-13, (trial, t.name)
                assert np.array_equal(p.w[k, s:s + r], w), (trial, t.name)
        ref = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9, True,
                      use_numba=False).solve(tick, lb, ub)
        assert res.qdot is not None and ref.qdot is not None, (res.reason, ref.reason)
        err = np.abs(res.qdot - ref.qdot).max()
        assert err < 1e-6, f"trial {trial}: compiled {res.qdot} numpy {ref.qdot}"
        for a, b in zip(res.level_x, ref.level_x, strict=True):
            assert np.abs(a - b).max() < 1e-6, trial


@_NO_COMPILED
def test_nonfinite_rows_fail_the_cascade():
    """A NaN in a task's data ends the compiled cascade with a reason, no NaN qdot."""
    from kssf_qp.controllers.cascade import Cascade

    n = 7
    task = _RandomTask(np.eye(3, n), np.array([0.0, np.nan, 0.0]))
    c = Cascade([[task]], n, "proxsuite", SolverSettings(), 1e-9, use_numba=True)
    res = c.solve(None, -np.ones(n), np.ones(n))
    assert res.qdot is None and res.reason.reason is StopReason.NONFINITE_TASK_DATA
    assert res.reason.message == "non-finite task data on level 1"


@pytest.mark.parametrize("use_numba", [True, False])
@pytest.mark.parametrize("level", [0, 1, 2])
@pytest.mark.parametrize("rows", [False, True])
def test_nonfinite_task_data_stops_on_both_paths(use_numba, level, rows):
    """A NaN in a task's rows on any level, with or without general rows, ends the
    cascade with NONFINITE_TASK_DATA naming that level, on the compiled path and on the
    numpy reference alike (which once sent it to the solver, raised in the SVD, or
    counted it as a degraded level)."""
    from kssf_qp.controllers.cascade import Cascade
    from kssf_qp.controllers.limits import Constraint

    n = 7
    rng = np.random.default_rng(3)
    levels = []
    for k in range(3):
        b = rng.standard_normal(2)
        if k == level:
            b[1] = np.nan
        levels.append([_RandomTask(rng.standard_normal((2, n)), b)])
    c = Cascade(levels, n, "proxsuite", SolverSettings(), 1e-9, use_numba=use_numba)
    cons = Constraint(np.eye(1, n), np.array([0.5]), np.zeros(1)) if rows else None
    res = c.solve(None, -np.ones(n), np.ones(n), cons)
    assert res.qdot is None and res.reason.reason is StopReason.NONFINITE_TASK_DATA
    assert res.reason.message == f"non-finite task data on level {level + 1}"


def test_null_basis_spans_the_svd_null_space_and_follows_prev():
    """``null_basis`` (Householder QR + alignment) spans the same subspace as the SVD
    reference ``cascade.null_space_svd`` (equal projectors), is orthonormal, annihilates ``A N``,
    returns ``prev`` itself when ``prev`` already spans the subspace, and stays close to
    it when the rows move a little (continuity)."""
    rng = np.random.default_rng(31)
    for trial in range(60):
        n = int(rng.integers(3, 15))
        d = n if trial % 2 else int(rng.integers(2, n + 1))
        N = np.zeros((n, 0)) if d == n else np.linalg.qr(rng.standard_normal((n, d)))[0]
        r = int(rng.integers(1, d))
        A = rng.standard_normal((r, n))
        if trial % 5 == 0 and r > 1:  # rank drop: a repeated row
            A[-1] = A[0]
        dn = d - r
        ref = null_space_svd(A, N, dn)
        out = np.full((n, dn), np.nan)
        ck.null_basis(A, np.ascontiguousarray(N), dn, np.zeros((n, dn)), out)
        assert np.abs(out.T @ out - np.eye(dn)).max() < 1e-12, trial
        assert np.abs(A @ out).max() < 1e-12, trial
        if d < n:
            assert np.abs(out - N @ (N.T @ out)).max() < 1e-12, trial  # inside range(N)
        if trial % 5 or r == 1:  # full row rank: the subspace is unique
            assert np.abs(out @ out.T - ref @ ref.T).max() < 1e-10, trial
        # alignment: prev spanning the subspace comes back unchanged (up to round-off)
        prev = out @ np.linalg.qr(rng.standard_normal((dn, dn)))[0]
        again = np.empty((n, dn))
        ck.null_basis(A, np.ascontiguousarray(N), dn, prev, again)
        assert np.abs(again - prev).max() < 1e-10, trial
        # continuity: a small change of the rows moves the aligned basis little
        A2 = A + 1e-6 * rng.standard_normal(A.shape)
        near = np.empty((n, dn))
        ck.null_basis(A2, np.ascontiguousarray(N), dn, prev, near)
        if trial % 5 or r == 1:
            assert np.abs(near - prev).max() < 1e-4, trial


@pytest.mark.parametrize("d", [1, 2])
def test_small_qp_matches_proxsuite_and_kkt(d):
    """``small_qp`` (exact active-set enumeration, d <= 2) against dense ProxQP on random
    feasible QPs: the same minimiser, the constraints hold, and no feasible point in a
    random sample has a lower objective. Includes thin feasible slivers around z = 0."""
    from proxsuite import proxqp

    rng = np.random.default_rng(40 + d)
    n_active = 0
    for trial in range(300):
        m = int(rng.integers(1, 15))
        M = rng.standard_normal((d, d))
        H = M @ M.T + 0.1 * np.eye(d)
        g = rng.standard_normal(d) * rng.choice([0.1, 1.0, 10.0])
        N = rng.standard_normal((m, d))
        lo, hi = -rng.uniform(0.0, 1.0, m), rng.uniform(0.0, 1.0, m)
        if trial % 3 == 0:  # sliver: most rows tight at 0 on one side, widened by 1e-7
            tight = rng.random(m) < 0.7
            lo[tight & (rng.random(m) < 0.5)] = -1e-7
            hi[tight] = np.minimum(hi[tight], 1e-7)
        z = np.full(d, np.nan)
        assert ck.small_qp(H, g, N, lo, hi, z), trial  # z = 0 is feasible: must succeed
        y = N @ z
        assert np.all(y >= lo - 1e-11) and np.all(y <= hi + 1e-11), trial
        f = 0.5 * z @ H @ z + g @ z
        qp = proxqp.dense.QP(d, 0, m)
        qp.settings.eps_abs = 1e-9
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = 300
        qp.settings.max_iter_in = 50
        qp.init(H, g, None, None, N, lo, hi)
        qp.solve()
        if qp.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED:
            zr = qp.results.x
            fr = 0.5 * zr @ H @ zr + g @ zr
            assert f <= fr + 1e-7, f"trial {trial}: small_qp f {f} > proxsuite f {fr}"
        n_active += int(np.any(np.isclose(y, lo, atol=1e-9) | np.isclose(y, hi, atol=1e-9)))
        # no sampled feasible point beats it
        S = z + rng.standard_normal((2000, d)) * rng.choice([1e-6, 1e-3, 0.1])
        ok = np.all((S @ N.T >= lo) & (S @ N.T <= hi), axis=1)
        fs = 0.5 * np.einsum("ki,ij,kj->k", S[ok], H, S[ok]) + S[ok] @ g
        assert fs.size == 0 or fs.min() >= f - 1e-10 * (1.0 + abs(f)), trial
    assert n_active > 100  # the constrained cases were exercised


def test_small_qp_python_and_compiled_are_one_algorithm():
    """The numpy path's ``_small_qp.small_qp`` (plain Python) and the compiled kernel
    return the same decision and the same z, bit for bit up to rounding, on random
    thin QPs (the sliver case included)."""
    from kssf_qp.controllers import _small_qp

    rng = np.random.default_rng(47)
    for trial in range(300):
        d, m = int(rng.integers(1, 3)), int(rng.integers(1, 12))
        M = rng.standard_normal((d, d))
        H = M @ M.T + 0.1 * np.eye(d)
        g = rng.standard_normal(d)
        N = rng.standard_normal((m, d))
        lo, hi = -rng.uniform(0.0, 1.0, m), rng.uniform(0.0, 1.0, m)
        if trial % 3 == 0:
            lo += rng.uniform(0.0, 1.2, m)  # sometimes infeasible
        zp, zc = np.full(d, np.nan), np.full(d, np.nan)
        okp = _small_qp.small_qp(H, g, N, lo, hi, zp)
        okc = ck.small_qp(H, g, N, lo, hi, zc)
        assert okp == okc, trial
        if okp:
            np.testing.assert_allclose(zp, zc, rtol=0, atol=1e-12, err_msg=str(trial))


class _NoSolve:
    """A level solver that must not be called."""

    def solve(self, *a, **k):  # pragma: no cover - the failure case
        raise AssertionError("a thin level went to the QP solver")


@pytest.mark.parametrize("rows", [False, True])
def test_numpy_path_solves_thin_levels_exactly_like_the_compiled_one(rows):
    """Random cascades whose level 2 has d = 1 or 2 free variables and a box the level's
    unconstrained minimiser violates: the numpy path solves it with ``small_qp`` (its
    level solvers are replaced by ones that fail if called), and equals the compiled
    path to round-off, with and without general rows."""
    rng = np.random.default_rng(48 + rows)
    n = 7
    hit = 0
    for trial in range(40):
        d = int(rng.integers(1, 3))
        levels = [[_RandomTask(rng.standard_normal((n - d, n)), rng.standard_normal(n - d))],
                  [_RandomTask(np.eye(n), 3.0 * rng.standard_normal(n), 1.0, identity=True)]]
        lb, ub = -rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 1.5, n)
        cons = None
        if rows:
            from kssf_qp.controllers.limits import Constraint

            G = rng.standard_normal((3, n))
            cons = Constraint(G, np.abs(rng.standard_normal(3)) + 0.5, np.zeros(3))
        out = {}
        for use in (True, False):
            c = Cascade(levels, n, "proxsuite", SolverSettings(eps_abs=1e-10), 1e-9, True,
                        use_numba=use)
            if not use:
                c.solvers[1:] = [_NoSolve()] * (len(c.solvers) - 1)
                c.row_solvers[1:] = [_NoSolve()] * (len(c.row_solvers) - 1)
            out[use] = c.solve(None, lb, ub, constraint=cons)
        a, b = out[True], out[False]
        if a.qdot is None:  # level 1 itself infeasible under the rows: both fail
            assert b.qdot is None, trial
            continue
        x1 = a.level_x[0]
        hit += int(np.any(np.isclose(a.qdot, lb) | np.isclose(a.qdot, ub))
                   and np.abs(a.qdot - x1).max() > 1e-6)
        np.testing.assert_allclose(b.qdot, a.qdot, rtol=0, atol=1e-9, err_msg=str(trial))
    assert hit >= 10, hit  # level 2 met its box in most trials


def test_program_layout_sections_tile_the_arrays():
    """The declared tables (``_cascade_layout``) give contiguous sections of the declared
    sizes that tile each array exactly; the header holds the dimensions and boundaries;
    the named views alias their arrays at those boundaries."""
    from kssf_qp.controllers import _cascade_layout as L

    rng = np.random.default_rng(49)
    for _ in range(20):
        n, K, T, R, M = (int(v) for v in rng.integers(1, 9, 5))
        V = max(n, 6)
        lay = L.layout(n, K, T, R, M, V)
        ints, flts, buf = lay.allocate()
        assert ints[:6].tolist() == [n, K, T, R, M, V]
        for table, arr, base, hb in ((L.INTS, ints, L.HEADER, L.H_INTS),
                                     (L.FLTS, flts, 0, L.H_FLTS), (L.BUF, buf, 0, L.H_BUF)):
            bounds = ints[hb:hb + len(table) + 1] - (base if table is L.INTS else 0)
            sizes = [int(np.prod(lay.shapes[name])) for name, _ in table]
            assert bounds.tolist() == np.concatenate(([0], np.cumsum(sizes))).tolist()
            assert base + bounds[-1] == arr.size
        assert lay.shapes["work"] == (3 * n * n + 5 * n,)
        v = lay.views(ints, flts, buf)
        v["z"][:] = 7.0
        assert np.all(buf[-n:] == 7.0) and np.count_nonzero(buf) == n
        v["info"][0] = 3
        assert ints[-1] == 3
        ow = ints[L.H_WORK:L.HEADER]
        v["x"][:] = 1.0
        work = buf[ints[L.H_BUF + L.B_WORK]:ints[L.H_BUF + L.B_WORK + 1]]
        assert np.all(work[ow[L.W_X]:ow[L.W_X + 1]] == 1.0)
