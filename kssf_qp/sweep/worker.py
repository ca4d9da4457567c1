"""What runs on a sweep worker: scenarios in, rows out, with start-up done once per process.

A worker process keeps, per robot file and field settings, the loaded
:class:`~kssf_qp.robot.RobotModel` (URDF, meshes, field libraries: seconds to load) and,
per initial posture, the :class:`~kssf_qp.sweep.frozen.FrozenRobot` the families aim at;
numba kernels compile or load once per process. :func:`run_scenario` then builds each
scenario's simulations on the cached model and returns one row per controller. The same
function serves the serial path, a ``LocalCluster`` and a remote ``dask worker``.
"""

from __future__ import annotations

import os
import time
import traceback
from typing import Any

import numpy as np

from kssf_qp.errors import KssfError

#: How a sweep measures: exact minima only, convex robot meshes as their hulls (the rows
#: need the minima; see MinimumGroundTruth and CollisionChecker).
GROUND_TRUTH = {"ground_truth": "minimum", "convex_meshes": True}

_ROBOTS: dict[tuple, Any] = {}
_FROZEN: dict[tuple, Any] = {}


def _robot_key(task) -> tuple:
    return (str(task.robot_yaml), task.field.gamma, task.field.weighting, task.self_collision)


def robot_for(task):
    """The cached robot model of a task (built on first use in this process)."""
    from kssf_qp.scenario.build import build_robot

    key = _robot_key(task)
    if key not in _ROBOTS:
        _ROBOTS[key] = build_robot(task)
    return _ROBOTS[key]


def frozen_for(task):
    """The cached frozen robot of a task's robot at its initial posture."""
    from kssf_qp.scenario.build import initial_q
    from kssf_qp.sweep.frozen import FrozenRobot

    robot = robot_for(task)
    q0 = initial_q(task, robot)
    key = (*_robot_key(task), tuple(round(float(x), 12) for x in q0))
    if key not in _FROZEN:
        _FROZEN[key] = FrozenRobot(robot, q0)
    return _FROZEN[key]


def warm_up(spec) -> float:
    """Load the robot and compile the kernels of every controller in this process (a
    0.05 s run of scenario 0). Returns the seconds it took."""
    t0 = time.perf_counter()
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep.scenario import make_scenario, scenario_task

    sc = make_scenario(spec, 0, frozen_for)
    task = scenario_task(spec, sc)
    for name in spec.controllers:
        build_simulation(task, name, robot=robot_for(task), duration_s=0.05,
                         **GROUND_TRUTH).run()
    return time.perf_counter() - t0


def run_scenario(spec, index: int) -> list[dict]:
    """The rows of scenario ``index``: one per controller of the sweep, each with the
    scenario's parameters, every metric, the link nearest a source at the clearance minimum
    (``closest_link``, :func:`closest_link`), the first protective stop (``first_stop``, None
    without), the wall time of the run (``sim_wall_s``), the worker's process id and
    ``error`` (None, or the one-line error that stopped this scenario)."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep.scenario import make_scenario, scenario_task

    head = {"index": int(index)}
    try:
        sc = make_scenario(spec, index, frozen_for)
        task = scenario_task(spec, sc)
        robot = robot_for(task)
    except KssfError as exc:
        return [{**head, "controller": n, "error": f"scenario {index}: {exc}"}
                for n in spec.controllers]
    head.update(cell=sc.cell, replicate=sc.replicate)
    rows = []
    for name in spec.controllers:
        row = {**head, "controller": name, "controller_type": task.controller_type(name),
               **sc.params}
        try:
            t0 = time.perf_counter()
            sim = build_simulation(task, name, robot=robot, **GROUND_TRUTH)
            result = sim.run()
            row.update(result.metrics)
            row["closest_link"] = closest_link(sim, result)
            row["first_stop"] = (f"t={result.stop_log[0][0]:.3f} s: {result.stop_log[0][1]}"
                                 if result.stop_log else None)
            row["sim_wall_s"] = time.perf_counter() - t0
            row["error"] = None
        except KssfError as exc:
            row["error"] = f"scenario {index}: {exc}"
        except Exception as exc:  # a defect, not bad input: keep the trace in the row
            row["error"] = (f"scenario {index}: {type(exc).__name__}: {exc} "
                            f"{traceback.format_exc(limit=3)!r}")
        row["worker_pid"] = os.getpid()
        rows.append(row)
    return rows


def closest_link(sim, result) -> str | None:
    """The robot link nearest a danger source at the run's clearance minimum (the link in
    contact for a contact; None without a measured source): coal on every link's geometry
    at the tick and source that hold the minimum. A sweep's distance series may hold the
    minimum also at ticks where it is only a lower bound (the measure's cutoff); its ground
    truth knows the tick it measured exactly (``MinimumGroundTruth.argmin``). A ground truth
    that measures every tick holds exact values only, so its first tick at the minimum is
    one where it is reached."""
    d = result.arrays["d_source"]
    if sim.ground_truth is None or not np.isfinite(d).any():
        return None
    gt = sim.ground_truth
    k, s = (int(x) for x in np.argwhere(d == np.nanmin(d))[0])
    exact = getattr(gt, "argmin", None)  # MinimumGroundTruth: the call of each minimum
    if exact is not None and exact[s] >= 0:
        k = int(exact[s]) * sim.distance_every
    return gt.checker.closest_link(result.arrays["q"][k], result.arrays["source_T"][k], s)[1]

