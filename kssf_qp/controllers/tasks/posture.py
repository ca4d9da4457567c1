"""Posture task (n rows): ``qdot -> gain (q_target - q)`` [rad/s].

Error ``e = q_target - q`` [rad], Jacobian ``I`` (``de/dt = -qdot``), gain [1/s].
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.tasks.base import CODE_POSTURE, Task, TaskBuild, TaskRows
from kssf_qp.controllers.tasks.tick import Tick
from kssf_qp.errors import ConfigError


class PostureTask(Task):
    """Pull every joint toward ``q_target`` (n,) with gain ``gain`` [1/s]."""

    summary = "qdot = gain (target - q)"
    config_keys = ("gain", "target")
    identity_jacobian = True
    kernel_code = CODE_POSTURE

    def __init__(self, q_target: np.ndarray, gain: float = 1.0, weight: float = 1.0):
        self.q_target = np.asarray(q_target, dtype=float)
        self.n_rows = self.q_target.shape[0]
        self.gain = float(gain)
        self.weight = float(weight)
        self.name = "posture"
        self._A = np.eye(self.n_rows)
        self._w = np.full(self.n_rows, self.weight)

    @classmethod
    def from_spec(cls, spec, build: TaskBuild, path: str) -> list[Task]:
        """``spec.target``: ``"neutral"`` (the robot's ``q_neutral``) or n joint values."""
        if spec.target == "neutral":
            target = np.asarray(build.robot.q_neutral, dtype=float)
        else:
            target = np.asarray(spec.target, dtype=float)
            if target.shape != (build.n,):
                raise ConfigError(f"{path}.target",
                                  f"must have {build.n} joint values, got {target.shape[0]}")
        return [cls(target, spec.gain, spec.weight)]

    def compute_error(self, tick: Tick) -> np.ndarray:
        return self.q_target - tick.q

    def kernel_params(self, arms: list[str], n: int) -> tuple[int, float, np.ndarray]:
        return 0, self.gain, self.q_target

    def compute_jacobian(self, tick: Tick) -> np.ndarray:
        return self._A

    def rows(self, tick: Tick) -> TaskRows:
        return TaskRows(self._A, self.gain * self.compute_error(tick), self._w)
