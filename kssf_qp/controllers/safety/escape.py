"""Escape planner: when a moving source is predicted to reach the robot, whole
constant-velocity motions are tried against its predicted path and the one that keeps
the most clearance (if every one is predicted to touch: the one touched last) is sent.

The distance rows (``limits/distance.py``) act on the present distance and its rate.
When a source is faster than the arm can retreat along the contact normal, their
least-violating command runs the link along that normal -- often along the source's own
path -- until it is caught, where another motion (sideways, or of other joints) would
have let the source pass. The planner looks ahead instead, while a source moves faster
than ``min_speed_mps``:

1. each source's box (``limits/source_pack.py``) is predicted at ``tau = step_s, 2
   step_s, ..., horizon_s`` from its tracked twist held constant (origin ``p + v_o tau``,
   frame turned by ``omega tau`` about it);
2. a motion ``qdot = v`` held from the present posture ``q`` (each joint stopped at its
   position band, ``clip(q + v tau, lo, hi)``) scores the smallest distance, capped at
   ``cap_m``, between the robot's capsule cover (forward kinematics in the same compiled
   call, :func:`_escape_kernels.plan_clearance`) and the predicted boxes, and between
   the arm-arm capsule pairs, over those instants; a motion predicted to touch scores
   below every one that does not, by the time of its first touch (a later one ranks
   higher), then its depth there. A box held at its speed crosses the whole arm within
   the horizon, so that often every motion touches; the deepest distance alone then
   sent the least deep one, even one hit at the next instant, where a later touch leaves
   time for the box to stop and for the next plan;
3. the gate: a plan runs only where the rows cannot cope -- the controller's safety
   rows needed slack this tick (``rows_soft``), or its command, held, scores below
   ``trigger_m`` over the rows' own horizon (``react_s``, hqp: ``(d_i - d_s)/xi``;
   ``taus_react``). Then the plan runs over the next ticks, ``candidates_per_tick``
   motions a tick: the motion sent last (or ``qdot = 0``), ``qdot = 0`` and
   ``candidates`` fixed motions (drawn once from ``seed``: half of them vertices of the
   joint speed box, half inside it). When all are scored, the gate is asked again on
   that tick, the best motion (and the one under way) is scored again against that
   tick's sources, and a motion is sent for ``hold_ticks`` ticks if it beats the
   command's score over the whole horizon by ``margin_m`` (the one under way is kept if
   it is within the margin of the best); the next plan runs meanwhile, and its decision
   ends the motion early where the gate no longer holds.

What it guarantees: nothing beyond the joint box -- every command sent is clipped into
the tick's box (speed and position limits), and the fail-safe checks it as any command.
The prediction is the tracked twist held constant; the geometry is the capsule cover (a
lower bound of the collision model's distance). The candidates of one plan are scored
from the postures of the ticks they are scored on (a plan spans ``ceil((candidates + 2)
/ candidates_per_tick)`` ticks). While it sends a motion, the distance rows and the task
levels are bypassed. A source with a non-finite state is left to the fail-safe (no plan).
Counted per tick (:attr:`EscapePlanner.escape_ticks`, the run metric ``escape_ticks``).

Cost: at most ``(candidates_per_tick + 4) horizon_s / step_s`` postures a tick (the
slice, the gate's and the decision's scores; a candidate is dropped once its score falls
to the best so far), none while no source moves faster than ``min_speed_mps``. The
kernel is compiled and loaded when the planner is built.
"""

from __future__ import annotations

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers.limits._distance_rows import SRC_COLS
from kssf_qp.controllers.limits.source_pack import SourcePack
from kssf_qp.controllers.safety import _escape_kernels as ek_np
from kssf_qp.errors import RobotDataError

_ek = kernels("kssf_qp.controllers.safety._escape_kernels")

#: the score of a motion is capped here [m]: a clearance beyond it does not matter
CAP_M = 0.2


class ChainTable:
    """The robot's joint chain as tables the planner's forward kinematics reads: per
    joint j (universe first) ``parent[j]``, placement ``M[j]`` (4,4) in the parent's
    frame, ``kind[j]`` (0 universe, 1 revolute, 2 prismatic), ``axis[j]`` (3,) as pinocchio
    has it (unit for X/Y/Z joints and for URDF axes, which the parser normalises),
    ``qidx[j]``; per capsule its joint and segment ends in the joint frame."""

    def __init__(self, robot):
        m = robot.pin_model
        J = m.njoints
        self.parent = np.array([m.parents[j] for j in range(J)], dtype=np.int64)
        self.M = np.array([m.jointPlacements[j].homogeneous for j in range(J)])
        self.kind = np.zeros(J, dtype=np.int64)
        self.axis = np.zeros((J, 3))
        self.qidx = np.zeros(J, dtype=np.int64)
        for j in range(1, J):
            jm = m.joints[j]
            name = jm.shortname()
            if jm.nq != 1:
                raise RobotDataError(f"the escape planner supports 1-dof joints only; joint "
                                     f"{m.names[j]!r} is {name}")
            if name.startswith(("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned")):
                # the axis as pinocchio keeps it (its formulas, like the kernels', take it
                # as given: a non-unit axis is used as such, not normalised)
                self.kind[j] = 1 if "Revolute" in name else 2
                self.axis[j] = np.asarray(jm.extract().axis, dtype=float)
            elif name[:-1] in ("JointModelR", "JointModelP") and name[-1] in "XYZ":
                self.kind[j] = 1 if name[-2] == "R" else 2
                self.axis[j, "XYZ".index(name[-1])] = 1.0
            else:
                raise RobotDataError(f"the escape planner supports revolute and prismatic "
                                     f"joints; joint {m.names[j]!r} is {name}")
            self.qidx[j] = jm.idx_q
        caps = robot.capsules
        self.cap_joint = np.ascontiguousarray(caps.joint_id, dtype=np.int64)
        self.p0 = np.ascontiguousarray(caps.p0_l, dtype=float)
        self.p1 = np.ascontiguousarray(caps.p1_l, dtype=float)

    def capsules(self, q: np.ndarray) -> np.ndarray:
        """(C,2,3) the capsule segments in the world at ``q``."""
        args = (self.parent, self.M, self.kind, self.axis, self.qidx, self.cap_joint,
                self.p0, self.p1)
        if _ek is None:
            return ek_np.chain_capsules_np(q, *args)
        T = np.empty((len(self.parent), 4, 4))
        E = np.empty((len(self.cap_joint), 2, 3))
        _ek.chain_capsules(np.require(q, float, ("C", "W")), *args, T, E)
        return E


class EscapePlanner:
    """See the module docstring. ``cfg``: an :class:`~kssf_qp.controllers.config.
    EscapeConfig`; ``lo``/``hi`` (n,) the position band the motions stop at [rad]."""

    def __init__(self, robot, cfg, lo, hi, react_s: float | None = None):
        self.cfg = cfg
        self.chain = ChainTable(robot)
        self.n = n = int(robot.n)
        self.lo = np.ascontiguousarray(lo, dtype=float)
        self.hi = np.ascontiguousarray(hi, dtype=float)
        self.radius = np.ascontiguousarray(robot.capsules.radius, dtype=float)
        pairs = robot.capsules.pairs
        self.pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
        k = int(np.floor(cfg.horizon_s / cfg.step_s + 1e-9))
        self.taus = np.arange(1, k + 1) * cfg.step_s
        r = len(self.taus) if react_s is None else int(np.ceil(react_s / cfg.step_s - 1e-9))
        self.taus_react = np.ascontiguousarray(self.taus[:max(1, min(r, len(self.taus)))])
        rng = np.random.default_rng(cfg.seed)
        U = rng.uniform(-1.0, 1.0, (cfg.candidates, n))
        U[::2] = np.sign(U[::2])
        qdot_max = np.asarray(robot.qdot_max, dtype=float)
        # row 0: the motion sent last (or 0), row 1: 0, then the fixed ones
        self.V = np.vstack([np.zeros((2, n)), U * qdot_max])
        self.pack = SourcePack(("obstacle", "human"))
        self._out = np.empty(len(self.V))  # the running plan's scores
        self._own = np.empty(1)             # the command's score
        self.reset()
        self._warm_up()

    def reset(self) -> None:
        self.reset_plan()
        self._best, self._kbest = -np.inf, 0  # the running plan's best so far
        self.escape_ticks = 0                 # ticks that sent a planned motion
        self.plans = 0                        # plans completed

    def _warm_up(self) -> None:
        """One plan on a far box: loads the compiled kernel now, not on a tick."""
        S = np.zeros((1, SRC_COLS))
        S[0, :16] = np.eye(4).ravel()
        S[0, 3] = 1e3
        S[0, 16] = 1.0
        S[0, 25:28] = 0.1
        q = 0.5 * (self.lo + self.hi)
        self.score(q, self.V[:2], S, 0, 2)

    def score(self, q, V, S, k0: int, k1: int, best: float = -np.inf,
              out: np.ndarray | None = None, taus: np.ndarray | None = None
              ) -> tuple[float, int]:
        """Scores of the motions ``V[k0:k1]`` from ``q`` against the packed sources ``S``
        into ``out[k0:k1]`` (default ``self._out``; a motion is dropped once it falls to
        ``best``); returns the best (score, index) among them."""
        c = self.chain
        # writable and contiguous (a read-only array is another numba type, compiled anew);
        # copied only if not (command passes its own copies)
        req = ("C", "W")
        args = (np.require(q, float, req), np.require(V, float, req), k0, k1, self.lo, self.hi,
                self.taus if taus is None else taus, S, self.radius, self.pairs, c.parent,
                c.M, c.kind, c.axis, c.qidx, c.cap_joint, c.p0, c.p1, CAP_M, best,
                self._out if out is None else out)
        if _ek is None:
            return ek_np.plan_clearance_np(*args)
        v, k = _ek.plan_clearance(*args)
        return float(v), int(k)

    def command(self, q, qdot, sources, stacked, lb, ub, rows_soft: bool = False,
                packed: np.ndarray | None = None) -> np.ndarray | None:
        """The motion to send instead of ``qdot`` this tick (clipped into ``[lb, ub]``), or
        None to keep ``qdot``. ``sources``/``stacked``: the tick's source states and their
        stacked poses and twists, as the distance rows take them; ``rows_soft``: the
        controller's safety rows needed slack this tick; ``packed``: those sources already
        packed this tick by a :class:`SourcePack` of the same kinds (the distance rows';
        the lookahead column is not read), so that they are not packed twice."""
        S = self.pack.pack(sources, stacked) if packed is None else packed
        cfg = self.cfg
        if (len(S) == 0 or not np.isfinite(S).all()  # (the fail-safe judges such sources)
                or not np.any(np.einsum("bi,bi->b", S[:, 16:19], S[:, 16:19])
                              > cfg.min_speed_mps ** 2)):
            self.reset_plan()
            return None
        S = np.ascontiguousarray(S)
        q, qd = np.array(q, dtype=float), np.array(qdot, dtype=float)[None, :]  # once a tick
        if self._cursor == 0:
            if self._hold == 0 and not self._rows_cannot_cope(q, qd, S, rows_soft):
                self._plan = None
                return None
            self.V[0] = self._plan if self._plan is not None else 0.0
            self._best, self._kbest = -np.inf, 0
        K = len(self.V)
        k1 = min(self._cursor + cfg.candidates_per_tick, K)
        v, k = self.score(q, self.V, S, self._cursor, k1, self._best)
        if v > self._best:
            self._best, self._kbest = v, k
        self._cursor = k1
        if self._cursor >= K:  # the plan is complete: decide on this tick's sources
            self._cursor = 0
            self.plans += 1
            self._plan, self._hold = self._decide(q, qd, S, rows_soft), 0
            if self._plan is not None:
                self._hold = cfg.hold_ticks
        if self._hold > 0 and self._plan is not None:
            self._hold -= 1
            self.escape_ticks += 1
            return np.minimum(np.maximum(self._plan, lb), ub)
        self._plan = None
        return None

    def _rows_cannot_cope(self, q, qd, S, rows_soft: bool) -> bool:
        """The gate: the rows need slack now, or the command, held, is predicted to touch
        the capsules (``trigger_m``) sooner than the rows' own horizon."""
        if rows_soft:
            return True
        own = self.score(q, qd, S, 0, 1, out=self._own, taus=self.taus_react)[0]
        return own < self.cfg.trigger_m

    def _decide(self, q, qd, S, rows_soft: bool) -> np.ndarray | None:
        """The motion to send after a plan, or None: only where the gate holds on this
        tick, and only a motion that, scored again against this tick's sources, beats the
        command's score over the whole horizon by ``margin_m``. The motion under way
        (``V[0]``) stays if it is within the margin of the plan's best and passes."""
        cfg = self.cfg
        if not self._rows_cannot_cope(q, qd, S, rows_soft):
            return None
        own = self.score(q, qd, S, 0, 1, out=self._own)[0]
        if own >= cfg.trigger_m:
            return None
        picks = [self._kbest]
        if self._plan is not None and self._kbest != 0:
            picks.insert(0, 0)
        vals = {k: self.score(q, self.V[k:k + 1], S, 0, 1, out=self._own)[0] for k in picks}
        best = max(vals.values())
        for k in picks:  # the motion under way first, if it is within the margin
            if vals[k] >= own + cfg.margin_m and vals[k] >= best - cfg.margin_m:
                return self.V[k].copy()
        return None

    def reset_plan(self) -> None:
        """No source to escape from: drop the plan under way and the motion sent."""
        self._plan: np.ndarray | None = None  # the motion being sent
        self._hold = 0                        # ticks it is still sent
        self._cursor = 0                      # next candidate of the running plan
