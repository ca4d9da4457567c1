"""05 -- A closed-loop run from a task file: Panda holds its hand while a box sweeps by.

Loads ``tasks/panda_moving_obstacle.yaml`` with ``kssf_qp.scenario``, builds the
simulation (robot, sources, target trajectory, ground-truth distances from coal) with the
task-priority QP controller ``hqp`` (sec. 3 of the paper turned into QP levels: the hand
task, the evasive velocity of eqs. 11-12 relaxed by m(SF) of figs. 9-10, joint limits,
and the hard distance constraints on every level), runs it for 3.5 s at 250 Hz and prints
every run metric.

The box starts moving at t = 1 s and passes closest to the forearm and hand at about
t = 3.2 s (hqp keeps 7.9 cm), so a run shorter than about 1.5 s shows no encounter. The
fail-safe's tick budget is the task file's ``tick_budget_s`` (1 s in the shipped file, so
that a loaded machine's slow ticks do not stop a simulated run; on a robot it is the
control period, 4 ms, and a tick over it ends in a protective stop, counted in the
metrics); ``--tick-budget-s`` sets it.

Run: ``python demos/05_panda_moving_obstacle.py [--duration S] [--controller NAME]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from kssf_qp.scenario.build import build_simulation, load_task
from kssf_qp.sim.simulator import RunResult

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> RunResult:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", type=Path, default=ROOT / "tasks" / "panda_moving_obstacle.yaml")
    ap.add_argument("--controller", default="hqp",
                    help="none, pinv, hqp or a variant the task names (hqp_field_only)")
    ap.add_argument("--duration", type=float, default=3.5, help="simulated time [s]")
    ap.add_argument("--tick-budget-s", type=float, default=None,
                    help="fail-safe tick budget [s] (default: the task file's "
                         "tick_budget_s)")
    ap.add_argument("--out", type=Path, default=None, help="also save the run as .npz here")
    args = ap.parse_args(argv)
    spec = load_task(args.task)
    if args.tick_budget_s is not None:
        cfg = dict(spec.controllers.get(args.controller, {}))
        cfg["failsafe"] = {**cfg.get("failsafe", {}), "max_tick_s": args.tick_budget_s}
        spec.controllers[args.controller] = cfg
    sim = build_simulation(spec, args.controller, duration_s=args.duration)
    print(f"task {spec.name!r}: {spec.description}")
    print(f"controller {args.controller}, {sim.n_ticks} ticks of {sim.period_s * 1e3:g} ms")
    t0 = time.perf_counter()
    result = sim.run()
    print(f"simulated {sim.duration_s:g} s in {time.perf_counter() - t0:.2f} s wall time")
    for key, value in result.metrics.items():
        shown = "-" if value is None else f"{value:.6g}"
        print(f"  {key:30s} {shown}")
    d = result.arrays["d_obstacle"]
    k = int(np.nanargmin(d))
    print(f"closest approach {d[k] * 100:.1f} cm at t = {result.arrays['t'][k]:.2f} s; "
          f"m there = {result.arrays['m'][k].round(3).tolist()}")
    if args.out is not None:
        result.save(args.out)
        print(f"run written to {args.out}")
    return result


if __name__ == "__main__":
    from kssf_qp.errors import KssfError

    try:
        main()
    except KssfError as exc:  # bad input: one line, as the CLI says it
        raise SystemExit(f"error: {exc}") from None
