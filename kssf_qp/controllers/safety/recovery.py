"""Task recovery: the end-effector reference from an on-line trajectory generator (fig. 12).

The paper feeds the CLIK loop with the output of the Reflexxes Motion Library; ruckig is
its open successor. Per arm, a 6-DOF ruckig instance plans

    position      p (3,)  [m]      toward the desired position p_d, target velocity v_d
    orientation   phi (3,) [rad]   the rotation vector of the reference relative to the
                                   target, R_ref = exp(phi) R_d (world frame), toward 0

with per-axis limits on velocity, acceleration and jerk (``RecoveryConfig``). The
rotation DOFs use ``dphi/dt = omega_ref - omega_d``, exact at ``phi = 0`` and a
first-order approximation elsewhere (the planned ``phi`` stays bounded-velocity either
way; only the mapping to ``omega`` is approximate).

The generator serves the *recovery* (sec. 4.1: "real-time task recovery, i.e. when task
consistency occurs after task relaxation"): while the task is consistent (m = 1 and no
recovery under way) the reference is the target itself. From the first tick (the arm
starts wherever it is) and from the first relaxed tick on,
the current state of motion (fig. 11) is, while the arm is relaxed (m < 1), the *actual*
end-effector pose from forward kinematics with the generator's own previous velocity and
acceleration (clipped to the limits); once m is back to 1, the generator's own previous
output (so the reference is continuous: no jump when m returns to 1). When the generator
reaches the target state (ruckig ``Finished``) the recovery ends and the target is used
directly again. The measured twist is deliberately not fed back: the EE task returns it
amplified by ``m (1 + K_e dt)`` (> 1 for m close to 1), and re-seeding with it made the
reference speed grow geometrically. The new state of motion is the reference
``(T_ref, twist_ref)`` the EE task tracks.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError

from kssf_qp.controllers.config import RecoveryConfig
from kssf_qp.controllers.safety import _recovery_kernels as _rk


class Reference(NamedTuple):
    """``pose`` (4, 4) reference ``T_we``; ``twist`` (6,) ``[v; omega]`` [m/s, rad/s];
    ``ok`` False if the generator failed this tick (the reference is then held)."""

    pose: np.ndarray
    twist: np.ndarray
    ok: bool


class ArmRecovery:
    """The on-line trajectory generator of one arm (period ``period_s`` [s])."""

    def __init__(self, cfg: RecoveryConfig, period_s: float):
        self.cfg = cfg
        self.period_s = period_s
        self._otg = Ruckig(6, period_s)
        self._in = InputParameter(6)
        self._out = OutputParameter(6)
        lin, ang = 3 * [0.0], 3 * [0.0]
        self._vmax = np.array(3 * [cfg.max_linear_velocity] + 3 * [cfg.max_angular_velocity])
        self._in.max_velocity = list(self._vmax)
        self._amax = np.array([cfg.max_linear_acceleration] * 3
                              + [cfg.max_angular_acceleration] * 3)
        self._in.max_acceleration = list(self._amax)
        self._in.max_jerk = [cfg.max_linear_jerk] * 3 + [cfg.max_angular_jerk] * 3
        self._in.target_acceleration = lin + ang
        self._lim = np.array([self._vmax, self._amax])  # (2, 6) the limits ruckig_input clips to
        self._buf = np.zeros((5, 6))  # ruckig's five input vectors (ruckig_input)
        self._vin, self._ain, self._twin = np.zeros(6), np.zeros(6), np.zeros(6)
        self._Tin = np.eye(4)
        self._zero6 = np.zeros(6)
        self._zero6.setflags(write=False)
        self.reset()

    def reset(self) -> None:
        self._p: np.ndarray | None = None  # reference position (3,)
        self._R: np.ndarray | None = None  # reference rotation (3, 3)
        self._v = np.zeros(6)  # reference twist [v; omega]
        self._a = np.zeros(6)  # reference acceleration (ruckig coordinates)
        self.recovering = False  # between a relaxation and the generator reaching the target
        self._last = np.full(18, np.nan)  # the target of the last step (same_target)
        self._planned = False  # the last update planned and ``_out`` holds its next state

    def _follow(self, T_d: np.ndarray, twist_d: np.ndarray) -> Reference:
        """Task consistent: the reference is the target itself. The state of motion kept
        for a later relaxation is the target's twist (clipped to the limits where it is
        used) and zero acceleration; the pose is not kept (a relaxation starts from the
        actual pose). ``twist_d`` is kept by reference: inputs are not modified in place."""
        self._v = twist_d
        self._a = self._zero6
        return Reference(T_d, twist_d, True)

    def step(self, T_actual: np.ndarray, twist_actual: np.ndarray, T_d: np.ndarray,
             twist_d: np.ndarray, relaxed: bool) -> Reference:
        """Advance one period; see the module docstring for the current/target states.

        While the generator only plays out its own plan (recovering, not relaxed) toward an
        unchanged target, its output is passed back as the input unchanged, so ruckig
        samples the trajectory it already has instead of planning it again from a state
        on it (the same trajectory; a new plan costs tens of us)."""
        inp, out = self._in, self._out
        T_d, twist_d = np.asarray(T_d, dtype=float), np.asarray(twist_d, dtype=float)
        new_target = not _rk.same_target(T_d, twist_d, self._last)
        if not relaxed and not self.recovering and self._p is not None:
            return self._follow(T_d, twist_d)
        if self._p is None or relaxed:  # first tick / relaxed: from the actual pose
            self.recovering = True
            p, R = T_actual[:3, 3].copy(), T_actual[:3, :3].copy()
            v = np.asarray(twist_actual, dtype=float) if self._p is None else self._v
            a = self._zero6 if self._p is None else self._a
            plan, clip = True, True
        else:  # recovering: from the generator's own state, planned anew only if needed
            p, R, v, a = self._p, self._R, self._v, self._a
            plan, clip = new_target or not self._planned, False
        if plan:
            # writable copies: a read-only array (the kinematics', the zero acceleration)
            # is another numba type, whose first use would load code inside the loop
            self._vin[:], self._ain[:], self._Tin[:], self._twin[:] = v, a, T_d, twist_d
            _rk.ruckig_input(p, R, self._vin, self._ain, clip, self._Tin, self._twin,
                             self._lim, self._buf)
            b = self._buf.tolist()
            inp.current_position, inp.current_velocity, inp.current_acceleration = b[:3]
            inp.target_position, inp.target_velocity = b[3], b[4]
        else:
            out.pass_to_input(inp)
        self._planned = False
        try:
            res = self._otg.update(inp, out)
        except (RuckigError, ValueError):  # ruckig 0.19 raises ValueError for Result(-101)
            res = Result.Error
        if res not in (Result.Working, Result.Finished):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            if np.isfinite(p).all() and np.isfinite(R).all():
                self._p, self._R, self._v, self._a = p, R, np.zeros(6), np.zeros(6)
            else:  # a non-finite state (e.g. one corrupted pose) is not kept: the next
                self.reset()  # tick starts again from the actual pose, as the first does
            return Reference(T, np.zeros(6), False)
        pos = np.array(out.new_position)
        self._a = np.array(out.new_acceleration)
        self._p = pos[:3]
        self._R, self._v = np.empty((3, 3)), np.empty(6)
        _rk.reference_from_output(pos, np.array(out.new_velocity), T_d, twist_d, self._R,
                                  self._v)
        if res == Result.Finished and not relaxed:  # caught up: the task is consistent again
            self.recovering = False
            return self._follow(T_d, twist_d)
        self._planned = True
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self._R, self._p
        return Reference(T, self._v.copy(), True)
