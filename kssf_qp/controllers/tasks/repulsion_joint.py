"""Joint-space repulsion (n rows), the paper's form: ``qdot -> qdot0`` [rad/s].

``qdot0 = sum_S k_v J_{S,v}^T dp0_S`` (eq. 12-13, ``evasion.py``). With this task on the
level below the end-effector task, no limits active and m = 1, the level solves
``min |qdot - qdot0|^2 s.t. J qdot = v`` whose solution ``J^+ v + (I - J^+ J) qdot0``
is eq. 13.
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.tasks.base import CODE_JOINT_REP, Task, TaskBuild, TaskRows
from kssf_qp.controllers.tasks.tick import Tick


class JointRepulsionTask(Task):
    """``w |qdot - qdot0|^2``."""

    summary = "qdot follows the evasive qdot0 of eq. 12"
    role = "repulsion"
    identity_jacobian = True
    kernel_code = CODE_JOINT_REP

    def __init__(self, n: int, weight: float = 1.0):
        self.n_rows = int(n)
        self.weight = float(weight)
        self.name = "repulsion_joint"
        self._A = np.eye(self.n_rows)
        self._w = np.full(self.n_rows, self.weight)

    @classmethod
    def from_spec(cls, spec, build: TaskBuild, path: str) -> list[Task]:
        return [cls(build.n, spec.weight)]

    def compute_error(self, tick: Tick) -> np.ndarray:
        return tick.qdot0

    def compute_jacobian(self, tick: Tick) -> np.ndarray:
        return self._A

    def rows(self, tick: Tick) -> TaskRows:
        return TaskRows(self._A, tick.qdot0, self._w)
