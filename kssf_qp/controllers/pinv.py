"""``pinv``: the paper's controller (sec. 3.2), kept as the reference baseline.

    qdot = m qdot_T + (I - m J^+ J) qdot0                           (eq. 13 with m)
    qdot_T = J^+ (xdot_ref + K_e e)          e: ``pose_error.py``, per arm
    qdot0  = sum_S k_v J_{S,v}^T dp0_S       (``evasion.py``, eqs. 11-12)
    m      = m(SF_arm)                       (``relaxation.py``, figs. 9-10)

``J`` (6A, n) stacks the arms' end-effector Jacobians (block diagonal for disjoint arms,
sec. 4.2). With one m per arm the scalar m becomes the diagonal ``M`` (6A, 6A) holding
``m_arm`` on the arm's six rows:

    qdot = J^+ M v + (I - J^+ M J) qdot0,        v = xdot_ref + K_e e

which, for disjoint arms, is exactly eq. 13 applied arm by arm. ``J^+`` is the plain
right pseudo-inverse (damping 0, the paper's) or damped least squares
(``pseudo_inverse.py``). The reference ``(x_ref, xdot_ref)`` is the target or, with
recovery on, the on-line trajectory generator's output (fig. 12). There are no joint
limits in this controller (that is what ``hqp`` adds). Protective stops: ``failsafe.py``.
The algebra is ``clik.py`` (one compiled call per tick; numpy reference with
``KSSF_QP_NO_NUMBA=1``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from kssf_qp.controllers.base import ControlInput, ControlOutput
from kssf_qp.controllers.clik import ClikCommand
from kssf_qp.controllers.config import PinvConfig
from kssf_qp.controllers.safety.evasion import Evasion
from kssf_qp.controllers.safety.failsafe import FailSafe
from kssf_qp.controllers.safety.front import SafetyFront
from kssf_qp.controllers.safety.references import EEReferences
from kssf_qp.controllers.safety.relaxation import Relaxation
from kssf_qp.controllers.stops import Stop, StopReason


class PinvController:
    """Eq. 13 with the relaxation scalar m, per-arm, with task recovery."""

    name = "pinv"
    has_relaxation = True

    def __init__(self, robot: Any, config: PinvConfig | None = None, bank_factory=None):
        self.robot = robot
        self.cfg = config or PinvConfig()
        self.arms = [a.name for a in robot.arms]
        self.n = int(robot.n)
        self.gain = np.asarray(self.cfg.ee_gain)
        self.failsafe = FailSafe(self.cfg.failsafe, self.cfg.period_s)
        kw = {} if bank_factory is None else {"bank_factory": bank_factory}
        self.evasion = Evasion(robot, self.cfg.evasion, **kw)
        rc = self.cfg.relaxation
        self.relaxation = Relaxation(rc.delta, rc.eps, rc.enabled)
        self.refs = EEReferences(self.arms, self.cfg.recovery, self.cfg.period_s)
        self.front = SafetyFront(self.failsafe, self.evasion, self.relaxation, self.refs,
                                 self.arms)
        self._qdot_prev = np.zeros(self.n)
        self.clik = ClikCommand(self.arms, self.n, self.gain, self.cfg.damping)

    def reset(self, q0: np.ndarray) -> None:
        self.failsafe.reset()
        self.refs.reset()
        self.relaxation.reset()
        self._qdot_prev = np.zeros(self.n)

    def _stop(self, inp: ControlInput, reason: Stop, t0: float, **kw) -> ControlOutput:
        self._qdot_prev = np.zeros(self.n)
        return self.failsafe.stop(inp.t, reason, self.n, self.arms, t0, **kw)

    def step(self, inp: ControlInput) -> ControlOutput:
        t0 = time.perf_counter()
        kin = inp.kin
        f = self.front(inp, self._qdot_prev)
        if f.reason is not None:
            return self._stop(inp, f.reason, t0, **SafetyFront.stop_fields(f))
        ev, m, refs = f.ev, f.m, f.refs
        qdot = self.clik(kin, refs.pose, refs.twist, m, ev.qdot0)  # eq. 13 with M
        if qdot is None:
            return self._stop(inp, Stop(StopReason.NONFINITE_KINEMATICS), t0, m=m, sf=ev.sf,
                              dp0=ev.dp0)
        out = self.failsafe.finish(inp.t, qdot, inp.tick_elapsed_s, t0, self.arms, m=m,
                                   sf=ev.sf, dp0=ev.dp0, ee_ref=refs.pose)
        self._qdot_prev = out.qdot
        return out
