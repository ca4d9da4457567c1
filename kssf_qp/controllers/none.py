"""``none``: the task-only CLIK baseline (no safety field, no limits).

    qdot = J^+ (xdot_d + K_e e)                                  [rad/s]

``J`` (6A, n) stacks the end-effector Jacobians of the A arms (block diagonal when the
arms share no joint), ``e`` the 6-D pose errors of ``pose_error.py``, ``J^+`` the
(optionally damped) right pseudo-inverse of ``pseudo_inverse.py``. Arms without a target
hold the pose they had at the first tick after ``reset``. The shared fail-safe still
turns a non-finite command or an overrun tick into a protective stop. The algebra is
``clik.py`` (one compiled call per tick; numpy reference with ``KSSF_QP_NO_NUMBA=1``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from kssf_qp.controllers._finite import all_finite2
from kssf_qp.controllers.base import ControlInput, ControlOutput
from kssf_qp.controllers.clik import ClikCommand
from kssf_qp.controllers.config import NoneConfig
from kssf_qp.controllers.safety.failsafe import FailSafe
from kssf_qp.controllers.stops import Stop, StopReason


class NoneController:
    """Plain CLIK on all arms' end-effector poses -- the "no safety" baseline."""

    name = "none"
    has_relaxation = False

    def __init__(self, robot: Any, config: NoneConfig | None = None):
        self.robot = robot
        self.cfg = config or NoneConfig()
        self.arms = [a.name for a in robot.arms]
        self.n = int(robot.n)
        self.gain = np.asarray(self.cfg.ee_gain)
        self.failsafe = FailSafe(self.cfg.failsafe, self.cfg.period_s)
        self._hold: dict[str, np.ndarray] = {}
        self._zero6 = np.zeros(6)
        self.clik = ClikCommand(self.arms, self.n, self.gain, self.cfg.damping)

    def reset(self, q0: np.ndarray) -> None:
        self._hold = {}
        self.failsafe.reset()

    def _stop(self, t: float, stop: Stop, t0: float) -> ControlOutput:
        self.failsafe.record_stop(t, stop)
        return ControlOutput(
            qdot=np.zeros(self.n), m={a: 1.0 for a in self.arms}, sf={a: 0.0 for a in self.arms},
            dp0=None, stopped=True, reason=stop.message,
            protective_stops=self.failsafe.protective_stops,
            solve_time_s=time.perf_counter() - t0, stop_reason=stop.reason,
        )

    def step(self, inp: ControlInput) -> ControlOutput:
        t0 = time.perf_counter()
        kin = inp.kin
        refs, twists = {}, {}
        for arm in self.arms:
            tgt = inp.targets.get(arm)
            if tgt is None:
                if arm not in self._hold:
                    self._hold[arm] = np.array(kin.ee_pose(arm), dtype=float)
                T_d, twist = self._hold[arm], self._zero6
            else:
                T_d, twist = tgt.pose, tgt.twist
                if not all_finite2(T_d, twist):
                    return self._stop(inp.t, Stop(StopReason.NONFINITE_TARGET, arm), t0)
            refs[arm], twists[arm] = T_d, twist
        qdot = self.clik(kin, refs, twists)
        if qdot is None:
            return self._stop(inp.t, Stop(StopReason.NONFINITE_KINEMATICS), t0)
        return self.failsafe.finish(inp.t, qdot, inp.tick_elapsed_s, t0, self.arms,
                                    m={a: 1.0 for a in self.arms},
                                    sf={a: 0.0 for a in self.arms}, dp0=None, ee_ref=refs)
