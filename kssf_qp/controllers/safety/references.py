"""The end-effector references of all arms for one tick (targets, hold, recovery).

Per arm: the target of the tick (``ControlInput.targets``), or -- for an arm without a
target -- the pose it had at the first tick after ``reset`` (hold). With recovery on
(``RecoveryConfig.enabled``) the target goes through the arm's on-line trajectory
generator (``recovery.py``, fig. 12) with ``relaxed = m < 1``; otherwise the reference
is the target itself.

A generator that fails on a tick (ruckig reports an error for some inputs: e.g. 0.19.4 on a
plain rest-to-rest 0.5 -> 0.52 m with the default limits, about once in 25,000 ticks of
the randomized Panda approaches) holds that arm's reference at the actual pose with zero
twist for the tick, the safe choice; each failure is counted in
:attr:`EEReferences.generator_failures` and logged (``kssf_qp.recovery``), never silent.
"""

from __future__ import annotations

import logging
from typing import Any, NamedTuple

import numpy as np

from kssf_qp.controllers._finite import all_finite2
from kssf_qp.controllers.base import EETarget
from kssf_qp.controllers.config import RecoveryConfig
from kssf_qp.controllers.safety.recovery import ArmRecovery
from kssf_qp.controllers.stops import Stop, StopReason

_log = logging.getLogger("kssf_qp.recovery")


class EERefs(NamedTuple):
    """``pose``: arm -> (4, 4) reference; ``twist``: arm -> (6,) [m/s, rad/s];
    ``ok``: False if a trajectory generator failed (its reference was held);
    ``reason``: a ``NONFINITE_TARGET`` :class:`Stop` when the target of an arm has
    non-finite numbers (the controller stops), else None."""

    pose: dict[str, np.ndarray]
    twist: dict[str, np.ndarray]
    ok: bool
    reason: Stop | None = None


class EEReferences:
    """Holds per-arm state (hold poses, trajectory generators) across ticks."""

    def __init__(self, arms: list[str], cfg: RecoveryConfig, period_s: float):
        self.arms = arms
        self.cfg = cfg
        self._otg = {a: ArmRecovery(cfg, period_s) for a in arms} if cfg.enabled else {}
        self._hold: dict[str, np.ndarray] = {}
        self._zero = np.zeros(6)
        #: ticks x arms on which a trajectory generator failed since construction
        self.generator_failures = 0

    def reset(self) -> None:
        self._hold = {}
        for g in self._otg.values():
            g.reset()

    def compute(self, kin: Any, targets: dict[str, EETarget], m: dict[str, float],
                qdot_prev: np.ndarray) -> EERefs:
        """References for this tick; ``qdot_prev`` (n,) the last command (actual EE twist
        ``J qdot_prev`` is the generator's current velocity while relaxed)."""
        poses, twists, ok = {}, {}, True
        for arm in self.arms:
            tgt = targets.get(arm)
            if tgt is None:
                if arm not in self._hold:
                    self._hold[arm] = np.array(kin.ee_pose(arm), dtype=float)
                T_d, tw_d = self._hold[arm], self._zero
            else:
                T_d, tw_d = tgt.pose, np.asarray(tgt.twist, dtype=float)
                if not all_finite2(T_d, tw_d):
                    stop = Stop(StopReason.NONFINITE_TARGET, arm)
                    return EERefs(poses, twists, False, stop)
            if self.cfg.enabled:
                relaxed = m.get(arm, 1.0) < 1.0
                T_a = kin.ee_pose(arm)
                tw_a = kin.ee_jacobian(arm) @ qdot_prev if relaxed else self._zero
                ref = self._otg[arm].step(T_a, tw_a, T_d, tw_d, relaxed)
                poses[arm], twists[arm] = ref.pose, ref.twist
                if not ref.ok:
                    ok = False
                    self.generator_failures += 1
                    _log.warning("trajectory generator failed for arm %s: reference held at "
                                 "the actual pose for this tick (%d failures so far)", arm,
                                 self.generator_failures)
            else:
                poses[arm], twists[arm] = T_d, tw_d
        return EERefs(poses, twists, ok)
