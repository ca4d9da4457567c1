"""``hqp``: task-priority QP controller; the safety field as repulsive tasks, m as a
relaxation weight, hard joint limits at every level.

Decision variable: ``qdot`` (n,) [rad/s]. Levels k = 1..K (highest first) each hold
tasks ``w_t |A_t qdot - b_t|^2`` (``tasks/``). Level k solves

    min_qdot  sum_{t in k} w_t |A_t qdot - b_t|^2 + lam |qdot|^2
    s.t.      A_j qdot = A_j qdot*_{k-1}       for every task row j of levels < k
              lb <= qdot <= ub                 (velocity and position limits, ``limits/``)

with ``qdot*_{k-1}`` the previous level's solution: each level keeps every higher
level's task values at their optimum, so a lower level can never degrade a higher one.
The equalities are eliminated rather than handed to the solver: ``qdot = qdot*_{k-1} +
N_{k-1} z`` with ``N_{k-1}`` (n, d_{k-1}) an orthonormal basis of the null space of all
higher rows (built level by level, ``N_k = N_{k-1} null(A_k N_{k-1})`` from an SVD, with
the nominal dimension ``d_k = max(d_{k-1} - r_k, 0)``, conservative at singularities),
so the level QP in ``z`` has only the inequality rows ``lb - qdot* <= N z <= ub - qdot*``.
(Exact equalities next to an active box make a degenerate feasible set on which ProxQP
reports false infeasibility; the elimination also keeps higher levels exact to
round-off.) Once ``d_k = 0`` the lower levels are fully determined and skipped.
``lam`` (``regularization``, default 1e-9) keeps the Hessians positive definite. The box
``[lb, ub]`` intersects ``|qdot| <= s qdot_max`` with ``g (q_min + margin - q)/dt <= qdot
<= g (q_max - margin - q)/dt``; it is never empty (``limits/box.py``), and the returned
``qdot`` is clipped into it (removing solver tolerance), so with Euler integration at the
period the joints never leave their limits.

The relaxation weight m (one per arm, figs. 9-10) enters through the end-effector rows'
targets. Let ``qdot_e`` be the *evasion-only* solution: the same cascade and limits
with every ee_pose task removed. The EE task of an arm with relaxation m becomes

    J_arm qdot -> m (xdot_ref + K_e e) + (1 - m) J_arm qdot_e

* m = 1: the plain EE task on a level above every repulsion task (enforced by the
  config): the EE task strictly dominates;
* m = 0: the EE target is the EE motion of the evasion-only solution, which that
  solution attains, so the cascade returns ``qdot_e`` (when the lower levels have a
  unique optimum, e.g. with joint-space repulsion, posture or damping): the EE task
  is dropped and the robot only evades;
* in between: the target moves continuously with m.

With joint-space repulsion on level 2, limits inactive and full-rank J,
``qdot_e = qdot0`` and level 2 gives ``qdot0 + J^+ (m v + (1-m) J qdot0 - J qdot0)
= m J^+ v + (I - m J^+ J) qdot0`` -- eq. 13 exactly, for every m (tested). The
evasion-only pass is solved only on ticks where some arm has m < 1.

QP objects are created once per level with fixed sizes and reused (``backends/``):
``update`` + warm start. Two numerical safeguards, both documented trade-offs:

* shortcut (``HqpConfig.shortcut``, default on): when a level's Hessian is well
  conditioned and its unconstrained minimiser satisfies the level's constraints, that
  minimiser is the QP solution (KKT with zero multipliers) and the solver is skipped;
* levels k >= 2 see their inequality rows widened by 1e-7 rad/s (the final clip into
  the box removes it): at a box vertex the exact set is degenerate and ProxQP stalls.
  If a level k >= 2 still fails, it keeps the higher levels' solution (``z = 0``:
  feasible, optimal for every higher level; counted in ``HqpController.degraded_levels``)
  instead of stopping the robot. A failure of level 1 -- no command satisfying the
  hard limits was found -- is a protective stop.
"""

from __future__ import annotations

import os
import time
from typing import Any, NamedTuple

import numpy as np

from kssf_qp.controllers.backends import SolverSettings, make_level_solver
from kssf_qp.controllers.base import ControlInput, ControlOutput, input_q
from kssf_qp.controllers.config import HqpConfig, TaskSpec
from kssf_qp.controllers.evasion import Evasion
from kssf_qp.controllers.failsafe import FailSafe
from kssf_qp.controllers.limits import PositionLimit, VelocityLimit, intersect
from kssf_qp.controllers.references import EEReferences
from kssf_qp.controllers.relaxation import Relaxation
from kssf_qp.controllers.tasks import (
    CartesianRepulsionTask,
    DampingTask,
    EEPoseTask,
    JointRepulsionTask,
    PostureTask,
    Task,
    TickContext,
)
from kssf_qp.errors import ConfigError

try:
    if os.environ.get("KSSF_QP_NO_NUMBA") == "1":
        raise ImportError("numba disabled by KSSF_QP_NO_NUMBA=1")
    from kssf_qp.controllers import _cascade_kernels as _ck
except ImportError:  # pragma: no cover - numba is a dependency
    _ck = None


class CascadeResult(NamedTuple):
    """``qdot`` (n,) the lowest solved level's solution (None on failure);
    ``level_x``: per solved level its solution; ``reason``: failure text or None."""

    qdot: np.ndarray | None
    level_x: list[np.ndarray]
    reason: str | None


class _LevelBuffers(NamedTuple):
    """Work arrays of one level (numba path): general-task rows ``A`` (r, n), ``b``, ``w``
    (r,); ``A = I`` tasks' targets ``Ib`` and weights ``Iw`` (m, n); objective ``H``
    (n, n), ``g`` (n,); null-space QP ``Hz`` (d, d), ``gz`` (d,); shortcut solution ``z``."""

    A: np.ndarray
    b: np.ndarray
    w: np.ndarray
    Ib: np.ndarray
    Iw: np.ndarray
    H: np.ndarray
    g: np.ndarray
    Hz: np.ndarray
    gz: np.ndarray
    z: np.ndarray


class Cascade:
    """A fixed list of task levels with their persistent level solvers (null-space form).

    ``use_numba`` (default: when numba imports and ``KSSF_QP_NO_NUMBA`` is not 1) runs the
    per-level algebra in ``_cascade_kernels.py``; False selects the numpy reference."""

    def __init__(self, levels: list[list[Task]], n: int, backend: str,
                 settings: SolverSettings, regularization: float, shortcut: bool = True,
                 relax: float = 1e-7, use_numba: bool | None = None):
        levels = [lv for lv in levels if lv]
        self.shortcut = shortcut
        self.relax = relax
        self.degraded = 0
        self.n = n
        self.lam = regularization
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
        self.use_numba = _ck is not None if use_numba is None else (use_numba and _ck is not None)
        self._bufs = [self._level_buffers(k, lv) for k, lv in enumerate(self.levels)]
        self._ident = [[bool(getattr(t, "identity_jacobian", False)) for t in lv]
                       for lv in self.levels]
        self._noC = np.zeros((0, n))
        self._noN = np.zeros((n, 0))

    def _level_buffers(self, k: int, lv: list[Task]) -> _LevelBuffers:
        """Fixed-size work arrays of level k (own, writable, C-contiguous float64 so each
        kernel sees one type signature)."""
        n, d = self.n, self.dims[k]
        gen = [t for t in lv if not getattr(t, "identity_jacobian", False)]
        r = sum(t.n_rows for t in gen)
        m = len(lv) - len(gen)
        return _LevelBuffers(np.zeros((r, n)), np.zeros(r), np.zeros(r), np.zeros((m, n)),
                             np.zeros((m, n)), np.zeros((n, n)), np.zeros(n),
                             np.zeros((d, d)), np.zeros(d), np.zeros(d))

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

    def solve(self, ctx: TickContext, lb: np.ndarray, ub: np.ndarray) -> CascadeResult:
        """Solve the cascade for the tick ``ctx`` and the box ``lb <= qdot <= ub`` (n,)."""
        if self.use_numba:
            return self._solve_numba(ctx, lb, ub)
        return self._solve_numpy(ctx, lb, ub)

    def _solve_numba(self, ctx: TickContext, lb: np.ndarray, ub: np.ndarray) -> CascadeResult:
        """:meth:`_solve_numpy` with the per-level algebra in ``_cascade_kernels``."""
        x = None
        N = self._noN
        xs = []
        self.degraded = 0
        last = len(self.levels) - 1
        for k, lv in enumerate(self.levels):
            bf = self._bufs[k]
            off = 0
            m = 0
            for t, ident in zip(lv, self._ident[k], strict=True):
                A, b, w = t.rows(ctx)
                if ident:
                    bf.Ib[m] = b
                    bf.Iw[m] = w
                    m += 1
                else:
                    r = t.n_rows
                    bf.A[off:off + r] = A
                    bf.b[off:off + r] = b
                    bf.w[off:off + r] = w
                    off += r
            H, g = bf.H, bf.g
            _ck.level_objective(self.lam, bf.A, bf.b, bf.w, bf.Ib, bf.Iw, H, g)
            if k == 0:
                if self.shortcut and _ck.shortcut(H, g, self._noC, lb, ub, bf.z):
                    x0 = bf.z
                else:
                    res = self.solvers[0].solve(H, g, None, None, None, lb, ub)
                    if not res.ok:
                        return CascadeResult(None, xs, f"solver: level 1 {res.status}")
                    x0 = res.x
                x = np.minimum(np.maximum(x0, lb), ub)
            else:
                Hz, gz = bf.Hz, bf.gz
                _ck.project(H, g, x, N, Hz, gz)
                lo, hi = lb - x, ub - x
                if self.shortcut and _ck.shortcut(Hz, gz, N, lo, hi, bf.z):
                    z = bf.z
                else:
                    res = self.solvers[k].solve(Hz, gz, N, lo - self.relax, hi + self.relax,
                                                None, None)
                    if res.ok:
                        z = res.x
                    else:  # keep the higher levels' solution: feasible, optimal for them
                        z = np.zeros(N.shape[1])
                        self.degraded += 1
                x = np.minimum(np.maximum(x + N @ z, lb), ub)
            xs.append(x)
            if k < last:  # a next level exists, so this one has no A = I task
                N = _ck.null_update(bf.A, N, self.dims[k + 1])
        return CascadeResult(x, xs, None)

    def _solve_numpy(self, ctx: TickContext, lb: np.ndarray, ub: np.ndarray) -> CascadeResult:
        """The readable reference implementation (``KSSF_QP_NO_NUMBA=1``)."""
        x = None
        N = None  # (n, d) null-space basis of all higher rows
        xs = []
        self.degraded = 0
        for k, lv in enumerate(self.levels):
            H = self._lamI.copy()
            g = np.zeros(self.n)
            A_rows = []
            for t in lv:
                A, b, w = t.rows(ctx)
                Aw = A.T * w
                H += Aw @ A
                g -= Aw @ b
                A_rows.append(A)
            if k == 0:
                x0 = self._shortcut(H, g, None, lb, ub) if self.shortcut else None
                if x0 is None:
                    res = self.solvers[0].solve(H, g, None, None, None, lb, ub)
                    if not res.ok:
                        return CascadeResult(None, xs, f"solver: level 1 {res.status}")
                    x0 = res.x
                x = np.clip(x0, lb, ub)
            else:
                Hz = N.T @ H @ N
                gz = N.T @ (H @ x + g)
                lo, hi = lb - x, ub - x
                z = self._shortcut(Hz, gz, N, lo, hi) if self.shortcut else None
                if z is None:
                    res = self.solvers[k].solve(Hz, gz, N, lo - self.relax, hi + self.relax,
                                                None, None)
                    if res.ok:
                        z = res.x
                    else:  # keep the higher levels' solution: feasible, optimal for them
                        z = np.zeros(N.shape[1])
                        self.degraded += 1
                x = np.clip(x + N @ z, lb, ub)
            xs.append(x)
            if k + 1 < len(self.levels):
                A_k = np.concatenate(A_rows, axis=0) if len(A_rows) > 1 else A_rows[0]
                M = A_k if N is None else A_k @ N
                d_next = self.dims[k + 1]
                Vt = np.linalg.svd(M, full_matrices=True)[2]
                Z = Vt[Vt.shape[0] - d_next:].T  # (d, d_next) smallest singular directions
                N = Z if N is None else N @ Z
        return CascadeResult(x, xs, None)


class HqpController:
    """Task-priority cascade of proxsuite (or qpsolvers) QPs; see the module docstring."""

    name = "hqp"
    has_relaxation = True

    def __init__(self, robot: Any, config: HqpConfig | None = None, bank_factory=None):
        self.robot = robot
        self.cfg = cfg = config or HqpConfig()
        self.arms = [a.name for a in robot.arms]
        self.n = n = int(robot.n)
        self.failsafe = FailSafe(cfg.failsafe, cfg.period_s)
        kw = {} if bank_factory is None else {"bank_factory": bank_factory}
        self.evasion = Evasion(robot, cfg.evasion, **kw)
        rc = cfg.relaxation
        self.relaxation = Relaxation(rc.delta, rc.eps, rc.enabled)
        self.refs = EEReferences(self.arms, cfg.recovery, cfg.period_s)
        self.vel_limit = VelocityLimit(robot.qdot_max, cfg.velocity_scale)
        self.pos_limit = PositionLimit(robot.q_min, robot.q_max, cfg.position_margin,
                                       cfg.position_gain, cfg.period_s)
        settings = SolverSettings(eps_abs=cfg.eps_abs, max_iter=cfg.max_iter)
        levels = [[t for j, spec in enumerate(lv) for t in self._build_tasks(spec, i, j)]
                  for i, lv in enumerate(cfg.levels)]
        self.ee_tasks = [t for lv in levels for t in lv if isinstance(t, EEPoseTask)]
        self.cascade = Cascade(levels, n, cfg.backend, settings, cfg.regularization,
                               cfg.shortcut)
        no_ee = [[t for t in lv if not isinstance(t, EEPoseTask)] for lv in levels]
        self.evasion_cascade = (Cascade(no_ee, n, cfg.backend, settings, cfg.regularization,
                                        cfg.shortcut)
                                if self.ee_tasks and any(no_ee) else None)
        self._qdot_prev = np.zeros(n)
        self.last_cascade: CascadeResult | None = None
        self.degraded_levels = 0  # lower-level solves that fell back to z = 0 since reset

    def _build_tasks(self, spec: TaskSpec, i: int, j: int) -> list[Task]:
        path = f"levels[{i}][{j}]"
        n = self.n
        if spec.type == "ee_pose":
            arms = spec.arms or tuple(self.arms)
            for a in arms:
                if a not in self.arms:
                    raise ConfigError(f"{path}.arms", f"unknown arm {a!r}; arms: "
                                      f"{', '.join(self.arms)}")
            return [EEPoseTask(a, np.asarray(self.cfg.ee_gain), spec.weight) for a in arms]
        if spec.type == "posture":
            if spec.target == "neutral":
                target = np.asarray(self.robot.q_neutral, dtype=float)
            else:
                target = np.asarray(spec.target, dtype=float)
                if target.shape != (n,):
                    raise ConfigError(f"{path}.target",
                                      f"must have {n} joint values, got {target.shape[0]}")
            return [PostureTask(target, spec.gain, spec.weight)]
        if spec.type == "damping":
            return [DampingTask(n, spec.weight)]
        if spec.type == "repulsion_joint":
            return [JointRepulsionTask(n, spec.weight)]
        return [CartesianRepulsionTask(len(self.robot.control_points), n, spec.gain,
                                       spec.weight)]

    def reset(self, q0: np.ndarray) -> None:
        self.failsafe.reset()
        self.refs.reset()
        self._qdot_prev = np.zeros(self.n)
        self.degraded_levels = 0

    def _stop(self, inp: ControlInput, reason: str, t0: float, **kw) -> ControlOutput:
        self._qdot_prev = np.zeros(self.n)
        return self.failsafe.stop(inp.t, reason, self.n, self.arms, t0, **kw)

    def bounds(self, q: np.ndarray):
        """The tick's box on qdot (``limits/``)."""
        return intersect(self.vel_limit.compute(q), self.pos_limit.compute(q))

    def step(self, inp: ControlInput) -> ControlOutput:
        t0 = time.perf_counter()
        kin = inp.kin
        screened = self.failsafe.screen_sources(inp.t, inp.sources)
        if screened.reason is not None:
            return self._stop(inp, screened.reason, t0)
        q = input_q(inp)
        if not (np.isfinite(q).all() and np.isfinite(kin.cp_positions).all()):
            return self._stop(inp, "non-finite kinematics", t0)
        ev = self.evasion.compute(kin, screened.sources, screened.stacked)
        if not ev.finite:
            return self._stop(inp, "non-finite evasion", t0)
        m = {a: self.relaxation(ev.sf[a]) for a in self.arms}
        refs = self.refs.compute(kin, inp.targets, m, self._qdot_prev)
        if refs.reason is not None:
            return self._stop(inp, refs.reason, t0, m=m, sf=ev.sf, dp0=ev.dp0)
        box = self.bounds(q)
        ctx = TickContext(kin=kin, q=q, ee_ref=refs.pose, ee_ref_twist=refs.twist, m=m,
                          dp0=ev.dp0, qdot0=ev.qdot0)
        if self.evasion_cascade is not None and min(m.values()) < 1.0:
            e = self.evasion_cascade.solve(ctx, box.lower, box.upper)
            if e.qdot is None:
                return self._stop(inp, f"evasion-only {e.reason}", t0, m=m, sf=ev.sf, dp0=ev.dp0)
            self.degraded_levels += self.evasion_cascade.degraded
            ctx.ee_blend = {a: kin.ee_jacobian(a) @ e.qdot for a in self.arms}
        res = self.cascade.solve(ctx, box.lower, box.upper)
        self.degraded_levels += self.cascade.degraded
        self.last_cascade = res
        if res.qdot is None:
            return self._stop(inp, res.reason or "solver", t0, m=m, sf=ev.sf, dp0=ev.dp0)
        qdot = np.clip(res.qdot, box.lower, box.upper)
        out = self.failsafe.finish(inp.t, qdot, inp.tick_elapsed_s, t0, self.arms, m=m,
                                   sf=ev.sf, dp0=ev.dp0, ee_ref=refs.pose)
        self._qdot_prev = out.qdot
        return out
