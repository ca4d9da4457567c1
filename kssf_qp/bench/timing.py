"""Median timing helpers for the benchmarks.

``clock="wall"`` (``time.perf_counter``) is what a caller waits; ``clock="cpu"``
(``time.process_time``, this process's CPU time) excludes time spent descheduled, which
makes figures comparable on a machine shared with other jobs.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def median_time(fn: Callable[[], object], number: int, repeat: int, clock: str = "wall") -> float:
    """Median over ``repeat`` runs of the mean time of ``number`` calls of ``fn`` [s]."""
    now = CLOCKS[clock]
    samples = []
    for _ in range(max(1, repeat)):
        t0 = now()
        for _ in range(max(1, number)):
            fn()
        samples.append((now() - t0) / max(1, number))
    return statistics.median(samples)


def calls_for(seconds_per_call: float, budget_s: float = 0.02) -> int:
    """How many calls make one repeat last about ``budget_s``."""
    return max(1, int(budget_s / max(seconds_per_call, 1e-9)))


def estimate(fn: Callable[[], object]) -> float:
    """Rough per-call time from a few calls (after one warm-up call) [s]."""
    fn()
    t0 = time.perf_counter()
    n = 0
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt > 0.005 or n >= 1000:
            return dt / n


def add_clock_arguments(parser) -> None:
    """``--clock wall|cpu`` and ``--quick``, the options of the per-tick benchmarks."""
    parser.add_argument("--clock", choices=tuple(CLOCKS), default="wall",
                        help="wall: elapsed time (default); cpu: this process's CPU time")
    parser.add_argument("--quick", action="store_true", help="few calls (a smoke test)")
