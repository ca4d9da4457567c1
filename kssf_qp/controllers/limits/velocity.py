"""Joint velocity limit: ``-s qdot_max <= qdot <= s qdot_max`` [rad/s], s = velocity_scale."""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.limits.box import Box
from kssf_qp.errors import RobotDataError


class VelocityLimit:
    """Constant box from the robot's ``qdot_max`` (n,) [rad/s] scaled by ``scale`` in (0, 1]."""

    def __init__(self, qdot_max: np.ndarray, scale: float = 1.0):
        v = np.asarray(qdot_max, dtype=float)
        if v.ndim != 1 or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise RobotDataError(f"qdot_max must be finite and > 0 per joint, got {v}")
        self.box = Box(-scale * v, scale * v)

    def compute(self, q: np.ndarray | None = None) -> Box:
        return self.box
