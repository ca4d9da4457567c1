"""``kssf-qp bench tick-parts``: where the time of one control tick goes.

The loop of ``bench tick`` (kinematics, source states, controller step) on one of its
cases, with every compiled kernel called from Python (each call of a numba dispatcher),
Pinocchio's Jacobians and DAQP's Python entry (when the compiled call of
``backends/_daqp_c.py`` is not in use) timed at each call.
What they do not account for is the Python around them. Reported per tick: the total
(mean, and the median of the same loop untimed before), each part's mean, their sum and
its share of the total. Timing a call adds about a microsecond to it, so the parts are a
slight overestimate; a kernel called by another kernel is inside its caller's time.

JSON: ``{"case", "controller", "ticks", "tick_us": {"untimed_median", "timed_mean"},
"parts_us": {name: mean per tick}, "parts_sum_us", "parts_share"}``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

BENCH_NAME = "tick-parts"
BENCH_HELP = "where the hqp tick's time goes: compiled kernels and solvers vs the Python around"


def _patch(acc: dict, on: list) -> list:
    """Time every Python-side call of a numba dispatcher (the ``__call__`` of numba's
    ``CPUDispatcher`` class, so kernels held in attributes count too; calls from compiled
    code do not pass through it), Pinocchio's ``computeJointJacobians`` and ``daqp.solve``;
    returns the undo list."""
    import daqp
    import pinocchio as pin
    from numba.core.registry import CPUDispatcher

    base_call = CPUDispatcher.__mro__[1].__call__

    def call(self, *a, **k):
        t0 = time.perf_counter()
        r = base_call(self, *a, **k)
        if on[0]:
            key = self.py_func.__name__
            acc[key] = acc.get(key, 0.0) + time.perf_counter() - t0
        return r

    def timed(f, key):
        def g(*a, **k):
            t0 = time.perf_counter()
            r = f(*a, **k)
            if on[0]:
                acc[key] = acc.get(key, 0.0) + time.perf_counter() - t0
            return r
        return g

    undo = [(CPUDispatcher, "__call__", None)]
    CPUDispatcher.__call__ = call
    for mod, attr, key in ((pin, "computeJointJacobians", "pinocchio.computeJointJacobians"),
                           (daqp, "solve", "daqp.solve")):
        f = getattr(mod, attr)
        undo.append((mod, attr, f))
        setattr(mod, attr, timed(f, key))
    return undo


def run_tick_parts(case: str = "baxter_full", controller: str = "hqp", n_ticks: int = 2000,
                   warmup: int = 200, verbose: bool = True) -> dict:
    from kssf_qp.bench import tick as bt
    from kssf_qp.controllers.blas_threads import limit_blas_threads
    from kssf_qp.robot import RobotModel

    limit_blas_threads(1)
    robot = RobotModel.from_name("baxter" if case.startswith("baxter") else "panda")
    sources = bt._box_sources(case)
    ctrl = bt._controller(controller, case, robot, "proxsuite")
    q0 = np.asarray(robot.q_neutral, dtype=float)
    us, _, _ = bt._time_loop(robot, ctrl, sources, q0, n_ticks, warmup)
    acc: dict = {}
    on = [False]
    undo = _patch(acc, on)
    try:
        bt._time_loop(robot, ctrl, sources, q0, 10, 0)  # every wrapper in place, untimed
        on[0] = True
        timed, _, _ = bt._time_loop(robot, ctrl, sources, q0, n_ticks, 0)
        on[0] = False
    finally:
        for mod, attr, val in undo:
            if val is None:
                delattr(mod, attr)
            else:
                setattr(mod, attr, val)
    parts = {k: round(v / n_ticks * 1e6, 1) for k, v in sorted(acc.items(), key=lambda kv: -kv[1])}
    total = float(np.mean(timed))
    psum = round(sum(parts.values()), 1)
    out = {"case": case, "controller": controller, "ticks": n_ticks,
           "tick_us": {"untimed_median": round(float(np.median(us)), 1),
                       "timed_mean": round(total, 1)},
           "parts_us": parts, "parts_sum_us": psum, "parts_share": round(psum / total, 3)}
    if verbose:
        print(f"{case} {controller}: tick median {out['tick_us']['untimed_median']} us "
              f"untimed, mean {out['tick_us']['timed_mean']} us with the parts timed")
        for k, v in parts.items():
            if v >= 0.5:
                print(f"  {k:36s} {v:8.1f} us")
        print(f"  compiled kernels, solvers, Pinocchio: {psum} us = "
              f"{100 * out['parts_share']:.0f} % of the tick; the Python around them the rest")
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ticks", type=int, default=2000, help="timed ticks")
    parser.add_argument("--case", default="baxter_full",
                        choices=("baxter_full", "panda_free", "panda_box"))
    parser.add_argument("--controller", default="hqp", choices=("none", "pinv", "hqp"))


def run(args: argparse.Namespace) -> dict:
    return run_tick_parts(args.case, args.controller, n_ticks=args.ticks)
