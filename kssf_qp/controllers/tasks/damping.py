"""Damping / regularisation task (n rows): ``qdot -> 0`` [rad/s]."""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.tasks.base import CODE_DAMPING, Task, TaskBuild, TaskRows
from kssf_qp.controllers.tasks.tick import Tick


class DampingTask(Task):
    """Minimum joint velocity, ``w |qdot|^2``."""

    summary = "qdot = 0"
    identity_jacobian = True
    kernel_code = CODE_DAMPING

    def __init__(self, n: int, weight: float = 1.0):
        self.n_rows = int(n)
        self.weight = float(weight)
        self.name = "damping"
        self._A = np.eye(self.n_rows)
        self._b = np.zeros(self.n_rows)
        self._w = np.full(self.n_rows, self.weight)

    @classmethod
    def from_spec(cls, spec, build: TaskBuild, path: str) -> list[Task]:
        return [cls(build.n, spec.weight)]

    def compute_error(self, tick: Tick) -> np.ndarray:
        return self._b

    def compute_jacobian(self, tick: Tick) -> np.ndarray:
        return self._A

    def rows(self, tick: Tick) -> TaskRows:
        return TaskRows(self._A, self._b, self._w)
