"""Pacing a simulation to wall time, so that a live view shows it as it would happen.

The simulator runs as fast as it can; called after every tick with the tick's simulated
time ``t`` [s], a :class:`WallClockPacer` sleeps until ``t + period`` seconds of wall time
have passed since the first tick. A tick that computed longer than the period is not
made up for by later ones sleeping less than zero; the run then lags wall time, and
``lag_s`` says by how much at the end.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class WallClockPacer:
    """Sleep so that simulated time advances no faster than wall time.

    ``period_s``: the control period [s] (> 0). ``clock``/``sleep``: the monotonic clock
    and sleep function (replaceable in tests).
    """

    def __init__(self, period_s: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.period_s = float(period_s)
        self._clock = clock
        self._sleep = sleep
        self._start: float | None = None
        #: wall time behind simulated time after the last call [s] (0 when on time)
        self.lag_s = 0.0

    def __call__(self, t: float) -> None:
        now = self._clock()
        if self._start is None:
            self._start = now - t
        due = self._start + t + self.period_s
        if due > now:
            self._sleep(due - now)
            self.lag_s = 0.0
        else:
            self.lag_s = now - due
