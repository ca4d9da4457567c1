"""A small terminal progress bar for anything that runs longer than a second.

Draws on stderr only when it is a terminal (or when forced), at most 10 times a second,
so that it costs nothing measurable inside the simulation loop.
"""

from __future__ import annotations

import sys
import time


class ProgressBar:
    def __init__(self, label: str, *, stream=None, enabled: bool | None = None,
                 width: int = 30):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", lambda: False)()
        self.enabled = isatty if enabled is None else enabled
        self.width = width
        self._start = time.monotonic()
        self._last = 0.0

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        frac = done / total if total else 1.0
        filled = int(self.width * frac)
        elapsed = now - self._start
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}%  "
                          f"{elapsed:5.1f}s elapsed, {eta:5.1f}s left")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
