"""The relaxation scalar m(SF) of the paper's figs. 9-10.

    m(SF) = 1                                  SF <= Delta_2 = (1 - eps) Delta
          = (Delta_1 - SF) / (Delta_1 - Delta_2)   Delta_2 < SF < Delta_1
          = 0                                  SF >= Delta_1 = (1 + eps) Delta

a continuous non-increasing function (linear ramp of width ``2 eps Delta`` centred on
``Delta``). ``SF = sum_S |dp0|`` per arm, in the field's reciprocal unit (``|dp0| =
1 / CSF``). ``eps`` in (0, 1), ``Delta > 0``. m = 1: the task is executed; m = 0: the
task is suspended and the robot only evades (sec. 3.2).
"""

from __future__ import annotations

import math

from kssf_qp.errors import ConfigError


class Relaxation:
    """``m(SF)`` with thresholds ``(1 -+ eps) Delta``; ``enabled=False`` gives m = 1."""

    def __init__(self, delta: float, eps: float, enabled: bool = True):
        if not (isinstance(delta, (int, float)) and math.isfinite(delta) and delta > 0):
            raise ConfigError("relaxation.delta", f"must be a finite number > 0, got {delta!r}")
        if not (isinstance(eps, (int, float)) and 0.0 < eps < 1.0):
            raise ConfigError("relaxation.eps", f"must be in (0, 1), got {eps!r}")
        self.delta = float(delta)
        self.eps = float(eps)
        self.enabled = bool(enabled)
        self.delta_1 = (1.0 + self.eps) * self.delta  # m = 0 at and above
        self.delta_2 = (1.0 - self.eps) * self.delta  # m = 1 at and below

    def __call__(self, sf: float) -> float:
        """m in [0, 1] for a safety-field level ``sf`` >= 0; a non-finite ``sf`` gives 0."""
        if not self.enabled:
            return 1.0
        if not math.isfinite(sf):
            return 0.0
        if sf <= self.delta_2:
            return 1.0
        if sf >= self.delta_1:
            return 0.0
        return (self.delta_1 - sf) / (self.delta_1 - self.delta_2)
