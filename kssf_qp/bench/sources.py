"""``kssf-qp bench sources``: microseconds per danger-source state, per motion kind.

Each figure is the median (over repeats) of the mean time of one call at a new instant t
(t advances by the 250 Hz period on every call, so no memo is hit):

* ``rigid``: ``BoxSource.state(t)`` (``state_us``) and ``motion.sample(t)`` (``sample_us``)
  for each motion kind -- static, constant_twist (rotating), linear_trapezoid (while
  moving), waypoints (inside a segment);
* ``baxter_full``: ``[s.state(t) for s in sources]`` over the 7 boxes of ``bench tick``'s
  Baxter case (6 human boxes and one obstacle, constant twists), ``us_per_tick`` and
  ``us_per_source``;
* ``human``: the human of ``tasks/exp3_human_coexistence.yaml`` over the run's ticks, with
  its tracker and with ideal tracking (``tracker: null``): ``states_us`` for the eight
  ``state(t)`` calls of a tick (median and mean: a new tracker frame every ~8 ticks) and
  ``states_truth_us`` adding the eight ``true_pose(t)`` the simulator's ground truth asks.

JSON: ``{"rigid": {kind: {"state_us", "sample_us"}}, "baxter_full": {...}, "human":
{"tracked"|"ideal": {...}}, "targets": {...}, "clock"}``. ``--clock cpu`` times with this
process's CPU time (a machine shared with other jobs).
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np

from kssf_qp.bench import timing

BENCH_NAME = "sources"
BENCH_HELP = "per-tick cost of the danger sources' states (rigid motions, the tracked human)"

REPO = Path(__file__).resolve().parents[2]
PERIOD_S = 0.004
TARGETS = {"static_state_us_max": 1.5, "constant_twist_state_us_max": 1.5}


def _motions():
    from kssf_qp.world import ConstantTwist, LinearTrapezoid, Static, Waypoints
    from kssf_qp.world._checks import pose_from_config

    T = pose_from_config({"position": [1.0, 0.0, 0.3], "rpy": [0.1, 0.2, 0.3]}, "T")
    T2 = pose_from_config({"position": [1.0, 0.5, 0.3], "rpy": [0.5, 0.2, -0.3]}, "T2")
    # long-running motions: every timed call is in the moving phase
    return {
        "static": Static(T),
        "constant_twist": ConstantTwist(T, (0.1, 0.0, 0.0), (0.0, 0.2, 0.3)),
        "linear_trapezoid": LinearTrapezoid(T, 0.5, 1.0, direction=(1, 0, 0), distance=1e6),
        "waypoints": Waypoints([T, T2, T], [0.0, 1e5, 2e5]),
    }


def _per_call(fn, number: int, repeat: int, clock: str) -> float:
    """Median time [us] of ``fn(t)`` with t advancing by the period on every call."""
    k = [0]

    def call():
        k[0] += 1
        return fn(0.5 + k[0] * PERIOD_S)

    return timing.median_time(call, number, repeat, clock=clock) * 1e6


def _rigid(number: int, repeat: int, clock: str) -> dict:
    from kssf_qp.world import BoxSource

    out = {}
    for kind, motion in _motions().items():
        src = BoxSource(kind, "obstacle", (0.2, 0.2, 0.2), motion, gamma=2.0)
        out[kind] = {
            "state_us": _per_call(src.state, number, repeat, clock),
            "sample_us": _per_call(motion.sample, number, repeat, clock),
        }
    return out


def _baxter(number: int, repeat: int, clock: str) -> dict:
    from kssf_qp.bench.tick import _box_sources

    sources = _box_sources("baxter_full")
    us = _per_call(lambda t: [s.state(t) for s in sources], number, repeat, clock)
    return {"sources": len(sources), "us_per_tick": us, "us_per_source": us / len(sources)}


def _human_sources(tracker: bool):
    import yaml

    from kssf_qp.world import sources_from_config

    task = REPO / "tasks" / "exp3_human_coexistence.yaml"
    cfg = yaml.safe_load(task.read_text())
    sc = copy.deepcopy(cfg["sources"])
    if not tracker:
        for s in sc:
            if s.get("type") == "human":
                s["tracker"] = None
    return sources_from_config(sc, "sources", cfg["field"]["gamma"], base_dir=task.parent)[0]


def _human(ticks: int, clock: str) -> dict:
    now = timing.CLOCKS[clock]
    out = {}
    for label, tracker in (("tracked", True), ("ideal", False)):
        row = {}
        for key, truth in (("states_us", False), ("states_truth_us", True)):
            sources = _human_sources(tracker)
            for s in _human_sources(tracker):  # warm-up on a twin: compile/load the kernels
                s.state(0.0)
                s.true_pose(0.0)
            us = np.empty(ticks)
            for k in range(ticks):
                t = k * PERIOD_S
                t0 = now()
                [s.state(t) for s in sources]
                if truth:
                    [s.true_pose(t) for s in sources]
                us[k] = (now() - t0) * 1e6
            row[key] = {"median": float(np.median(us)), "mean": float(np.mean(us)),
                        "p99": float(np.percentile(us, 99))}  # fmt: skip
        out[label] = row
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from kssf_qp.bench.timing import add_clock_arguments

    add_clock_arguments(parser)


def run(args: argparse.Namespace) -> dict:
    clock = getattr(args, "clock", "wall")
    quick = bool(getattr(args, "quick", False))
    number, repeat = (200, 3) if quick else (5000, 9)
    t0 = time.perf_counter()
    result = {
        "rigid": _rigid(number, repeat, clock),
        "baxter_full": _baxter(number // 5, repeat, clock),
        "human": _human(300 if quick else 6500, clock),
        "targets": TARGETS,
        "period_s": PERIOD_S,
        "clock": clock,
        "quick": quick,
    }
    for kind, row in result["rigid"].items():
        print(f"{kind:17s} state {row['state_us']:6.2f} us   sample {row['sample_us']:6.2f} us")
    bx = result["baxter_full"]
    print(f"baxter_full       {bx['us_per_tick']:6.2f} us per tick, "
          f"{bx['us_per_source']:.2f} us per source")  # fmt: skip
    for label, row in result["human"].items():
        s, st = row["states_us"], row["states_truth_us"]
        print(f"human {label:8s}    states median {s['median']:6.1f} mean {s['mean']:6.1f} us;"
              f" + truth median {st['median']:6.1f} mean {st['mean']:6.1f} us")  # fmt: skip
    result["wall_s"] = time.perf_counter() - t0
    return result
