"""End-effector pose task of one arm (6 rows).

Error (``pose_error.py``): ``e = [p_ref - p; vec(Q_ref Q^{-1})]``; Jacobian: the arm's
end-effector Jacobian ``J`` (6, n), LOCAL_WORLD_ALIGNED ``[v; omega]``. The CLIK task
velocity is the paper's ``xdot_d + K_e (x_d - x)`` (sec. 3.2):

    v_T = xdot_ref + K_e e                                            (6,) [m/s, rad/s]

In the QP the task row target is blended with the relaxation scalar m of the arm as in
eq. 13 (``hqp.py``):  ``b = m v_T + (1 - m) J qdot0``, ``qdot0`` the evasive joint
velocity (``tick.qdot0``); with m = 1, ``b = v_T``.
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.pose_error import pose_error
from kssf_qp.controllers.tasks.base import CODE_EE_POSE, Task, TaskBuild, TaskRows
from kssf_qp.controllers.tasks.tick import Tick
from kssf_qp.errors import ConfigError


class EEPoseTask(Task):
    """``J qdot -> m (xdot_ref + K_e e) + (1 - m) J qdot0`` for arm ``arm``."""

    summary = "every arm's end effector tracks its target (6 rows per arm)"
    config_keys = ("arms",)
    role = "ee"
    n_rows = 6
    kernel_code = CODE_EE_POSE

    def __init__(self, arm: str, gain: np.ndarray, weight: float = 1.0):
        self.arm = arm
        self.name = f"ee_pose[{arm}]"
        self.gain = np.asarray(gain, dtype=float).reshape(6)
        self.weight = float(weight)
        self._w = np.full(6, self.weight)

    @classmethod
    def from_spec(cls, spec, build: TaskBuild, path: str) -> list[Task]:
        """One task per arm of ``spec.arms`` (None: every arm), gain ``build.ee_gain``."""
        arms = spec.arms or tuple(build.arms)
        for a in arms:
            if a not in build.arms:
                raise ConfigError(f"{path}.arms", f"unknown arm {a!r}; arms: "
                                  f"{', '.join(build.arms)}")
        return [cls(a, np.asarray(build.ee_gain), spec.weight) for a in arms]

    def kernel_params(self, arms: list[str], n: int) -> tuple[int, float, np.ndarray]:
        """The arm's index in ``arms`` and the gains ``K_e`` in the vector's first 6 entries."""
        vec = np.zeros(max(n, 6))
        vec[:6] = self.gain
        return arms.index(self.arm), 0.0, vec

    def compute_error(self, tick: Tick) -> np.ndarray:
        """``e`` (6,): position [m] and quaternion-vector orientation error."""
        i = tick.arm_index(self.arm)
        return pose_error(tick.ref_T[i], tick.ee_T[i]).error

    def compute_jacobian(self, tick: Tick) -> np.ndarray:
        """``J`` (6, n): the arm's end-effector Jacobian (``[v; omega]``, world axes)."""
        return tick.ee_J[tick.arm_index(self.arm)]

    def task_velocity(self, tick: Tick) -> np.ndarray:
        """``v_T = xdot_ref + K_e e`` (6,) [m/s, rad/s]."""
        return tick.ref_tw[tick.arm_index(self.arm)] + self.gain * self.compute_error(tick)

    def rows(self, tick: Tick) -> TaskRows:
        b = self.task_velocity(tick)
        J = self.compute_jacobian(tick)
        m = tick.m[tick.arm_index(self.arm)]
        if m < 1.0:
            b = m * b + (1.0 - m) * (J @ tick.qdot0)
        return TaskRows(J, b, self._w)
