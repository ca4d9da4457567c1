"""Joint position limit as velocity bounds over one control period.

With Euler integration ``q+ = q + qdot dt`` the joint stays inside
``[q_min + margin, q_max - margin]`` when

    g (q_min + margin - q) / dt  <=  qdot  <=  g (q_max - margin - q) / dt

with the gain g in (0, 1] (1: reach the band edge in one period at most; smaller values
slow the approach, as mink's ``gain``). Units: q [rad], dt [s], bounds [rad/s].
"""

from __future__ import annotations

import numpy as np

from kssf_qp.controllers.limits.box import Box
from kssf_qp.errors import RobotDataError


class PositionLimit:
    """Position band ``[q_min + margin, q_max - margin]`` enforced through ``qdot``."""

    def __init__(self, q_min: np.ndarray, q_max: np.ndarray, margin: float, gain: float,
                 period_s: float):
        lo = np.asarray(q_min, dtype=float) + margin
        hi = np.asarray(q_max, dtype=float) - margin
        if np.any(lo >= hi):
            bad = np.flatnonzero(lo >= hi)
            raise RobotDataError(
                f"position_margin {margin} leaves no room for joints {bad.tolist()} "
                f"(q_max - q_min must be > 2 margin)")
        self.lo, self.hi = lo, hi
        self.k = gain / period_s

    def compute(self, q: np.ndarray) -> Box:
        return Box(self.k * (self.lo - q), self.k * (self.hi - q))
