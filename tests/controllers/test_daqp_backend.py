"""The DAQP level solver's data packing (``backends/_daqp_kernels.py``) and its solves."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers.backends import SolverSettings, _daqp_c
from kssf_qp.controllers.backends._daqp_kernels import INF, _pack_bounds, pack_bounds
from kssf_qp.controllers.backends.daqp_backend import DaqpLevelSolver

from .fakes import LOAD_PROBE_HEAD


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


def test_direct_path_is_chosen_exactly_for_verified_versions():
    import importlib.metadata
    import sys

    from kssf_qp._jit import enabled
    from kssf_qp.controllers.backends import _daqp_c

    verified = importlib.metadata.version("daqp") in _daqp_c.VERIFIED_VERSIONS
    assert _daqp_c.bound() == (verified and enabled() and sys.byteorder == "little")
    assert _daqp_c.available() == _daqp_c.bound()  # (its self-check passes where bound)
    assert DaqpLevelSolver(7, 6, True, SolverSettings()).direct == _daqp_c.available()


def test_a_settings_struct_of_another_size_is_not_bound():
    """The layout check: a library whose ``daqp_default_settings`` writes past the 136
    bytes this module knows is refused (a later release with more settings)."""
    import ctypes

    class Lib:
        def __init__(self, extra):
            self.extra = extra

        def daqp_default_settings(self, ref):
            buf = ref._obj
            ctypes.memset(ctypes.addressof(buf), 0, ctypes.sizeof(_daqp_c._Settings))
            head = _daqp_c._Settings.from_buffer(buf)
            head.primal_tol, head.iter_limit = 1e-6, 1000
            if self.extra:
                ctypes.memset(ctypes.addressof(buf) + ctypes.sizeof(head), 0, self.extra)

    assert _daqp_c._settings_fit(Lib(0))
    assert not _daqp_c._settings_fit(Lib(8))


def test_a_failed_self_check_falls_back_to_daqp_solve(monkeypatch):
    monkeypatch.setattr(_daqp_c, "_CHECKED", [False])
    assert not _daqp_c.available()
    s = DaqpLevelSolver(3, 1, True, SolverSettings())
    assert not s.direct
    res = s.solve(np.eye(3), np.ones(3), np.ones((1, 3)), np.full(1, -np.inf), np.ones(1),
                  -np.ones(3), np.ones(3))
    assert res.ok and np.allclose(res.x, -np.ones(3) * 1.0, atol=1e-6)


def test_inconsistent_shapes_are_refused_before_daqp_reads_them():
    s = DaqpLevelSolver(3, 2, True, SolverSettings())
    H, g, lb, ub = np.eye(3), np.zeros(3), -np.ones(3), np.ones(3)
    l2, u2 = np.full(2, -np.inf), np.ones(2)
    for args in [(H, g, np.ones((2, 4)), l2, u2, lb, ub),      # rows of another width
                 (H, g, np.ones((2, 3)), l2[:1], u2, lb, ub),   # bounds of another count
                 (H, g[:2], np.ones((2, 3)), l2, u2, lb, ub),
                 (np.eye(4), g, None, None, None, lb, ub),
                 (H, g, None, None, None, lb[:2], ub)]:
        res = s.solve(*args)
        assert not res.ok and res.status == "QP data of inconsistent shapes"
    assert s.solve(H, g, np.ones((2, 3)), l2, u2, lb, ub).ok


def _random_level(rng, trial):
    """A level QP of the kinds hqp sends: 3-14 variables, 0-24 rows, a box or not,
    positive definite or singular up to 1e-9, feasible or not."""
    n = int(rng.integers(3, 15))
    m = int(rng.integers(0, 25))
    if trial % 3 == 0:
        B = rng.normal(size=(n, max(n - 3, 1)))
        H = B @ B.T + 1e-9 * np.eye(n)
    else:
        B = rng.normal(size=(n + 2, n))
        H = B.T @ B + 1e-3 * np.eye(n)
    g, C = rng.normal(size=n), rng.normal(size=(m, n))
    u = rng.normal(size=m) - (3.0 if trial % 7 == 0 else 0.3)  # some infeasible with the box
    l = np.full(m, -np.inf)
    if m:
        l[0] = u[0] - 0.5
    lb, ub = -rng.uniform(0.05, 2, n), rng.uniform(0.05, 2, n)
    return H, g, (C if m else None), (l if m else None), (u if m else None), lb, ub


def test_direct_and_cython_paths_give_the_same_bits():
    """The compiled call of DAQP's C entry point against ``daqp.solve`` on the same
    problems: the same exit (ok / failed), iterations and solution, bit for bit."""
    from kssf_qp.controllers.backends import _daqp_c

    if not _daqp_c.available():  # the other branch of the test above holds then
        assert DaqpLevelSolver(7, 6, True, SolverSettings()).direct is False
        return
    rng = np.random.default_rng(11)
    outcomes = set()
    for trial in range(300):
        H, g, C, l, u, lb, ub = _random_level(rng, trial)
        n = len(g)
        box = trial % 4 != 1
        fast = DaqpLevelSolver(n, 0, box, SolverSettings())
        slow = DaqpLevelSolver(n, 0, box, SolverSettings())
        slow.direct = False
        a = fast.solve(H, g, C, l, u, lb, ub)
        b = slow.solve(H, g, C, l, u, lb, ub)
        assert (a.ok, a.status, a.iterations) == (b.ok, b.status, b.iterations), trial
        if a.ok:
            np.testing.assert_array_equal(a.x, b.x)
        outcomes.add((a.ok, C is None, box))
    assert (True, False, True) in outcomes and (False, False, True) in outcomes
    assert (True, True, True) in outcomes and (True, False, False) in outcomes


_LOAD_PROBE = LOAD_PROBE_HEAD + r"""
from kssf_qp.bench import tick as bt
from kssf_qp.robot import RobotModel

robot = RobotModel.from_name("baxter")
ctrl = bt._controller("hqp", "baxter_full", robot, "proxsuite", True, True, "daqp")
q = np.array(robot.q_neutral, dtype=float)  # writable, as every later q
late, first, outs = run_loop(ctrl, robot, bt._box_sources("baxter_full"), q,
                             int(sys.argv[1]))
print(json.dumps({"late": late, "rows_ticks": sum(int(o.constraint_rows > 0) for o in outs),
                  "direct_loaded": first.get(
                      "kssf_qp.controllers.backends._daqp_c.solve_packed", 0)}))
"""


@pytest.mark.skipif(not _daqp_c.available(), reason="DAQP's C entry point is not bound here")
def test_no_compiled_call_is_first_loaded_inside_the_loop():
    """A controller run in a loop of its own (no simulator warm-up) loads every compiled
    kernel it uses by the end of its first tick: in the bench's Baxter scene DAQP is first
    needed about 100 ticks in, and loading its compiled call then took 5 ms, more than a
    period; the level solver now loads it when it is built. Run in a fresh process, so
    that nothing this test session loaded before counts."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _LOAD_PROBE, "160"], capture_output=True,
                         text=True, timeout=600, check=True)  # fmt: skip
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["direct_loaded"] >= 1
    assert got["rows_ticks"] == 160
    assert got["late"] == {}
