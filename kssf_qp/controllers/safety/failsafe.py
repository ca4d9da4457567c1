"""Protective stops shared by every controller.

A tick ends in a protective stop (``qdot = 0`` for that tick, counted and logged with
its :class:`~kssf_qp.controllers.stops.Stop`, the controller carries on with the next
tick) when (kind, message)

* a source is marked invalid (``SourceState.valid`` False: the tracker says its data is
  stale or non-finite) -- ``INVALID_SOURCE``, ``"invalid source <name>"``;
* a source marked valid carries non-finite numbers (``T_wl``, ``v_o``, ``omega``) and
  its last valid state is older than ``tracking_timeout_s`` (or there is none); until
  then the last valid state is held -- ``STALE_SOURCE``, ``"stale source <name>"``;
* the kinematics hand non-finite numbers -- ``NONFINITE_KINEMATICS``, ``"non-finite
  kinematics"`` (q, or the numbers pinv uses); a non-finite number in a task's rows of
  the hqp cascade (e.g. a NaN Jacobian) -- ``NONFINITE_TASK_DATA``,
  ``"non-finite task data on level <k>"``;
* an end-effector target is non-finite -- ``NONFINITE_TARGET``, ``"non-finite target
  <arm>"``;
* the evasive displacements are non-finite -- ``NONFINITE_EVASION``, ``"non-finite
  evasion"``;
* a QP level does not solve -- ``SOLVER``, ``"solver: <detail>"``;
* the command is non-finite -- ``NONFINITE_QDOT``, ``"non-finite qdot"``;
* the tick overran its budget (caller's ``tick_elapsed_s`` plus the controller's own
  measured time > ``max_tick_s``, default the period) -- ``TICK_OVERRUN``, ``"tick
  overrun <us> us > <budget> us"``.
  The first tick after ``reset`` is exempt: it builds the caches (pair layout, QP
  objects, lazy imports) and is not representative of the loop.

A stop is never silent: besides the counters (:attr:`FailSafe.protective_stops`, per kind
:attr:`FailSafe.reasons`) and :attr:`FailSafe.log`, the first tick of every run of stopped
ticks (and every change of reason within it) is a ``logging`` warning on the logger
``kssf_qp.failsafe`` naming the time and the reason; the tick that moves again logs at
INFO how many ticks were stopped. One line per episode, not per tick: a source lost for a
second at 250 Hz is one warning, not 250.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter
from typing import Any, NamedTuple

import numpy as np

from kssf_qp.controllers._finite import all_finite, all_finite3
from kssf_qp.controllers.base import ControlOutput
from kssf_qp.controllers.config import FailSafeConfig
from kssf_qp.controllers.stops import Stop, StopReason

#: at most this many (t, reason) entries are kept in :attr:`FailSafe.log`
MAX_LOG = 1000
#: the logger of protective stops (a warning when a run of stopped ticks begins)
LOGGER = logging.getLogger("kssf_qp.failsafe")


class ScreenedSources(NamedTuple):
    """Sources to use this tick (held states substituted), a stop or None, and the
    stacked ``(T_wl (E,4,4), v_o (E,3), omega (E,3))`` of ``sources`` (None on a stop)."""

    sources: list[Any]
    reason: Stop | None
    stacked: tuple | None = None


def _state_finite(s: Any) -> bool:
    return bool(
        np.all(np.isfinite(s.T_wl)) and np.all(np.isfinite(s.v_o)) and np.all(np.isfinite(s.omega))
    )


#: the stacked arrays of an empty source list (size 0: nothing in them can be written)
_NO_SOURCES = (np.zeros((0, 4, 4)), np.zeros((0, 3)), np.zeros((0, 3)))


def _stack(sources: list[Any]) -> tuple:
    if not sources:
        return _NO_SOURCES
    return (np.array([s.T_wl for s in sources], dtype=float),
            np.array([s.v_o for s in sources], dtype=float),
            np.array([s.omega for s in sources], dtype=float))


class FailSafe:
    """Counters, the stop log and the source hold-last-valid logic of one controller."""

    def __init__(self, cfg: FailSafeConfig, period_s: float):
        self.cfg = cfg
        self.max_tick_s = cfg.max_tick_s if cfg.max_tick_s is not None else period_s
        self.reset()

    def reset(self) -> None:
        self.protective_stops = 0
        self.reasons: Counter[StopReason] = Counter()
        self.log: list[tuple[float, str]] = []
        self._last_valid: dict[str, tuple[float, Any]] = {}
        self._recent: tuple[float, list] | None = None  # (t, sources) of a fast-path tick
        self._warm = False
        self._episode: StopReason | None = None  # the kind of stop of the current run
        self._episode_ticks = 0

    def screen_sources(self, t: float, sources: list[Any]) -> ScreenedSources:
        """Apply the tracker rules to the tick's sources (see the module docstring)."""
        if not sources:
            return ScreenedSources([], None, _NO_SOURCES)
        if all(getattr(s, "valid", True) for s in sources):
            st = _stack(sources)
            if all_finite3(*st):  # fast path: every source is its own last valid state
                use = list(sources)
                self._recent = (t, use)  # written into _last_valid only when needed
                return ScreenedSources(use, None, st)
        self._fold_recent()
        out = []
        for s in sources:
            if not getattr(s, "valid", True):
                return ScreenedSources(out, Stop(StopReason.INVALID_SOURCE, s.name))
            if _state_finite(s):
                self._last_valid[s.name] = (t, s)
                out.append(s)
                continue
            held = self._last_valid.get(s.name)
            if held is None or t - held[0] > self.cfg.tracking_timeout_s:
                return ScreenedSources(out, Stop(StopReason.STALE_SOURCE, s.name))
            out.append(held[1])
        return ScreenedSources(out, None, _stack(out))

    def _fold_recent(self) -> None:
        """Record the last fast-path tick's sources as their last valid states."""
        if self._recent is not None:
            t, use = self._recent
            for s in use:
                self._last_valid[s.name] = (t, s)
            self._recent = None

    def check_command(self, qdot: np.ndarray) -> Stop | None:
        if not all_finite(qdot):
            return Stop(StopReason.NONFINITE_QDOT)
        return None

    def check_time(self, elapsed_s: float) -> Stop | None:
        if not self._warm:
            self._warm = True
            return None
        if not math.isfinite(elapsed_s) or elapsed_s > self.max_tick_s:
            return Stop(StopReason.TICK_OVERRUN,
                        f"{elapsed_s * 1e6:.0f} us > {self.max_tick_s * 1e6:.0f} us")
        return None

    def finish(self, t: float, qdot: np.ndarray, elapsed_before_s: float, t0: float,
               arms: list[str], *, m: dict[str, float], sf: dict[str, float],
               dp0: np.ndarray | None, ee_ref: dict[str, np.ndarray]) -> ControlOutput:
        """The tick's output: ``qdot`` if it is finite and the tick (``elapsed_before_s``
        spent before the controller, plus the controller's time since ``t0``) stayed within
        its budget, else a protective stop. Shared by every controller."""
        reason = self.check_command(qdot)
        if reason is None:
            reason = self.check_time(elapsed_before_s + time.perf_counter() - t0)
        if reason is not None:
            return self.stop(t, reason, len(qdot), arms, t0, m=m, sf=sf, dp0=dp0)
        if self._episode is not None:
            LOGGER.info("moving again at t = %.3f s after %d stopped ticks", t,
                        self._episode_ticks)
            self._episode = None
        return ControlOutput(
            qdot=qdot, m=m, sf=sf, dp0=dp0, stopped=False, reason=None,
            protective_stops=self.protective_stops, ee_ref=ee_ref,
            solve_time_s=time.perf_counter() - t0,
        )

    def record_stop(self, t: float, reason: Stop | str) -> Stop:
        """Count a stop, keep its message in :attr:`log` and log a warning when it starts a
        run of stopped ticks or changes its kind (module docstring); a message string (the
        hqp cascade reports its failures as text) is read with :meth:`Stop.parse`."""
        stop = reason if isinstance(reason, Stop) else Stop.parse(reason)
        self.protective_stops += 1
        self.reasons[stop.reason] += 1
        if len(self.log) < MAX_LOG:
            self.log.append((float(t), stop.message))
        if stop.reason is not self._episode:
            LOGGER.warning("protective stop at t = %.3f s: %s (qdot = 0; %d since reset)",
                           t, stop.message, self.protective_stops)
            self._episode, self._episode_ticks = stop.reason, 0
        self._episode_ticks += 1
        return stop

    def stop(self, t: float, reason: Stop | str, n: int, arms: list[str], t0: float,
             m: dict[str, float] | None = None, sf: dict[str, float] | None = None,
             dp0: np.ndarray | None = None) -> ControlOutput:
        """Record a protective stop and return its output (``qdot = 0``).

        ``t0``: ``time.perf_counter()`` at the start of the controller's step.
        """
        stop = self.record_stop(t, reason)
        return ControlOutput(
            qdot=np.zeros(n),
            m=m if m is not None else {a: 0.0 for a in arms},
            sf=sf if sf is not None else {a: 0.0 for a in arms},
            dp0=dp0, stopped=True, reason=stop.message,
            protective_stops=self.protective_stops,
            solve_time_s=time.perf_counter() - t0, stop_reason=stop.reason,
        )
