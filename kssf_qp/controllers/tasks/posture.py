"""Posture task (n rows): ``qdot -> gain (q_target - q)`` [rad/s].

Error ``e = q_target - q`` [rad], Jacobian ``I`` (``de/dt = -qdot``), gain [1/s].
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.tasks.base import CODE_POSTURE, Task, TaskRows, TickContext


class PostureTask(Task):
    """Pull every joint toward ``q_target`` (n,) with gain ``gain`` [1/s]."""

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

    def compute_error(self, ctx: TickContext) -> np.ndarray:
        return self.q_target - ctx.q

    def kernel_params(self, arms: list[str], n: int) -> tuple[int, float, np.ndarray]:
        return 0, self.gain, self.q_target

    def compute_jacobian(self, ctx: TickContext) -> np.ndarray:
        return self._A

    def rows(self, ctx: TickContext) -> TaskRows:
        return TaskRows(self._A, self.gain * self.compute_error(ctx), self._w)
