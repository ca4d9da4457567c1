"""``hqp``: task-priority QP controller; the safety field as repulsive tasks, m as a
relaxation weight, hard joint limits and safety rows at every level.

A tick: the shared safety front end (``safety/front.py``: sources through the fail-safe,
finite q, evasion ``dp0``/``qdot0``, relaxation m, end-effector references), the box
``[lb, ub]`` and the safety rows ``G qdot <= h`` (``limits/``), then the priority cascade
of the configured task levels (``cascade.py``, whose docstring gives the levels'
problems and the solver safeguards). The box intersects ``|qdot| <= s qdot_max`` with
``g (q_min + margin - q)/dt <= qdot <= g (q_max - margin - q)/dt``; it is never empty
(``limits/box.py``), and the returned ``qdot`` is clipped into it, so with Euler
integration at the period the joints never leave their limits.

The relaxation weight m (one per arm, figs. 9-10) enters through the end-effector rows'
targets, as eq. 13 has it: there the EE velocity is ``J qdot = m v + (1 - m) J qdot0``
(``v = xdot_ref + K_e e``, ``qdot0 = sum_S k_v J_S^T dp0`` the evasive joint velocity,
``evasion.py``). The EE task of an arm with relaxation m is

    J_arm qdot -> m (xdot_ref + K_e e) + (1 - m) J_arm qdot0

* m = 1: the plain EE task on a level above every repulsion task (enforced by the
  config): the EE task strictly dominates;
* m = 0: the EE target is the EE motion the evasion asks for; with joint-space
  repulsion below, the cascade returns ``qdot0`` itself when it lies in the box, and
  otherwise the box-limited command whose EE motion is closest to ``J qdot0``, then as
  close to ``qdot0`` as that leaves: the EE task is dropped and the robot only evades;
* in between: the target moves continuously with m.

With joint-space repulsion on level 2, limits inactive on the command and full-rank J,
level 2 gives ``qdot0 + J^+ (m v + (1-m) J qdot0 - J qdot0) = m J^+ v + (I - m J^+ J)
qdot0`` -- eq. 13 exactly, for every m (tested). The blend uses the unclipped ``qdot0``,
as eq. 13 does: while relaxed ``qdot0`` is typically 1.5-2.5 x the speed limits (the
evasion gain is a velocity gain on 1/CSF), so blending toward the EE motion of a
box-limited evasion command would shorten the target and make the arm give way more
slowly than pinv. The box stays hard at every level.

A failure of the cascade's level 1 is a protective stop; with safety rows, a failed
task level sends the top level's least-violating command instead (else the last command
scaled into the box), counted in :attr:`HqpController.fallbacks`.

With ``escape.enabled``, the escape planner (``safety/escape.py``) may replace the
command by a whole-arm motion scored against the sources' predicted paths, where a fast
source is predicted to reach the robot under the command itself (``out.escape``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers._finite import rows_defined
from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.base import ControlInput, ControlOutput
from kssf_qp.controllers.cascade import Cascade, CascadeResult
from kssf_qp.controllers.config import HqpConfig, TaskSpec, task_class
from kssf_qp.controllers.limits import (
    Box,
    Constraint,
    ConstraintTick,
    PositionLimit,
    VelocityLimit,
    intersect,
    stack,
)
from kssf_qp.controllers.limits.distance import DistanceLimit
from kssf_qp.controllers.limits.registry import build_constraints
from kssf_qp.controllers.safety.escape import EscapePlanner
from kssf_qp.controllers.safety.evasion import Evasion
from kssf_qp.controllers.safety.failsafe import FailSafe
from kssf_qp.controllers.safety.front import SafetyFront
from kssf_qp.controllers.safety.references import EEReferences
from kssf_qp.controllers.safety.relaxation import Relaxation
from kssf_qp.controllers.stops import Stop, StopReason
from kssf_qp.controllers.tasks import CODE_CART_REP, EEPoseTask, Task, TaskBuild, TickBuffers

_ck = kernels("kssf_qp.controllers._cascade_kernels")

def _scaled_into(v: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """``s v`` with the largest ``s`` in [0, 1] that keeps it in ``[lb, ub]`` (when the box
    contains 0; else the box point nearest to it)."""
    s = 1.0
    for j in range(v.shape[0]):
        if v[j] > ub[j] >= 0.0:  # (a bound of 0 stops the whole command: s = 0)
            s = min(s, ub[j] / v[j])
        elif v[j] < lb[j] <= 0.0:
            s = min(s, lb[j] / v[j])
    return np.minimum(np.maximum(s * v, lb), ub)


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
        self.front = SafetyFront(self.failsafe, self.evasion, self.relaxation, self.refs,
                                 self.arms)
        self.vel_limit = VelocityLimit(robot.qdot_max, cfg.velocity_scale)
        self.pos_limit = PositionLimit(robot.q_min, robot.q_max, cfg.position_margin,
                                       cfg.position_gain, cfg.period_s)
        settings = SolverSettings(eps_abs=cfg.eps_abs, max_iter=cfg.max_iter)
        self._task_build = TaskBuild(robot, n, tuple(self.arms), np.asarray(cfg.ee_gain))
        levels = [[t for j, spec in enumerate(lv) for t in self._build_tasks(spec, i, j)]
                  for i, lv in enumerate(cfg.levels)]
        self.ee_tasks = [t for lv in levels for t in lv if isinstance(t, EEPoseTask)]
        self.cascade = Cascade(levels, n, cfg.backend, settings, cfg.regularization,
                               cfg.shortcut, arms=self.arms,
                               row_backend=cfg.constraints.solver)
        #: the hard safety rows (``limits/``, built from ``constraints:``)
        self.constraints = build_constraints(robot, cfg.constraints)
        self.fallbacks = 0  # ticks that sent the scaled last command (failed row solve)
        self.has_constraints = bool(self.constraints)
        self._qdot_prev = np.zeros(n)
        self._lb, self._ub = np.zeros(n), np.zeros(n)
        # the control points' Jacobians go into the tick only if a task reads them
        # (Cartesian repulsion, or a task whose rows come from Python)
        cp = any(t.kernel_code in (CODE_CART_REP, 0) for lv in levels for t in lv)
        self._ticks = TickBuffers(self.arms, n, cp_jacobians=cp)
        self.last_cascade: CascadeResult | None = None
        self.degraded_levels = 0  # lower-level solves that fell back to z = 0 since reset
        #: the escape planner (``safety/escape.py``), None unless ``escape.enabled``
        dc = cfg.constraints.distance
        react = (dc.d_i - dc.d_s) / dc.xi if dc.enabled else None  # the rows' horizon
        self.escape = (EscapePlanner(robot, cfg.escape, self.pos_limit.lo, self.pos_limit.hi,
                                     react)
                       if cfg.escape.enabled else None)
        # the distance rows pack the tick's box sources before the planner runs: it reads
        # their pack where they hold every kind it predicts, instead of packing them again
        self._packed_by = next((c for c in self.constraints if isinstance(c, DistanceLimit)
                                and self.escape is not None
                                and c.box_kinds >= self.escape.pack.kinds), None)

    def _build_tasks(self, spec: TaskSpec, i: int, j: int) -> list[Task]:
        """The tasks of level entry ``levels[i][j]`` (its type's class in ``TASK_TYPES``)."""
        path = f"levels[{i}][{j}]"
        cls = task_class(spec.type, f"{path}.type")
        return cls.from_spec(spec, self._task_build, path)

    def reset(self, q0: np.ndarray) -> None:
        self.failsafe.reset()
        self.cascade.reset()
        self.refs.reset()
        self.relaxation.reset()
        self._qdot_prev = np.zeros(self.n)
        self.degraded_levels = 0
        self.fallbacks = 0
        if self.escape is not None:
            self.escape.reset()

    def _stop(self, inp: ControlInput, reason: Stop | str, t0: float, **kw) -> ControlOutput:
        self._qdot_prev = np.zeros(self.n)
        return self.failsafe.stop(inp.t, reason, self.n, self.arms, t0, **kw)

    def bounds(self, q: np.ndarray) -> Box:
        """The tick's box on qdot (``limits/``; compiled into the controller's own buffers,
        valid until the next call, on the numba path)."""
        if _ck is None or not self.cascade.use_numba:
            return intersect(self.vel_limit.compute(q), self.pos_limit.compute(q))
        v, p = self.vel_limit.box, self.pos_limit
        _ck.box_bounds(q, v.lower, v.upper, p.lo, p.hi, p.k, self._lb, self._ub)
        return Box(self._lb, self._ub)

    def step(self, inp: ControlInput) -> ControlOutput:
        t0 = time.perf_counter()
        kin = inp.kin
        f = self.front(inp, self._qdot_prev)
        if f.reason is not None:
            return self._stop(inp, f.reason, t0, **SafetyFront.stop_fields(f))
        q, ev, m, refs = f.q, f.ev, f.m, f.refs
        lb, ub = self.bounds(q)
        tick = self._ticks.build(kin, q, refs.pose, refs.twist, m, ev.dp0, ev.qdot0)
        cons = None
        if self.constraints:
            cons = self.constraint_rows(kin, q, f.sources, f.stacked)
            if cons.m and not rows_defined(cons.G, cons.h):
                return self._stop(inp, Stop(StopReason.NONFINITE_CONSTRAINT_ROWS), t0, m=m,
                                  sf=ev.sf, dp0=ev.dp0)
        res = self.cascade.solve(tick, lb, ub, cons)
        self.degraded_levels += self.cascade.degraded
        self.last_cascade = res
        fallback = False
        if res.qdot is None:
            reason = res.reason or Stop(StopReason.SOLVER)
            if cons is None or not cons.m or reason.reason is not StopReason.SOLVER:
                return self._stop(inp, reason, t0, m=m, sf=ev.sf, dp0=ev.dp0)
            # a task level with safety rows failed (iteration budget, a degenerate active
            # set): the top level's own command (least violation, smallest qdot), else the
            # last command scaled into the box; counted, not a stop
            qdot = self.cascade.safe_command(cons, lb, ub)
            if qdot is None:
                qdot = _scaled_into(self._qdot_prev, lb, ub)
            fallback = True
        else:
            # (the compiled cascade returns qdot already clipped into the box)
            qdot = (res.qdot if self.cascade.use_numba
                    else np.minimum(np.maximum(res.qdot, lb), ub))
        escaped = False
        if self.escape is not None:  # a planned motion instead, where the command is hit
            by = self._packed_by
            e = self.escape.command(q, qdot, f.sources, f.stacked, lb, ub,
                                    self.cascade.last_slack > 0.0 or fallback,
                                    None if by is None else by.last_packed)
            if e is not None:
                qdot, escaped = e, True
        out = self.failsafe.finish(inp.t, qdot, inp.tick_elapsed_s, t0, self.arms, m=m,
                                   sf=ev.sf, dp0=ev.dp0, ee_ref=refs.pose)
        if cons is not None:
            out.constraint_rows = cons.m
            out.constraint_slack = self.cascade.last_slack
            out.fallback = fallback and not out.stopped
            self.fallbacks += out.fallback  # a tick that ended in a stop is the stop's
        out.escape = escaped and not out.stopped
        self._qdot_prev = out.qdot
        return out

    def constraint_rows(self, kin: Any, q: np.ndarray, sources: list,
                        stacked: tuple | None = None) -> Constraint:
        """The tick's hard safety rows ``G qdot <= h``, every enabled type stacked
        (``stacked``: the sources' poses and twists stacked, if the caller has them)."""
        tick = ConstraintTick(kin, q, sources, self.cfg.period_s, stacked)
        return stack([c.compute_qp_inequalities(tick) for c in self.constraints], self.n)
