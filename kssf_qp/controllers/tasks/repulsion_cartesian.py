"""Cartesian repulsion (3P rows): ``J_{S,v} qdot -> k dp0_S`` for every control point S.

``J_{S,v}`` (3, n) is the control point's translational Jacobian (``kin.cp_jacobians``),
``dp0_S`` its summed evasive displacement (eq. 11, world frame, ``evasion.py``) and the
gain ``k`` [m/s per unit of |dp0| = 1/CSF] turns it into a velocity target [m/s].
Control points with ``dp0 = 0`` ask to stay still; the task weight keeps that soft.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from kssf_qp.controllers.tasks.base import CODE_CART_REP, Task, TaskBuild, TaskRows
from kssf_qp.controllers.tasks.tick import Tick


class CartesianRepulsionTask(Task):
    """``w sum_S |J_{S,v} qdot - k dp0_S|^2`` over the P control points."""

    summary = "each control point's velocity follows gain * dp0"
    config_keys = ("gain",)
    defaults: ClassVar[Mapping[str, Any]] = {"gain": 0.05}
    role = "repulsion"
    kernel_code = CODE_CART_REP

    def __init__(self, n_points: int, n: int, gain: float, weight: float = 1.0):
        self.P = int(n_points)
        self.n_rows = 3 * self.P
        self.n = int(n)
        self.gain = float(gain)
        self.weight = float(weight)
        self.name = "repulsion_cartesian"
        self._w = np.full(self.n_rows, self.weight)

    @classmethod
    def from_spec(cls, spec, build: TaskBuild, path: str) -> list[Task]:
        """One task over all of the robot's control points."""
        return [cls(len(build.robot.control_points), build.n, spec.gain, spec.weight)]

    def compute_error(self, tick: Tick) -> np.ndarray:
        return self.gain * tick.dp0.reshape(-1)

    def kernel_params(self, arms: list[str], n: int) -> tuple[int, float, np.ndarray]:
        return 0, self.gain, np.zeros(n)

    def compute_jacobian(self, tick: Tick) -> np.ndarray:
        return np.asarray(tick.cp_J).reshape(self.n_rows, self.n)

    def rows(self, tick: Tick) -> TaskRows:
        return TaskRows(self.compute_jacobian(tick), self.compute_error(tick), self._w)
