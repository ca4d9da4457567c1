"""Experiment #2 of the paper (sec. 4.3, fig. 16): minimum distance against arm speed.

A virtual human forearm (a box of kind ``human``) moves in a straight line toward Baxter's
right end effector with a trapezoidal velocity profile at constant orientation
(``tasks/exp2_human_arm_speeds.yaml``); the end-effector tasks are relaxed (m = 0) once
the box is near, so the right arm only evades. For each peak speed of
:data:`SPEEDS_MPS` three runs are made:

* ``frozen``: the ``none`` controller, which holds the initial pose (the robot does not
  evade; its minimum distance is set by the geometry alone);
* ``static``: the chosen controller with the static field (eq. 7, ``field.kinetic`` false);
* ``kinetostatic``: the same with the kinetostatic field (eq. 6, ``field.kinetic`` true).

The figure of merit (:data:`DEFINITION`) is the increase of the minimum robot-forearm
distance [m] (coal ground truth, the run's ``d_human``) over the frozen robot's:

    increase [%] = (d_min(controller) - d_min(frozen)) / d_min(frozen) * 100

The paper reports +6.6 % (static) and +19.3 % (kinetostatic) at its fast speed
(:data:`PAPER`); its d_min reference is not stated, so the numbers are comparable in
sign and ordering, not in value. Each run lasts until the box has stopped plus
``settle_s``; nothing is tuned toward the paper's figures.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kssf_qp.data import TASKS_DIR
from kssf_qp.errors import ConfigError
from kssf_qp.yaml_file import read_yaml

#: The task file the runs are derived from.
TASK_FILE = TASKS_DIR / "exp2_human_arm_speeds.yaml"
#: Peak speeds of the forearm [m/s], slow to fast (ISO 10218's 0.25 m/s to 1 m/s).
SPEEDS_MPS: tuple[float, ...] = (0.25, 0.5, 1.0)
#: The paper's fast-speed increases [%] (sec. 4.3).
PAPER = {"static_fast_pct": 6.6, "kinetostatic_fast_pct": 19.3}
DEFINITION = (
    "increase = (d_min(controller) - d_min(frozen robot)) / d_min(frozen robot) * 100, "
    "where d_min is the smallest coal distance between the robot and the virtual forearm "
    "over the run and 'frozen' is the `none` controller holding the initial pose, i.e. "
    "the robot does not evade"
)
CONTROLLERS = ("pinv", "hqp")
#: The index of the forearm in the task file's ``sources`` list.
FOREARM = 0


@dataclass(frozen=True)
class Exp2Run:
    """One run: peak ``speed_mps`` [m/s], ``mode`` ("frozen" | "static" |
    "kinetostatic"), ``controller`` name, ``min_distance_m`` [m], simulated
    ``t_min_s`` [s] when it occurred, simulated ``duration_s`` [s], ``protective_stops``
    (ticks with qdot = 0 commanded) and ``self_collision_pairs`` (link-source pairs acting
    between the arms in the built robot)."""

    speed_mps: float
    mode: str
    controller: str
    min_distance_m: float
    t_min_s: float
    duration_s: float
    protective_stops: int
    self_collision_pairs: int


def increase_pct(d_controller_m: float, d_frozen_m: float) -> float:
    """``(d_controller - d_frozen) / d_frozen * 100`` [%]; ``d_frozen`` must be > 0."""
    for name, d in (("d_controller_m", d_controller_m), ("d_frozen_m", d_frozen_m)):
        if not math.isfinite(d) or d < 0.0:
            raise ConfigError(f"exp2.{name}", f"must be a finite distance >= 0 m, got {d!r}")
    if d_frozen_m <= 0.0:
        raise ConfigError("exp2.d_frozen_m", "must be > 0 m (the frozen robot touches the "
                                             "forearm: choose a goal farther away)")
    return (d_controller_m - d_frozen_m) / d_frozen_m * 100.0


def read_task(task_file: str | Path = TASK_FILE) -> dict:
    """The raw mapping of the experiment's task file."""
    path = Path(task_file)
    if not path.is_file():
        raise ConfigError(str(path), "task file not found")
    raw = read_yaml(path, "task file")
    src = raw.get("sources") if isinstance(raw, dict) else None
    if not isinstance(src, list) or len(src) <= FOREARM or not isinstance(src[FOREARM], dict):
        raise ConfigError(f"{path}: sources", "must hold the forearm box as its first entry")
    motion = src[FOREARM].get("motion")
    if not isinstance(motion, dict) or motion.get("type") != "linear_trapezoid":
        raise ConfigError(f"{path}: sources[{FOREARM}].motion",
                          "must be a linear_trapezoid motion (its v_max is the speed varied)")
    return raw


def variant(raw: dict, speed_mps: float, kinetic: bool, settle_s: float) -> dict:
    """A copy of the task mapping ``raw`` with the forearm's peak speed ``speed_mps``
    [m/s], ``field.kinetic`` = ``kinetic`` and ``duration_s`` = arrival time + ``settle_s``."""
    from kssf_qp.world.motion import motion_from_config

    if not (isinstance(speed_mps, (int, float)) and math.isfinite(speed_mps) and speed_mps > 0):
        raise ConfigError("exp2.speeds_mps", f"speeds must be finite numbers > 0 m/s, got "
                                             f"{speed_mps!r}")
    out = copy.deepcopy(raw)
    out.setdefault("field", {})["kinetic"] = bool(kinetic)
    src = out["sources"][FOREARM]
    src.pop("kinetic", None)  # the task's field.kinetic decides
    src["motion"]["v_max"] = float(speed_mps)
    t_end = motion_from_config(src["motion"], f"sources[{FOREARM}].motion").t_end
    out["duration_s"] = float(t_end + settle_s)
    out["name"] = f"{raw.get('name', 'exp2')}_{speed_mps:g}mps_{'kin' if kinetic else 'static'}"
    return out


def _one_run(raw: dict, path: Path, controller: str, speed: float, mode: str) -> Exp2Run:
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.scenario.task import parse_task

    spec = parse_task(raw, path)
    sim = build_simulation(spec, controller)
    res = sim.run()
    d = res.metrics["min_distance_human_m"]
    if d is None:
        raise ConfigError(str(path), "no human-kind source was measured: the forearm box "
                                     "must have kind: human")
    d_h = np.asarray(res.arrays["d_human"], dtype=float)
    t_min = float(res.arrays["t"][int(np.nanargmin(d_h))])
    pairs = sum(len(v) for v in sim.robot.self_collision.values())
    return Exp2Run(speed, mode, controller, float(d), t_min, float(spec.duration_s),
                   int(res.metrics["protective_stops"]), int(pairs))


def run_exp2(
    controller: str = "pinv",
    out_dir: str | Path | None = None,
    *,
    speeds_mps: Sequence[float] = SPEEDS_MPS,
    task_file: str | Path = TASK_FILE,
    settle_s: float = 0.5,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run experiment #2 and return the JSON-ready result (module docstring).

    Keys: ``speeds_mps``, ``static_increase_pct``, ``kinetostatic_increase_pct`` (lists,
    one per speed), ``min_distance_m`` ``{static, kinetostatic, frozen}`` (lists [m]),
    ``t_min_s`` and ``protective_stops`` (same layout), ``definition``, ``paper``,
    ``controller``, ``task``, ``settle_s``, ``self_collision_active`` (True if the built
    robot still has arm-arm link sources although the task says ``self_collision:
    false``; the right arm is then also pushed by the left arm's links). With
    ``out_dir``, the plot ``exp2.png`` is written there (path under ``plot``).
    ``progress`` gets a line per finished run.
    """
    if controller not in CONTROLLERS:
        raise ConfigError("exp2.controller", f"must be one of {', '.join(CONTROLLERS)}, got "
                                             f"{controller!r}")
    speeds = [float(v) for v in speeds_mps]
    if not speeds:
        raise ConfigError("exp2.speeds_mps", "must hold at least one speed")
    if not (math.isfinite(settle_s) and settle_s >= 0.0):
        raise ConfigError("exp2.settle_s", f"must be a finite number >= 0 s, got {settle_s!r}")
    path = Path(task_file)
    raw = read_task(path)
    runs: dict[str, list[Exp2Run]] = {"frozen": [], "static": [], "kinetostatic": []}
    for v in speeds:
        for mode, ctrl, kinetic in (("frozen", "none", False), ("static", controller, False),
                                    ("kinetostatic", controller, True)):
            r = _one_run(variant(raw, v, kinetic, settle_s), path, ctrl, v, mode)
            runs[mode].append(r)
            if progress is not None:
                progress(f"{v:g} m/s {mode:>12}: d_min {r.min_distance_m * 100:.2f} cm")
    dist = {mode: [r.min_distance_m for r in rs] for mode, rs in runs.items()}
    result: dict[str, Any] = {
        "speeds_mps": speeds,
        "static_increase_pct": [increase_pct(d, f) for d, f in
                                zip(dist["static"], dist["frozen"], strict=True)],
        "kinetostatic_increase_pct": [increase_pct(d, f) for d, f in
                                      zip(dist["kinetostatic"], dist["frozen"], strict=True)],
        "min_distance_m": dist,
        "t_min_s": {mode: [r.t_min_s for r in rs] for mode, rs in runs.items()},
        "protective_stops": {mode: [r.protective_stops for r in rs]
                             for mode, rs in runs.items()},
        "self_collision_active": any(r.self_collision_pairs > 0 for rs in runs.values()
                                     for r in rs),
        "definition": DEFINITION,
        "paper": dict(PAPER),
        "controller": controller,
        "task": str(path),
        "settle_s": float(settle_s),
    }
    if out_dir is not None:
        from kssf_qp.plots import plot_exp2

        png = plot_exp2(speeds, result["static_increase_pct"],
                        result["kinetostatic_increase_pct"], Path(out_dir) / "exp2.png")
        result["plot"] = str(png)
    return result
