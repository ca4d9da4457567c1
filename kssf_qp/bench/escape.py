"""``kssf-qp bench escape``: what the escape planner costs a tick in the simulation loop.

Runs scenarios of a sweep (default the shipped ``sweeps/panda_approach.yaml``, whose hqp
block has the planner on; ``--scenarios``, default 0-7) with the sweep's ``hqp``
controller, each twice in a row in this process: with the planner as the sweep
configures it and with ``controllers.hqp.escape.enabled=false`` (the rows alone; the
order alternates from scenario to scenario, so that a slow minute of a shared machine
falls on both). In the run with the planner, :meth:`EscapePlanner.command` is timed on
every tick. The figures are over the ticks on which an obstacle or human source moves
faster than the planner's ``min_speed_mps`` (the only ticks on which it can plan; on the
others it returns at once): ``planner_us`` {median, p99, max}; ``tick_us`` {median, p99},
the simulator's tick time (kinematics, sources, controller) on those ticks; and
``tick_us_rows_alone`` {median, p99} on the ticks of the same kind of the run without
the planner (another trajectory: while the planner sends a motion the rows and the task
levels are skipped, so its ticks can be cheaper). Per scenario (``scenarios``, with
``ticks``, ``moving_ticks``, ``escape_ticks`` and ``plans``) and pooled over all
(``pooled``); ``clock``, ``wall_s``. Timings are the machine's at that moment; the
ratio ``planner_share`` (pooled planner median over pooled tick median) compares within
one run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from kssf_qp.data import SWEEPS_DIR
from kssf_qp.errors import KssfError

BENCH_NAME = "escape"
BENCH_HELP = "per-tick cost of the escape planner in the loop (shipped Panda approaches)"

#: the source kinds the planner predicts
_KINDS = ("obstacle", "human")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from kssf_qp.bench.timing import add_clock_arguments

    parser.add_argument("--spec", type=Path, default=SWEEPS_DIR / "panda_approach.yaml",
                        help="sweep file whose hqp block has the planner on (default: the "
                             "shipped sweeps/panda_approach.yaml)")
    parser.add_argument("--scenarios", default=None, metavar="A-B|I,J,...",
                        help="scenario indices: a range A-B or a comma-separated list "
                             "(default 0-7; with --quick 0-1)")
    add_clock_arguments(parser)


def scenario_indices(text: str) -> list[int]:
    """``--scenarios``: ``A-B`` (inclusive, A <= B) or distinct ``I,J,...``, indices >= 0."""
    text = str(text).strip()
    try:
        if "-" in text:
            a, b = (int(x) for x in text.split("-", 1))
            out = list(range(a, b + 1))
        else:
            out = [int(x) for x in text.split(",")]
    except ValueError:
        out = []
    if not out or min(out) < 0 or len(set(out)) != len(out):
        raise KssfError(f"--scenarios must be a range A-B with 0 <= A <= B or distinct indices "
                        f"I,J,... >= 0, got {text!r}")
    return out


def _stats(us, keys=("median", "p99", "max")) -> dict:
    us = np.asarray(us, dtype=float)
    if len(us) == 0:
        return {k: None for k in keys}
    f = {"median": np.median, "p99": lambda x: np.percentile(x, 99), "max": np.max}
    return {k: float(f[k](us)) for k in keys}


def _run(sim, clock: str, time_planner: bool) -> dict:
    """One run of ``sim`` with its controller's step (and planner) timed: per run tick,
    whether a source moved fast, the planner's time [us] (NaN where not timed) and the
    simulator's tick time [us]."""
    from kssf_qp.bench.timing import CLOCKS

    now = CLOCKS[clock]
    c = sim.controller
    ms2 = c.cfg.escape.min_speed_mps ** 2
    calls: list[tuple[bool, float]] = []  # per step call: (fast source, planner us)
    planner_us = [np.nan]
    if time_planner:
        inner = c.escape.command

        def command(*args, **kwargs):
            t0 = now()
            out = inner(*args, **kwargs)
            planner_us[0] = (now() - t0) * 1e6
            return out

        c.escape.command = command
    step = c.step

    def timed_step(inp):
        planner_us[0] = np.nan
        out = step(inp)
        fast = any(s.kind in _KINDS and s.valid and float(np.dot(s.v_o, s.v_o)) > ms2
                   for s in inp.sources)
        calls.append((fast, planner_us[0]))
        return out

    c.step = timed_step
    try:
        res = sim.run()
    finally:
        del c.step
        if time_planner:
            del c.escape.command
    tick_us = np.asarray(res.arrays["tick_us"], dtype=float)
    n = len(tick_us)
    if len(calls) < n:  # pragma: no cover - the loop steps the controller every tick
        raise KssfError(f"bench escape: {len(calls)} controller steps for {n} ticks")
    run = calls[-n:]  # the warm-up's steps come first
    fast = np.array([f for f, _ in run], dtype=bool)
    return {"fast": fast, "planner_us": np.array([p for _, p in run]), "tick_us": tick_us,
            "escape_ticks": int(res.metrics.get("escape_ticks", 0) or 0),
            "plans": int(c.escape.plans) if time_planner else 0, "result": res}


def bench_scenarios(spec_path: Path, indices: list[int], clock: str = "wall") -> dict:
    """The figures (module docstring) of scenarios ``indices`` of the sweep file."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario, scenario_task
    from kssf_qp.sweep.spec import load_sweep

    specs = {True: load_sweep(spec_path),
             False: load_sweep(spec_path, sets=[("controllers.hqp.escape.enabled", False)])}
    if "hqp" not in specs[True].controllers:
        raise KssfError(f"bench escape: {spec_path} has no hqp controller")
    bad = [i for i in indices if i >= specs[True].total]
    if bad:
        raise KssfError(f"bench escape: scenario {bad[0]} is not in {spec_path} (it has "
                        f"{specs[True].total}: indices 0-{specs[True].total - 1})")
    rows, pooled = [], {"planner": [], "tick": [], "tick_rows_alone": [], "moving": 0}
    for k, index in enumerate(indices):
        got = {}
        for on in ((True, False) if k % 2 == 0 else (False, True)):
            spec = specs[on]
            task = scenario_task(spec, make_scenario(spec, index, worker.frozen_for))
            sim = build_simulation(task, "hqp", robot=worker.robot_for(task),
                                   ground_truth=False)
            if on and sim.controller.escape is None:
                raise KssfError(f"bench escape: the hqp block of {spec_path} has the escape "
                                f"planner off (controllers.hqp.escape.enabled: false)")
            got[on] = _run(sim, clock, on)
        a, b = got[True], got[False]
        p = a["planner_us"][a["fast"]]
        p = p[np.isfinite(p)]
        t, t0 = a["tick_us"][a["fast"]], b["tick_us"][b["fast"]]
        pooled["planner"] += p.tolist()
        pooled["tick"] += t.tolist()
        pooled["tick_rows_alone"] += t0.tolist()
        pooled["moving"] += int(a["fast"].sum())
        rows.append({"index": index, "ticks": len(a["tick_us"]),
                     "moving_ticks": int(a["fast"].sum()), "escape_ticks": a["escape_ticks"],
                     "plans": a["plans"], "planner_us": _stats(p),
                     "tick_us": _stats(t, ("median", "p99")),
                     "tick_us_rows_alone": _stats(t0, ("median", "p99"))})
    pl = _stats(pooled["planner"])
    tk = _stats(pooled["tick"], ("median", "p99"))
    share = (pl["median"] / tk["median"]) if pl["median"] is not None and tk["median"] else None
    return {"sweep": specs[True].name, "spec": str(spec_path), "scenarios": rows,
            "pooled": {"moving_ticks": pooled["moving"], "planner_us": pl, "tick_us": tk,
                       "tick_us_rows_alone": _stats(pooled["tick_rows_alone"],
                                                    ("median", "p99")),
                       "planner_share": share}}


def run(args: argparse.Namespace) -> dict:
    clock = getattr(args, "clock", "wall")
    text = args.scenarios or ("0-1" if getattr(args, "quick", False) else "0-7")
    t0 = time.perf_counter()
    out = bench_scenarios(args.spec, scenario_indices(text), clock)
    for r in out["scenarios"]:
        pu, tu = r["planner_us"], r["tick_us"]
        if pu["median"] is None:
            print(f"scenario {r['index']}: no tick with a fast source")
            continue
        print(f"scenario {r['index']}: {r['moving_ticks']} ticks with a fast source, "
              f"{r['escape_ticks']} escape ticks: planner {pu['median']:.0f} us median "
              f"(p99 {pu['p99']:.0f}, max {pu['max']:.0f}), tick {tu['median']:.0f} us "
              f"(p99 {tu['p99']:.0f}); rows alone tick "
              f"{r['tick_us_rows_alone']['median']:.0f} us")
    p = out["pooled"]
    if p["planner_us"]["median"] is not None:
        print(f"pooled: planner {p['planner_us']['median']:.0f} us median (p99 "
              f"{p['planner_us']['p99']:.0f}, max {p['planner_us']['max']:.0f}) of a "
              f"{p['tick_us']['median']:.0f} us tick ({100 * p['planner_share']:.0f} %)")
    out["clock"] = clock
    out["wall_s"] = time.perf_counter() - t0
    return out
