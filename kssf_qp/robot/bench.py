"""Micro-benchmark of the per-tick kinematics (wired into ``kssf-qp bench`` by the CLI)."""

from __future__ import annotations

import time

import numpy as np

from kssf_qp.errors import KssfError


def time_kinematics(robot, n: int = 2000, *, seed: int = 0) -> float:
    """Median wall time [us] of ``robot.kinematics(q, qdot)`` over ``n`` random states.

    States are drawn once (uniform within the joint limits, velocities within the velocity
    limits) so the figure covers only the kinematics. ``n`` must be >= 1.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise KssfError(f"n must be an integer >= 1, got {n!r}")
    rng = np.random.default_rng(seed)
    m = min(int(n), 64)
    qs = rng.uniform(robot.q_min, robot.q_max, size=(m, robot.n))
    qds = rng.uniform(-robot.qdot_max, robot.qdot_max, size=(m, robot.n))
    robot.kinematics(qs[0], qds[0])  # build the plan outside the timed loop
    times = np.empty(int(n))
    clock = time.perf_counter_ns
    for i in range(int(n)):
        q, qd = qs[i % m], qds[i % m]
        t0 = clock()
        robot.kinematics(q, qd)
        times[i] = clock() - t0
    return float(np.median(times) / 1e3)
