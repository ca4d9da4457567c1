"""The safety front end of a tick, shared by the field-based controllers (pinv, hqp).

In this order, each failure a protective stop (``failsafe.py``):

1. the sources through the fail-safe's tracker rules (held / invalid / stale);
2. the joint configuration must be finite (``NONFINITE_KINEMATICS``);
3. the evasion (eq. 11 per pair, summed; ``SF`` per arm; ``qdot0``, ``evasion.py``) must
   be finite (``NONFINITE_EVASION``);
4. the relaxation scalar ``m = m(SF)`` per arm (figs. 9-10, ``relaxation.py``);
5. the end-effector references (targets, holds, ruckig recovery, ``references.py``).

What follows differs: pinv applies eq. 13, hqp solves its task-priority cascade.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from kssf_qp.controllers._finite import all_finite
from kssf_qp.controllers.base import ControlInput, input_q
from kssf_qp.controllers.stops import Stop, StopReason


class Front(NamedTuple):
    """One tick's front end: ``q`` (n,), ``ev`` (``EvasionResult``), ``m`` arm -> m,
    ``refs`` (``EERefs``); ``reason`` a :class:`Stop` or None. On a stop the fields computed
    so far are set and the rest are None."""

    q: np.ndarray | None
    ev: Any
    m: dict[str, float] | None
    refs: Any
    reason: Stop | None
    sources: list | None = None  # the screened source states (held / valid)
    stacked: tuple | None = None  # their (T_wl, v_o, omega) stacked (``ScreenedSources``)


class SafetyFront:
    """Runs steps 1-5 of the module docstring with a controller's own fail-safe, evasion,
    relaxation and references objects (which keep their state across ticks)."""

    def __init__(self, failsafe: Any, evasion: Any, relaxation: Any, refs: Any,
                 arms: list[str]):
        self.failsafe, self.evasion, self.relaxation, self.refs = (failsafe, evasion,
                                                                   relaxation, refs)
        self.arms = arms

    def __call__(self, inp: ControlInput, qdot_prev: np.ndarray) -> Front:
        """The front end of tick ``inp``; ``qdot_prev`` (n,) is the last command."""
        screened = self.failsafe.screen_sources(inp.t, inp.sources)
        if screened.reason is not None:
            return Front(None, None, None, None, screened.reason)
        q = input_q(inp)
        if not all_finite(q):  # (in hqp a NaN in q would drop a position bound in the box)
            return Front(q, None, None, None, Stop(StopReason.NONFINITE_KINEMATICS))
        ev = self.evasion.compute(inp.kin, screened.sources, screened.stacked)
        if not ev.finite:
            return Front(q, ev, None, None, Stop(StopReason.NONFINITE_EVASION))
        m = {a: self.relaxation(ev.sf[a], a) for a in self.arms}
        refs = self.refs.compute(inp.kin, inp.targets, m, qdot_prev)
        return Front(q, ev, m, refs, refs.reason, screened.sources, screened.stacked)

    @staticmethod
    def stop_fields(f: Front) -> dict:
        """The ``m``/``sf``/``dp0`` of a stopped tick for ``FailSafe.stop`` (what is known)."""
        if f.m is None:
            return {}
        return {"m": f.m, "sf": f.ev.sf, "dp0": f.ev.dp0}
