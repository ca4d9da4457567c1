"""The warm-up ticks before a loop: they reach the relaxed, constrained and recovering
paths, leave no trace in the controller, and leave nothing to compile inside the loop
(checked in a fresh process with an empty numba cache)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kssf_qp.controllers.base import ControlInput
from kssf_qp.scenario.build import build_simulation
from kssf_qp.scenario.task import load_task
from kssf_qp.sim.warm_up import warm_up

TASKS = Path(__file__).resolve().parents[2] / "tasks"


@pytest.mark.parametrize("task, name", [("panda_moving_obstacle.yaml", "hqp"),
                                        ("panda_moving_obstacle.yaml", "pinv"),
                                        ("exp4_task_relaxation.yaml", "hqp")])
def test_warm_up_reaches_the_paths_a_run_reaches(task, name):
    sim = build_simulation(load_task(TASKS / task), name, duration_s=0.02, ground_truth=False)
    w = warm_up(sim.controller, sim.robot, sim.q0, sim.targets, sim.sources, sim.period_s)
    assert w.ticks == 1 + 2 * 3 and w.stops == 0
    assert w.relaxed
    if name == "hqp":
        assert w.rows and w.slack
    assert sim.controller.failsafe.protective_stops == 0
    assert sim.controller.failsafe.max_tick_s == sim.period_s or \
        sim.controller.failsafe.max_tick_s > 0  # restored, not left at inf
    assert np.isfinite(sim.controller.failsafe.max_tick_s)


@pytest.mark.parametrize("name", ["pinv", "hqp"])
def test_warm_up_leaves_no_trace(name):
    """The same ticks from a warmed-up controller and from a fresh one give the same
    commands, bit for bit (the warm-up resets state, counters and solver warm starts)."""
    spec = load_task(TASKS / "panda_moving_obstacle.yaml")
    a = build_simulation(spec, name, duration_s=0.02, ground_truth=False)
    b = build_simulation(spec, name, duration_s=0.02, ground_truth=False, robot=a.robot)
    warm_up(a.controller, a.robot, a.q0, a.targets, a.sources, a.period_s)
    b.controller.reset(b.q0.copy())
    q = a.q0.copy()
    qa = qb = np.zeros(a.robot.n)
    for k in range(40):  # the scene's box as it comes (t up to 0.16 s)
        t = 0.1 * k  # every 0.1 s: the obstacle closes in, the arm relaxes
        outs = []
        for sim, qd in ((a, qa), (b, qb)):
            kin = sim.robot.kinematics(q, qd)
            outs.append(sim.controller.step(ControlInput(
                t=t, kin=kin, targets={arm: tr(t) for arm, tr in sim.targets.items()},
                sources=[s.state(t) for s in sim.sources], q=q)))
        np.testing.assert_array_equal(outs[0].qdot, outs[1].qdot, err_msg=f"tick {k}")
        assert outs[0].m == outs[1].m
        qa, qb = outs[0].qdot, outs[1].qdot
        q = q + 0.004 * qa
    assert a.controller.failsafe.protective_stops == b.controller.failsafe.protective_stops


_CHILD = r"""
import json, sys
from numba.core import event
from kssf_qp.scenario.build import build_simulation
from kssf_qp.scenario.task import load_task
from kssf_qp.sim import simulator

ticks = {"n": None, "late": []}
class Compiles(event.Listener):
    def on_start(self, ev):
        if ticks["n"] is not None:
            d = ev.data.get("dispatcher")
            ticks["late"].append([ticks["n"], getattr(getattr(d, "py_func", None),
                                                      "__qualname__", str(d))])
    def on_end(self, ev):
        pass
event.register("numba:compile", Compiles())
task = load_task(sys.argv[1])
out = {}
for name in sys.argv[2].split(","):
    sim = build_simulation(task, name, ground_truth=False, duration_s=float(sys.argv[3]))
    step = sim.controller.step
    warm = simulator.Simulation._warm_up
    def counted(inp, _step=step):
        if ticks["n"] is not None:
            ticks["n"] += 1
        return _step(inp)
    sim.controller.step = counted
    def warm_then_count(self, _warm=warm):
        _warm(self)
        ticks["n"] = 0
    sim._warm_up = warm_then_count.__get__(sim)
    ticks["n"], ticks["late"] = None, []
    res = sim.run()
    ticks["n"] = None  # what the next controller compiles when it is built is not late
    out[name] = {"late": ticks["late"], "stops": res.metrics["protective_stops"],
                 "relaxed": float(res.arrays["m"].min()),
                 "rows": int(res.arrays["constraint_rows"].max())}
print(json.dumps(out))
"""


def test_nothing_is_compiled_inside_the_loop_on_an_empty_cache(tmp_path):
    """A fresh process with an empty numba cache runs exp4's none, pinv and hqp (the
    forearm relaxes the arm and turns the rows on from 2.7 s): every kernel compiles
    during the warm-up, none after the loop's first tick."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    proc = subprocess.run([sys.executable, "-c", _CHILD,
                           str(TASKS / "exp4_task_relaxation.yaml"), "none,pinv,hqp", "3.4"],
                          capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, r in out.items():
        if name != "none":  # (the frozen robot has no relaxation)
            assert r["relaxed"] < 1.0, (name, r)  # the run did reach the relaxed path
        assert r["late"] == [], (name, r["late"])
        assert r["stops"] == 0, (name, r)
    assert out["hqp"]["rows"] > 0
    # the same cache, read as the CLI reads it before a command: warm for the kernels the
    # run compiled, in their own directory (the cascade's, made by _jit.njit) and in the
    # shared one (the capsule distances, numba.njit directly), and as a whole after the
    # README quick start's three controllers on this task: no compile notice any more
    probe = ("from kssf_qp import _jit; print(_jit.cache_is_cold(("
             "'kssf_qp.controllers._cascade_kernels', 'kssf_qp.robot._distance_kernels')),"
             " _jit.cache_is_cold())")
    warm = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=300, env=env)
    assert warm.stdout.strip() == "False False", warm.stderr[-2000:]
