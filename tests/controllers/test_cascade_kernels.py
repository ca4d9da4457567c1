"""The numba cascade kernels (``_cascade_kernels.py``) against the numpy reference path of
``hqp.Cascade`` and independent numpy formulas."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers import _cascade_kernels as ck
from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.hqp import Cascade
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


def test_null_update_spans_the_smallest_singular_directions():
    """Projector ``N N^T`` equals the one from numpy's SVD; ``A N = 0`` at full rank."""
    rng = np.random.default_rng(14)
    for trial in range(30):
        n = int(rng.integers(3, 15))
        r = int(rng.integers(1, n))
        A = rng.standard_normal((r, n))
        if trial % 3 == 0:  # rank deficient: a repeated row
            A[-1] = A[0]
        N0 = np.zeros((n, 0))
        N1 = ck.null_update(A, N0, n - r)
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
        N2 = ck.null_update(A2, N1, d2)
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

    def rows(self, ctx):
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
