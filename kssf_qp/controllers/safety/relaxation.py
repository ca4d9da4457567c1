"""The relaxation scalar m(SF) of the paper's figs. 9-10.

    m(SF) = 1                                  SF <= Delta_2 = (1 - eps) Delta
          = (Delta_1 - SF) / (Delta_1 - Delta_2)   Delta_2 < SF < Delta_1
          = 0                                  SF >= Delta_1 = (1 + eps) Delta

a continuous non-increasing function (linear ramp of width ``2 eps Delta`` centred on
``Delta``). ``SF = sum_S |dp0|`` per arm, in the field's reciprocal unit (``|dp0| =
1 / CSF``). ``eps`` in (0, 1), ``Delta > 0``. m = 1: the task is executed; m = 0: the
task is suspended and the robot only evades (sec. 3.2).

``Delta = "auto"`` derives the threshold from the scene: each arm's Delta is
``max(AUTO_FLOOR, AUTO_FACTOR * SF)`` of the first SF it is asked about after
:meth:`Relaxation.reset` (in a run: the arm's SF at t = 0 in its initial posture). A fixed
Delta has no notion of the level a scene has at rest (a Panda beside two obstacles can
have SF = 8.4 at rest, so a fixed Delta = 2 would relax its task from the first tick and
for the whole run); with ``auto`` the task is kept at rest and relaxed once SF has grown to
``(1 - eps) AUTO_FACTOR`` times its rest level (1.6 with eps = 0.2).
"""

from __future__ import annotations

import math

from kssf_qp.errors import ConfigError

#: ``auto``: Delta = AUTO_FACTOR x the arm's SF at rest ...
AUTO_FACTOR = 2.0
#: ... but at least this (a scene with no field at rest: no source, no other arm)
AUTO_FLOOR = 2.0


class Relaxation:
    """``m(SF)`` with thresholds ``(1 -+ eps) Delta``; ``enabled=False`` gives m = 1;
    ``delta="auto"``: Delta per arm from its first SF after :meth:`reset` (module docstring)."""

    def __init__(self, delta: float | str, eps: float, enabled: bool = True):
        self.auto = isinstance(delta, str) and delta == "auto"
        if not self.auto and not (isinstance(delta, (int, float)) and math.isfinite(delta)
                                  and delta > 0):
            raise ConfigError("relaxation.delta",
                              f"must be a finite number > 0 or 'auto', got {delta!r}")
        if not (isinstance(eps, (int, float)) and 0.0 < eps < 1.0):
            raise ConfigError("relaxation.eps", f"must be in (0, 1), got {eps!r}")
        self.delta = AUTO_FLOOR if self.auto else float(delta)
        self.eps = float(eps)
        self.enabled = bool(enabled)
        self.delta_1 = (1.0 + self.eps) * self.delta  # m = 0 at and above
        self.delta_2 = (1.0 - self.eps) * self.delta  # m = 1 at and below
        #: ``auto``: arm -> its Delta, set by the arm's first call after :meth:`reset`
        self.deltas: dict[str, float] = {}

    def reset(self) -> None:
        """Forget the ``auto`` thresholds (the next call per arm sets them again)."""
        self.deltas.clear()

    def auto_delta(self, sf: float) -> float:
        """The ``auto`` Delta for an SF at rest: ``max(AUTO_FLOOR, AUTO_FACTOR * sf)``."""
        return max(AUTO_FLOOR, AUTO_FACTOR * sf) if math.isfinite(sf) else AUTO_FLOOR

    def delta_of(self, arm: str | None) -> float:
        """The Delta used for ``arm`` (the fixed one, or its ``auto`` value once set)."""
        return self.deltas.get(arm, self.delta) if self.auto else self.delta

    def __call__(self, sf: float, arm: str | None = None) -> float:
        """m in [0, 1] for a safety-field level ``sf`` >= 0 of ``arm``; a non-finite ``sf``
        gives 0. With ``auto``, the first call for an arm after :meth:`reset` sets its
        Delta from this ``sf`` (so that call gives m = 1)."""
        if not self.enabled:
            return 1.0
        if not math.isfinite(sf):
            return 0.0
        d1, d2 = self.delta_1, self.delta_2
        if self.auto:
            delta = self.deltas.get(arm)
            if delta is None:
                delta = self.deltas[arm] = self.auto_delta(sf)
            d1, d2 = (1.0 + self.eps) * delta, (1.0 - self.eps) * delta
        if sf <= d2:
            return 1.0
        if sf >= d1:
            return 0.0
        return (d1 - sf) / (d1 - d2)
