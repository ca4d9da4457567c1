"""The task-priority cascade of hqp: levels of least-squares tasks solved in strict
priority, each in the null space of the levels above, under a box and general rows.

Decision variable: ``qdot`` (n,) [rad/s]. Levels k = 1..K (highest first) each hold
tasks ``w_t |A_t qdot - b_t|^2`` (``tasks/``). Level k solves

    min_qdot  sum_{t in k} w_t |A_t qdot - b_t|^2 + lam |qdot|^2
    s.t.      A_j qdot = A_j qdot*_{k-1}       for every task row j of levels < k
              lb <= qdot <= ub                 (the box, ``limits/``)
              G qdot <= h                      (general rows, ``limits/constraint.py``)

with ``qdot*_{k-1}`` the previous level's solution: each level keeps every higher
level's task values at their optimum, so a lower level can never degrade a higher one.
The equalities are eliminated rather than handed to the solver: ``qdot = qdot*_{k-1} +
N_{k-1} z`` with ``N_{k-1}`` (n, d_{k-1}) an orthonormal basis of the null space of all
higher rows (built level by level, ``N_k = N_{k-1} null(A_k N_{k-1})``, with the
nominal dimension ``d_k = max(d_{k-1} - r_k, 0)``, conservative at singularities; the
compiled path takes the null space from a Householder QR and turns the basis toward
the last tick's, ``_cascade_kernels.null_basis``, the numpy path from an SVD), so the
level QP in ``z`` has only the inequality rows ``lb - qdot* <= N z <= ub - qdot*`` (and
``G N z <= h - G qdot*``). (Exact equalities next to an active box make a degenerate
feasible set on which ProxQP reports false infeasibility; the elimination also keeps
higher levels exact to round-off.) Once ``d_k = 0`` the lower levels are fully
determined and skipped. ``lam`` (``regularization``, default 1e-9) keeps the Hessians
positive definite. Each level's solution is clipped into the box (removing solver
tolerance).

QP objects are created once per level with fixed sizes and reused (``backends/``):
``update`` + warm start. Two numerical safeguards, both documented trade-offs:

* shortcut (``shortcut``, default on): when a level's Hessian is well conditioned and
  its unconstrained minimiser satisfies the level's constraints, that minimiser is the
  QP solution (KKT with zero multipliers) and the solver is skipped; a level k >= 2
  with d <= 2 free variables whose unconstrained minimiser is not feasible is solved
  exactly by enumerating its active sets (``_cascade_kernels.small_qp``: the interior,
  every constraint line, every vertex of two lines; the feasible candidate of least
  cost; ``_small_qp.py``, one implementation that the compiled path compiles and the
  numpy path runs). Such levels are tiny (Baxter's level
  2 has d = 2, Panda's d = 1) and their feasible sets, next to a box vertex, are thin
  slivers on which ProxQP can run into its iteration cap (up to 10,200 iterations,
  60 ms, then a failure) -- ``shortcut: false`` sends every level to the solver;
* levels k >= 2 see their inequality rows widened by ``relax`` (1e-7 rad/s; the clip
  into the box removes it): at a box vertex the exact set is degenerate and ProxQP
  stalls. If a level k >= 2 still fails, it keeps the higher levels' solution (``z =
  0``: feasible, optimal for every higher level; counted in :attr:`Cascade.degraded`)
  instead of failing the tick. A failure of level 1 -- no command satisfying the hard
  limits was found -- is the cascade's failure (a protective stop for the controller).

Two implementations of one algorithm: the compiled path (``_cascade_kernels.run_levels``,
one call per tick, back to Python only for a solver call) and the numpy reference
(``KSSF_QP_NO_NUMBA=1`` or ``use_numba=False``), tested equal on random cascades.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers._cascade_layout import layout
from kssf_qp.controllers._small_qp import small_qp
from kssf_qp.controllers.backends import SolverSettings, make_level_solver
from kssf_qp.controllers.limits import Constraint
from kssf_qp.controllers.stops import Stop, StopReason
from kssf_qp.controllers.tasks import CODE_CART_REP, Task, Tick, make_tick

_ck = kernels("kssf_qp.controllers._cascade_kernels")

def null_space_svd(A: np.ndarray, N: np.ndarray | None, d_next: int) -> np.ndarray:
    """``N @ Z`` (n, d_next), ``Z`` the ``d_next`` right singular directions of ``A N`` with
    the smallest singular values (full SVD): an orthonormal basis of the part of
    ``range(N)`` that ``A`` (r, n) annihilates (nominal dimension; conservative at a rank
    drop). ``N`` None or of 0 columns stands for the identity."""
    ident = N is None or N.shape[1] == 0
    M = A if ident else A @ N
    Vt = np.linalg.svd(M, full_matrices=True)[2]
    Z = Vt[Vt.shape[0] - d_next:].T  # (d, d_next)
    return Z if ident else N @ Z


class CascadeResult(NamedTuple):
    """``qdot`` (n,) the lowest solved level's solution (None on failure);
    ``level_x``: per solved level its solution (a list, or a (K, n) array on the compiled
    path: index and iterate it alike); ``reason``: why it failed (a
    :class:`~kssf_qp.controllers.stops.Stop`: ``SOLVER`` for a level or the slack level
    the solver did not solve, ``NONFINITE_TASK_DATA``, ``OTHER`` for rows that do not fit
    the kinematics), None on success."""

    qdot: np.ndarray | None
    level_x: Sequence[np.ndarray]
    reason: Stop | None


class _Program:
    """The compiled form of a cascade (numba path): a task table and work buffers.

    Task t: ``level``, ``code`` (``Task.kernel_code``), ``arm``, ``slot`` (first row in
    the level's general rows, or the index among its ``A = I`` tasks), ``nrows``,
    ``weight``, ``gain``, ``vec`` (``Task.kernel_params``). Buffers: ``A`` (K, R, n),
    ``b``/``w`` (K, R), ``Ib``/``Iw`` (K, M, n); ``H`` (n, n), ``g`` (n,); per level
    ``Hz[k]`` (d, d), ``gz[k]`` (d,), ``N[k]`` (n, d); ``Nprev`` (K, n*n) each level's basis
    of the last tick; ``lo``/``hi``/``x``/``z`` (n,); ``xs`` (K, n). All are views into the
    three flat arrays ``ints``, ``flts``, ``buf`` the kernel takes, laid out by the tables
    of ``_cascade_layout``.
    """

    def __init__(self, levels: list[list[Task]], dims: list[int], n: int, arms: list[str]):
        K = len(levels)
        tasks = [(k, t) for k, lv in enumerate(levels) for t in lv]
        T = len(tasks)
        rows, ident = [0] * K, [0] * K
        for k, t in tasks:
            if t.identity_jacobian:
                ident[k] += 1
            else:
                rows[k] += t.n_rows
        R, M, V = max([*rows, 1]), max([*ident, 1]), max(n, 6)
        # everything the kernel reads lives in three flat arrays (``ints``, ``flts``, ``buf``):
        # each array argument costs dispatch time; their sections are declared once in
        # ``_cascade_layout`` and the attributes below are named views into them
        lay = layout(n, K, T, R, M, V)
        self.ints, self.flts, self.buf = lay.allocate()
        v = lay.views(self.ints, self.flts, self.buf)
        self.tint = v["tint"]  # level, code, arm, slot, rows per task
        self.levint = v["levint"]  # rows, identity tasks, dims per level
        self.info = v["info"]
        self.par = v["par"]  # lam, relax, shortcut (set by Cascade)
        self.tflt = v["tflt"]  # weight, gain per task
        self.vec = v["tvec"]
        self.A, self.b, self.w, self.Ib, self.Iw = v["A"], v["b"], v["w"], v["Ib"], v["Iw"]
        self.work = v["work"]  # H, g, Hz, gz, N, lo, hi, x (_cascade_layout.WORK)
        self.Nprev = v["Nprev"]  # last tick's null-space bases
        self.xs, self.z = v["xs"], v["z"]
        self.level, self.code, self.arm, self.slot, self.nrows = (self.tint[:, j]
                                                                  for j in range(5))
        self.weight, self.gain = self.tflt[:, 0], self.tflt[:, 1]
        self.lev_rows, self.lev_ident, self.dims = self.levint
        self.python: list[tuple[int, Task]] = []  # tasks whose rows come from Task.rows
        rows, ident = [0] * K, [0] * K
        for i, (k, t) in enumerate(tasks):
            self.level[i], self.code[i], self.nrows[i] = k, t.kernel_code, t.n_rows
            self.weight[i] = t.weight
            if t.identity_jacobian:
                self.slot[i] = ident[k]
                ident[k] += 1
            else:
                self.slot[i] = rows[k]
                rows[k] += t.n_rows
            if t.kernel_code == 0:
                self.python.append((i, t))
            else:
                a, gain, vec = t.kernel_params(arms, n)
                self.arm[i], self.gain[i] = a, gain
                self.vec[i, :len(vec)] = vec
        self.lev_rows[:], self.lev_ident[:], self.dims[:] = rows, ident, dims
        self.ident_flag = [bool(t.identity_jacobian) for _, t in tasks]
        #: rows of the Cartesian repulsion tasks (3 per control point): the tick's cp_J
        #: must match, else the kernel would read past it
        self.cart_rows = sorted({t.n_rows for _, t in tasks if t.kernel_code == CODE_CART_REP})
        self.H, self.g = v["H"], v["g"]
        self.lo, self.hi, self.x = v["lo"], v["hi"], v["x"]
        self.Hz = [v["Hz"][:d * d].reshape(d, d) for d in dims]  # per level
        self.gz = [v["gz"][:d] for d in dims]
        self.N = [v["N"][:n * d].reshape(n, d) for d in dims]

    def fill_python_rows(self, tick: Tick) -> None:
        for i, t in self.python:
            k, s = self.level[i], self.slot[i]
            A, b, w = t.rows(tick)
            if self.ident_flag[i]:
                self.Ib[k, s], self.Iw[k, s] = b, w
            else:
                r = t.n_rows
                self.A[k, s:s + r], self.b[k, s:s + r], self.w[k, s:s + r] = A, b, w


#: How far [row units] a row must lie outside the box's reach for :func:`box_infeasible`
#: to call it infeasible (well above the solvers' primal tolerance: a row it calls
#: infeasible, no solver meets either)
INFEASIBLE_MARGIN = 1e-6


def box_infeasible(G: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    """True if some row ``G_i qdot <= h_i`` holds for no ``qdot`` in the box ``lb <= qdot
    <= ub`` on its own: its least value over the box, ``sum_j min(G_ij lb_j, G_ij ub_j)``,
    exceeds ``h_i`` by more than :data:`INFEASIBLE_MARGIN`. A sufficient test (rows that
    are feasible alone may still conflict); False where it cannot tell (non-finite)."""
    if not G.size:
        return False
    with np.errstate(invalid="ignore"):
        least = np.minimum(G * lb, G * ub).sum(axis=1)
    return bool(np.any(least > h + INFEASIBLE_MARGIN))


class Cascade:
    """A fixed list of task levels with their persistent level solvers (null-space form).

    ``use_numba`` (default: when numba imports and ``KSSF_QP_NO_NUMBA`` is not 1) runs the
    whole cascade in the compiled kernels of ``_cascade_kernels.py`` (task rows, level
    objectives, shortcuts, null-space updates in one call; back to Python only for a
    solver call); False selects the numpy reference. ``arms``: the robot's arm names
    (EE tasks index them)."""

    def __init__(self, levels: list[list[Task]], n: int, backend: str,
                 settings: SolverSettings, regularization: float, shortcut: bool = True,
                 relax: float = 1e-7, use_numba: bool | None = None,
                 arms: list[str] | None = None, row_backend: str = "daqp",
                 slack_mu: float = 1e-6, slack_tol: float = 1e-4):
        levels = [lv for lv in levels if lv]
        self.shortcut = shortcut
        self.relax = relax
        self.degraded = 0
        self.n = n
        self.lam = regularization
        self.arms = list(arms or [])
        self.levels: list[list[Task]] = []
        self.dims: list[int] = []  # free dimension of each kept level's variable z
        self.solvers = []
        d = n
        for k, lv in enumerate(levels):
            if d == 0:
                break
            self.levels.append(lv)
            self.dims.append(d)
            if k == 0:
                self.solvers.append(make_level_solver(backend, n, 0, True, settings))
            else:
                self.solvers.append(make_level_solver(backend, d, n, False, settings))
            d = max(d - sum(t.n_rows for t in lv), 0)
        self._lamI = regularization * np.eye(n)
        # levels that carry general rows (safety constraints) go to ``row_backend``: their
        # row count changes from tick to tick (see ``backends/daqp_backend.py``)
        self.row_backend = row_backend
        self.row_solvers = [make_level_solver(row_backend, n if k == 0 else d, 0, k == 0,
                                              settings) for k, d in enumerate(self.dims)]
        self.slack_solver = make_level_solver(row_backend, n, 0, True, settings)
        self.slack_mu = slack_mu
        self.slack_tol = slack_tol
        #: of the last solve: the largest slack the top level needed (0: every row held),
        #: the number of general rows
        self.last_slack = 0.0
        self.last_rows = 0
        self._cap = 0
        self._cz = self._lz = self._uz = np.zeros(0)
        self._slack_x: np.ndarray | None = None
        self.use_numba = _ck is not None if use_numba is None else (use_numba and _ck is not None)
        self._prog = _Program(self.levels, self.dims, n, self.arms) if self.use_numba else None
        if self._prog is not None:
            self._prog.par[:] = (regularization, relax, 1.0 if shortcut else 0.0)

    def reset(self) -> None:
        """Forget what carries over between ticks: the last tick's null-space bases (the
        compiled path aligns to them) and the level solvers' warm starts."""
        if self._prog is not None:
            self._prog.Nprev[:] = 0.0
        for s in self.solvers:
            reset = getattr(s, "reset", None)
            if reset is not None:
                reset()

    def _shortcut(self, H: np.ndarray, g: np.ndarray, C: np.ndarray | None,
                  lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
        """The unconstrained minimiser ``-H^{-1} g`` if H is well conditioned (Cholesky)
        and the minimiser satisfies ``lo <= C x <= hi`` (C = I if None): then it *is* the
        QP's solution (KKT with zero multipliers) and the solver is not called."""
        try:
            L = np.linalg.cholesky(H)
        except np.linalg.LinAlgError:
            return None
        d = np.diag(L)
        if d.min() <= 1e-6 * d.max():
            return None
        x = -np.linalg.solve(H, g)
        y = x if C is None else C @ x
        if np.all(y >= lo - 1e-12) and np.all(y <= hi + 1e-12):
            return x
        return None

    def solve(self, tick: Tick | None, lb: np.ndarray, ub: np.ndarray,
              constraint: Constraint | None = None) -> CascadeResult:
        """Solve the cascade for the tick ``tick`` (:class:`~kssf_qp.controllers.tasks.Tick`,
        read by the compiled row fillers and by ``Task.rows`` alike; None for tasks that
        read no kinematics), the box ``lb <= qdot <= ub`` (n,) and the general rows
        ``constraint`` (``G qdot <= h``, on every level; None or 0 rows: none).

        With rows that ``qdot = 0`` violates, the levels are tried on the rows as they are;
        if level 1 finds no command, the top level finds the least violation
        (:meth:`slack_stage`, reported in :attr:`last_slack`) and the levels run on the
        softened rows."""
        self.last_slack = 0.0
        self.last_rows = 0
        self._slack_x = None
        if constraint is None or not constraint.m:
            return self._levels(tick, lb, ub, None, None)
        G = np.ascontiguousarray(constraint.G, dtype=float)
        h = np.asarray(constraint.h, dtype=float)
        if G.shape != (h.shape[0], self.n) or h.ndim != 1:
            return CascadeResult(None, [], Stop(
                StopReason.OTHER, f"general rows G {G.shape}, h {h.shape} do not fit "
                                  f"{self.n} joints"))
        self.last_rows = constraint.m
        n_soft, out_of_reach = self._soft_rows(G, h, constraint.slack_weight, lb, ub)
        if n_soft:
            # rows that qdot = 0 violates: try them as they are first (a command in the box
            # usually meets them); only if level 1 finds none, the slack level is needed. A
            # row that no command in the box meets on its own (its least value over the box
            # above h) makes level 1 fail for certain: then it is not tried.
            if not out_of_reach:
                res = self._levels(tick, lb, ub, G, h)
                if res.qdot is not None:
                    return res
            h = self.slack_stage(constraint, lb, ub)
            if h is None:
                return CascadeResult(None, [], Stop(StopReason.SOLVER, "slack level failed"))
        return self._levels(tick, lb, ub, G, h)

    def _soft_rows(self, G, h, w, lb, ub) -> tuple[int, bool]:
        """The number of rows that ``qdot = 0`` violates and that may be softened (weight
        > 0, h < 0), and whether one of them is out of the box's reach
        (:func:`box_infeasible`; one compiled pass on the numba path)."""
        if self.use_numba:
            return _ck.soft_rows(G, h, np.asarray(w, dtype=float), lb, ub, INFEASIBLE_MARGIN)
        soft = (w > 0.0) & (h < 0.0)
        return int(soft.sum()), box_infeasible(G[soft], h[soft], lb, ub)

    def _levels(self, tick, lb, ub, G, h) -> CascadeResult:
        if tick is None:
            tick = _EMPTY_TICK.get(self.n) or _empty_tick(self.n)
        if self.use_numba:
            return self._solve_numba(tick, lb, ub, G, h)
        return self._solve_numpy(tick, lb, ub, G, h)

    def slack_stage(self, c: Constraint, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
        """The top level of a cascade with general rows: the least-violating command.

        Rows with ``slack_weight`` w > 0 that ``qdot = 0`` violates (h < 0) get a slack
        ``s >= 0``; ``min sum w s^2 + mu |qdot|^2  s.t.  G qdot <= h + E s, lb <= qdot <=
        ub`` gives the smallest violation any command in the box must accept (mu =
        ``slack_mu`` small: the slack dominates). Returns the bounds every level must then
        satisfy: ``h`` itself when no slack is needed (no violated row, or s = 0), else ``h
        + s* + slack_tol`` on the softened rows (the tolerance keeps the lower levels'
        feasible set from being a single point). None when the solve failed."""
        G, h, w = c
        soft = (w > 0.0) & (h < 0.0)
        self._slack_x = None
        if not soft.any():
            return np.asarray(h, dtype=float)
        n = self.n
        idx = np.flatnonzero(soft)
        mv = idx.size
        H = np.zeros((n + mv, n + mv))
        H[np.arange(n), np.arange(n)] = 2.0 * self.slack_mu
        H[n + np.arange(mv), n + np.arange(mv)] = 2.0 * w[idx]
        A = np.zeros((h.shape[0], n + mv))
        A[:, :n] = G
        A[idx, n + np.arange(mv)] = -1.0
        lo = np.concatenate((lb, np.zeros(mv)))
        hi = np.concatenate((ub, np.full(mv, np.inf)))
        res = self.slack_solver.solve(H, np.zeros(n + mv), A, np.full(h.shape[0], -np.inf),
                                      np.asarray(h, dtype=float), lo, hi)
        if not res.ok:
            return None
        sv = np.maximum(res.x[n:], 0.0)
        self._slack_x = np.clip(res.x[:n], lb, ub)
        heff = np.array(h, dtype=float)
        need = sv > 0.0
        if need.any():
            heff[idx[need]] += sv[need] + self.slack_tol
            # a slack below 1e-6 is the trade-off with mu |qdot|^2, not an infeasibility
            # (the row is still widened: it may be infeasible by that much)
            smax = float(sv.max())
            self.last_slack = smax if smax > 1e-6 else 0.0
        return heff

    def safe_command(self, c: Constraint, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
        """The command of the top level alone: the least-violating, smallest ``qdot`` in the
        box (the slack level's solution; with no row to soften, ``min |qdot|^2`` subject to
        the rows). What the controller sends when a task level with rows fails; None if
        this solve fails too."""
        if self._slack_x is not None:
            return self._slack_x
        n = self.n
        res = self.slack_solver.solve(2.0 * np.eye(n), np.zeros(n), c.G, _neg_inf(c.m),
                                      np.asarray(c.h, dtype=float), lb, ub)
        return np.clip(res.x, lb, ub) if res.ok else None

    def _row_buffers(self, M: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Work space for a null-space level with M general rows (grown as needed)."""
        if M > self._cap:
            self._cap = max(M, 2 * self._cap, 16)
            n = self.n
            self._cz = np.zeros((n + self._cap) * n)
            self._lz, self._uz = np.zeros(n + self._cap), np.zeros(n + self._cap)
        return self._cz, self._lz, self._uz

    def _solve_numba(self, tick: Tick, lb: np.ndarray, ub: np.ndarray,
                     G: np.ndarray | None = None, h: np.ndarray | None = None) -> CascadeResult:
        """:meth:`_solve_numpy` in one compiled call (``_cascade_kernels.run_levels``), back in
        Python only for a level that needs the solver."""
        p = self._prog
        ta = tick
        if p.cart_rows and [3 * ta.cp_J.shape[0]] != p.cart_rows:
            return CascadeResult(None, [], Stop(
                StopReason.OTHER, f"Cartesian repulsion has {p.cart_rows} rows, the "
                                  f"kinematics {ta.cp_J.shape[0]} control points"))
        if p.python:
            p.fill_python_rows(tick)
        self.degraded = 0
        n = self.n
        if G is None:
            G, h = _NO_ROWS.get(n) or _no_rows(n)
        M = G.shape[0]
        cz, lz, uz = self._row_buffers(M)
        k, resume = 0, False
        while True:
            st = _ck.run_levels(k, resume, p.ints, p.flts, p.buf, ta.q, ta.ee_T, ta.ee_J,
                                ta.ref_T, ta.ref_tw, ta.m, ta.cp_J, ta.dp0, ta.qdot0, lb, ub,
                                G, h, cz, lz, uz)
            if st == _ck.DONE:
                break
            k = int(p.info[0])
            if st == _ck.NONFINITE:
                return CascadeResult(None, p.xs[:k].copy(),
                                     Stop(StopReason.NONFINITE_TASK_DATA, f"on level {k + 1}"))
            if k == 0:
                if M:
                    res = self.row_solvers[0].solve(p.H, p.g, G, _neg_inf(M), h, lb, ub)
                else:
                    res = self.solvers[0].solve(p.H, p.g, None, None, None, lb, ub)
                if not res.ok:
                    return CascadeResult(None, [], _level1_failed(res.status))
                p.z[:n] = res.x
            else:
                d = self.dims[k]
                if M:
                    C = cz[:(n + M) * d].reshape(n + M, d)
                    res = self.row_solvers[k].solve(p.Hz[k], p.gz[k], C, lz[:n + M],
                                                    uz[:n + M], None, None)
                else:
                    res = self.solvers[k].solve(p.Hz[k], p.gz[k], p.N[k], p.lo, p.hi, None,
                                                None)
                if res.ok:
                    p.z[:d] = res.x
                else:  # keep the higher levels' solution: feasible, optimal for them
                    p.z[:d] = 0.0
                    self.degraded += 1
            resume = True
        xs = p.xs.copy()
        return CascadeResult(xs[-1], xs, None)

    def _solve_numpy(self, tick: Tick, lb: np.ndarray, ub: np.ndarray,
                     G: np.ndarray | None = None, h: np.ndarray | None = None) -> CascadeResult:
        """The readable reference implementation (``KSSF_QP_NO_NUMBA=1``); ``G``, ``h``:
        general rows ``G qdot <= h`` on every level (None: none)."""
        M = 0 if G is None else G.shape[0]
        x = None
        N = None  # (n, d) null-space basis of all higher rows
        xs = []
        self.degraded = 0
        for k, lv in enumerate(self.levels):
            H = self._lamI.copy()
            g = np.zeros(self.n)
            A_rows = []
            for t in lv:
                A, b, w = t.rows(tick)
                Aw = A.T * w
                H += Aw @ A
                g -= Aw @ b
                A_rows.append(A)
            if not (np.isfinite(H).all() and np.isfinite(g).all()):  # as run_levels checks
                return CascadeResult(None, xs,
                                     Stop(StopReason.NONFINITE_TASK_DATA, f"on level {k + 1}"))
            if k == 0:
                x0 = self._shortcut(H, g, None, lb, ub) if self.shortcut else None
                if x0 is not None and M and not np.all(G @ x0 <= h + 1e-12):
                    x0 = None
                if x0 is None and M:
                    res = self.row_solvers[0].solve(H, g, G, _neg_inf(M), h, lb, ub)
                    if not res.ok:
                        return CascadeResult(None, xs, _level1_failed(res.status))
                    x0 = res.x
                elif x0 is None:
                    res = self.solvers[0].solve(H, g, None, None, None, lb, ub)
                    if not res.ok:
                        return CascadeResult(None, xs, _level1_failed(res.status))
                    x0 = res.x
                x = np.clip(x0, lb, ub)
            else:
                Hz = N.T @ H @ N
                gz = N.T @ (H @ x + g)
                lo, hi = lb - x, ub - x
                C = N
                if M:  # the general rows in the level's variable: G N z <= h - G x
                    C = np.vstack((N, G @ N))
                    lo = np.concatenate((lo, _neg_inf(M)))
                    hi = np.concatenate((hi, h - G @ x))
                z = self._shortcut(Hz, gz, C, lo, hi) if self.shortcut else None
                if z is None:
                    lo, hi = lo - self.relax, hi + self.relax
                    d = N.shape[1]
                    if self.shortcut and d <= 2:  # exact, as on the compiled path
                        z = np.zeros(d)
                        if not small_qp(Hz, gz, np.ascontiguousarray(C), lo, hi, z):
                            z = None
                if z is None:
                    solver = self.row_solvers[k] if M else self.solvers[k]
                    res = solver.solve(Hz, gz, C, lo, hi, None, None)
                    if res.ok:
                        z = res.x
                    else:  # keep the higher levels' solution: feasible, optimal for them
                        z = np.zeros(N.shape[1])
                        self.degraded += 1
                x = np.clip(x + N @ z, lb, ub)
            xs.append(x)
            if k + 1 < len(self.levels):
                A_k = np.concatenate(A_rows, axis=0) if len(A_rows) > 1 else A_rows[0]
                N = null_space_svd(A_k, N, self.dims[k + 1])
        return CascadeResult(x, xs, None)


def _level1_failed(status: str) -> Stop:
    """The stop of a level 1 the solver did not solve (``"solver: level 1 <status>"``)."""
    return Stop(StopReason.SOLVER, f"level 1 {status}")


def _neg_inf(M: int) -> np.ndarray:
    return np.full(M, -np.inf)


def _no_rows(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``G`` (0, n), ``h`` (0,) for a tick without general rows."""
    _NO_ROWS[n] = (np.zeros((0, n)), np.zeros(0))
    return _NO_ROWS[n]


_NO_ROWS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _empty_tick(n: int) -> Tick:
    """The tick of a cascade whose tasks read no kinematics (generic tasks in tests)."""
    _EMPTY_TICK[n] = make_tick(None, (), np.zeros(n))
    return _EMPTY_TICK[n]


_EMPTY_TICK: dict[int, Tick] = {}


