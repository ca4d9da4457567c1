"""Experiment #2 of the paper (sec. 4.3, fig. 16): minimum distance against arm speed.

A virtual human forearm (a box of kind ``human``) moves in a straight line toward Baxter's
right end effector with a trapezoidal velocity profile at constant orientation
(``tasks/exp2_human_arm_speeds.yaml``); the end-effector tasks are relaxed (m = 0) once
the box is near, so the right arm only evades. For each peak speed of
:data:`SPEEDS_MPS` (ISO 10218's 0.25 m/s up to the 2.5 m/s walking speed of sec. 4.1)
three runs are made:

* ``frozen``: the ``none`` controller, which holds the initial pose (the robot does not
  evade; its minimum distance is set by the geometry alone: the gap at the box's goal);
* ``static``: the chosen controller with the static field (eq. 7, ``field.kinetic`` false);
* ``kinetostatic``: the same with the kinetostatic field (eq. 6, ``field.kinetic`` true).

Each requested peak speed is reached: the trapezoid's acceleration is set per speed to
``v^2 / (2 f d)`` (:func:`trapezoid_accel`, ``f`` = :data:`ACCEL_FRACTION` of the travel
``d`` spent accelerating, as much decelerating), so every profile has the same shape,
scaled in time. With the task file's fixed 2 m/s^2 over 0.6 m the peak would be capped
at 1.095 m/s. The speed actually reached is measured from the box poses the run
recorded (``reached_speeds_mps``).

The figure of merit (:data:`DEFINITION`) is the increase of the minimum robot-forearm
distance [m] (coal ground truth, the run's ``d_human``) over the frozen robot's:

    increase [%] = (d_min(controller) - d_min(frozen)) / d_min(frozen) * 100

The paper reports +6.6 % (static) and +19.3 % (kinetostatic) at its fast speed
(:data:`PAPER`) without stating the reference, the speeds or the gap; a percentage over
the frozen robot scales with 1 / d_min(frozen), so the frozen robot's distance is
reported beside it (``frozen_final_distance_m``), with the absolute increases
(``increase_cm``), the kinetostatic over the static run (``kinetostatic_over_static_pct``)
and each field's fastest over its slowest run (``fast_over_slow_pct``). After each
kinetostatic run the ticks at which the field's gradient pointed toward the forearm at
some control point are counted from the recorded poses (``reversed_gradient_ticks``,
:mod:`kssf_qp.field.reversal`). Each run lasts until the box has stopped plus
``settle_s``; nothing is tuned toward the paper's figures.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from kssf_qp.data import TASKS_DIR
from kssf_qp.errors import ConfigError
from kssf_qp.yaml_file import read_yaml

#: The task file the runs are derived from.
TASK_FILE = TASKS_DIR / "exp2_human_arm_speeds.yaml"
#: Peak speeds of the forearm [m/s]: ISO 10218's 0.25 m/s to the walking speed 2.5 m/s.
SPEEDS_MPS: tuple[float, ...] = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5)
#: Fraction of the travel spent accelerating (and the same decelerating).
ACCEL_FRACTION = 0.25
#: The paper's fast-speed increases [%] (sec. 4.3).
PAPER = {"static_fast_pct": 6.6, "kinetostatic_fast_pct": 19.3}
DEFINITION = (
    "increase = (d_min(controller) - d_min(frozen robot)) / d_min(frozen robot) * 100, "
    "where d_min is the smallest coal distance between the robot and the virtual forearm "
    "over the run and 'frozen' is the `none` controller holding the initial pose, i.e. "
    "the robot does not evade"
)
CONTROLLERS = ("pinv", "hqp")
MODES = ("frozen", "static", "kinetostatic")
#: The index of the forearm in the task file's ``sources`` list.
FOREARM = 0
#: Profiles for the figure keep every this many ticks (50 Hz at the task's 250 Hz).
PROFILE_EVERY = 5


@dataclass(frozen=True)
class Exp2Run:
    """One run: peak ``speed_mps`` requested and ``reached_speed_mps`` (from the recorded
    box poses) [m/s], ``accel_mps2`` of the trapezoid, ``mode`` ("frozen" | "static" |
    "kinetostatic"), ``controller`` name, ``min_distance_m`` and ``final_distance_m`` [m],
    simulated ``t_min_s`` [s] when the minimum occurred, ``duration_s`` [s],
    ``protective_stops`` (ticks with qdot = 0 commanded), ``self_collision_pairs``
    (link-source pairs acting between the arms), ``reversed_gradient_ticks`` (ticks at
    which the kinetostatic gradient pointed toward the forearm at some control point;
    0 for the static field), ``ee_speed_at_arrival_mps`` (the right end effector's speed
    when the forearm comes to rest) and ``profile`` (time series for the figure)."""

    speed_mps: float
    reached_speed_mps: float
    accel_mps2: float
    mode: str
    controller: str
    min_distance_m: float
    final_distance_m: float
    t_min_s: float
    duration_s: float
    protective_stops: int
    self_collision_pairs: int
    reversed_gradient_ticks: int
    ee_speed_at_arrival_mps: float
    profile: dict = field(repr=False, compare=False)


def increase_pct(d_controller_m: float, d_frozen_m: float) -> float:
    """``(d_controller - d_frozen) / d_frozen * 100`` [%]; ``d_frozen`` must be > 0."""
    for name, d in (("d_controller_m", d_controller_m), ("d_frozen_m", d_frozen_m)):
        if not math.isfinite(d) or d < 0.0:
            raise ConfigError(f"exp2.{name}", f"must be a finite distance >= 0 m, got {d!r}")
    if d_frozen_m <= 0.0:
        raise ConfigError("exp2.d_frozen_m", "must be > 0 m (the frozen robot touches the "
                                             "forearm: choose a goal farther away)")
    return (d_controller_m - d_frozen_m) / d_frozen_m * 100.0


def trapezoid_accel(speed_mps: float, distance_m: float,
                    accel_fraction: float = ACCEL_FRACTION) -> float:
    """The acceleration [m/s^2] whose trapezoid over ``distance_m`` reaches ``speed_mps``
    after ``accel_fraction`` of the distance: ``v^2 / (2 f d)``; ``f`` in (0, 0.5]."""
    if not (math.isfinite(accel_fraction) and 0.0 < accel_fraction <= 0.5):
        raise ConfigError("exp2.accel_fraction", f"must be in (0, 0.5], got {accel_fraction!r}")
    if not (math.isfinite(distance_m) and distance_m > 0.0):
        raise ConfigError("exp2.travel_m", f"must be a finite distance > 0 m, got "
                                           f"{distance_m!r}")
    return speed_mps * speed_mps / (2.0 * accel_fraction * distance_m)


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
    if not isinstance(motion.get("distance"), (int, float)):
        raise ConfigError(f"{path}: sources[{FOREARM}].motion.distance",
                          "must be given (direction + distance): the travel is varied")
    return raw


def variant(raw: dict, speed_mps: float, kinetic: bool, settle_s: float,
            accel_fraction: float | None = ACCEL_FRACTION,
            travel_m: float | None = None) -> dict:
    """A copy of the task mapping ``raw`` with the forearm's peak speed ``speed_mps``
    [m/s], its acceleration from :func:`trapezoid_accel` (``accel_fraction`` None: the
    task file's ``a_max``), its travel ``travel_m`` [m] (None: the task's distance),
    ``field.kinetic`` = ``kinetic`` and ``duration_s`` = arrival time + ``settle_s``."""
    from kssf_qp.world.motion import motion_from_config

    if not (isinstance(speed_mps, (int, float)) and math.isfinite(speed_mps) and speed_mps > 0):
        raise ConfigError("exp2.speeds_mps", f"speeds must be finite numbers > 0 m/s, got "
                                             f"{speed_mps!r}")
    out = copy.deepcopy(raw)
    out.setdefault("field", {})["kinetic"] = bool(kinetic)
    src = out["sources"][FOREARM]
    src.pop("kinetic", None)  # the task's field.kinetic decides
    motion = src["motion"]
    if travel_m is not None:
        motion["distance"] = float(travel_m)
    motion["v_max"] = float(speed_mps)
    if accel_fraction is not None:
        motion["a_max"] = trapezoid_accel(speed_mps, float(motion["distance"]), accel_fraction)
    t_end = motion_from_config(motion, f"sources[{FOREARM}].motion").t_end
    out["duration_s"] = float(t_end + settle_s)
    out["name"] = f"{raw.get('name', 'exp2')}_{speed_mps:g}mps_{'kin' if kinetic else 'static'}"
    return out


def _box_speed(source_T: np.ndarray, dt: float) -> np.ndarray:
    """(T,) speed of the forearm's origin from the recorded poses (backward differences)."""
    p = source_T[:, FOREARM, :3, 3]
    v = np.zeros(len(p))
    v[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    return v


def reversed_gradient_ticks(arrays: dict, forearm_field, dt: float) -> int:
    """Ticks at which, at some control point, the kinetostatic field of the forearm had
    CSF > 0 and its gradient's component away from the box was negative, i.e. eq. 11
    pushed the point toward the box. Post hoc from the recorded poses: the relative
    velocity by backward differences, capped as the controllers cap it
    (``gamma / (|u| + R)``, eq. 2)."""
    from kssf_qp.field import gradient_reversal_speed

    T_wl = arrays["source_T"][:, FOREARM]            # (T, 4, 4), pure translation
    cp = arrays["cp_pos"]                              # (T, P, 3)
    v_box = np.zeros((len(cp), 3))
    v_box[1:] = np.diff(T_wl[:, :3, 3], axis=0) / dt
    v_cp = np.zeros_like(cp)
    v_cp[1:] = np.diff(cp, axis=0) / dt
    R = T_wl[:, :3, :3]
    r = np.einsum("tji,tpj->tpi", R, cp - T_wl[:, None, :3, 3]).reshape(-1, 3)
    v = np.einsum("tji,tpj->tpi", R, v_cp - v_box[:, None]).reshape(-1, 3)
    u = np.linalg.norm(r - forearm_field.m1, axis=1)
    cap = forearm_field.gamma / (u + forearm_field.bounding_radius)
    speed = np.linalg.norm(v, axis=1)
    v = v * np.minimum(1.0, cap / np.maximum(speed, 1e-300))[:, None]
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 0.0
    rev = np.zeros(len(r), dtype=bool)
    s_star = gradient_reversal_speed(forearm_field, r[moving], v[moving])
    csf = forearm_field.value(r[moving], v[moving])
    rev[moving] = (speed[moving] > s_star) & (csf > 0.0)
    return int(rev.reshape(cp.shape[:2]).any(axis=1).sum())


def _one_run(raw: dict, path: Path, controller: str, speed: float, mode: str,
             robot=None) -> Exp2Run:
    from kssf_qp.field import SafetyField
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.scenario.task import parse_task
    from kssf_qp.world.motion import motion_from_config

    spec = parse_task(raw, path)
    sim = build_simulation(spec, controller, robot=robot)
    res = sim.run()
    d = res.metrics["min_distance_human_m"]
    if d is None:
        raise ConfigError(str(path), "no human-kind source was measured: the forearm box "
                                     "must have kind: human")
    a = res.arrays
    dt = float(spec.period_s)
    d_h = np.asarray(a["d_human"], dtype=float)
    t_min = float(a["t"][int(np.nanargmin(d_h))])
    pairs = sum(len(v) for v in sim.robot.self_collision.values())
    box = raw["sources"][FOREARM]
    reversed_ticks = 0
    if mode == "kinetostatic":
        fld = raw.get("field", {})
        forearm = SafetyField.box(np.asarray(box["size"], float), float(fld["gamma"]),
                                  fld.get("weighting", "triangle"))
        reversed_ticks = reversed_gradient_ticks(a, forearm, dt)
    v_box = _box_speed(a["source_T"], dt)
    right = [arm.name for arm in sim.robot.arms].index("right")
    ee = a["ee_pos"][:, right]
    v_ee = np.zeros(len(ee))
    v_ee[1:] = np.linalg.norm(np.diff(ee, axis=0), axis=1) / dt
    k = slice(None, None, PROFILE_EVERY)
    profile = {"t": a["t"][k].tolist(), "box_speed_mps": v_box[k].tolist(),
               "ee_speed_mps": v_ee[k].tolist(), "distance_m": d_h[k].tolist()}
    final = d_h[np.isfinite(d_h)]
    arrive = round(motion_from_config(box["motion"], "motion").t_end / dt)
    return Exp2Run(speed, float(v_box.max()), float(box["motion"]["a_max"]), mode, controller,
                   float(d), float(final[-1]), t_min, float(spec.duration_s),
                   int(res.metrics["protective_stops"]), int(pairs), reversed_ticks,
                   float(v_ee[min(arrive, len(v_ee) - 1)]), profile)


def recorded_path(path: str | Path) -> str:
    """How a result file names the task file it ran: relative to the working directory
    when the file is below it (``tasks/exp2_human_arm_speeds.yaml``), else its file name,
    so that the record does not depend on where the checkout lives."""
    p = Path(path).absolute()
    try:
        return p.relative_to(Path.cwd().absolute()).as_posix()
    except ValueError:
        return p.name


def _pct(a: float, b: float) -> float:
    return (a - b) / b * 100.0


def run_exp2(
    controller: str = "pinv",
    out_dir: str | Path | None = None,
    *,
    speeds_mps: Sequence[float] = SPEEDS_MPS,
    task_file: str | Path = TASK_FILE,
    settle_s: float = 0.5,
    accel_fraction: float | None = ACCEL_FRACTION,
    travel_m: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run experiment #2 and return the JSON-ready result (module docstring).

    Keys: ``speeds_mps`` (requested) and ``reached_speeds_mps``, ``accel_mps2``,
    ``static_increase_pct``, ``kinetostatic_increase_pct`` (lists, one per speed),
    ``increase_cm`` ``{static, kinetostatic}``, ``kinetostatic_over_static_pct``,
    ``fast_over_slow_pct`` ``{frozen, static, kinetostatic}``, ``min_distance_m`` and
    ``final_distance_m`` ``{frozen, static, kinetostatic}`` (lists [m]),
    ``frozen_final_distance_m`` (list [m]), ``t_min_s`` and ``protective_stops`` (same
    layout), ``reversed_gradient_ticks`` (kinetostatic runs, list),
    ``ee_speed_at_arrival_mps`` (the right end effector's speed when the forearm comes to
    rest, same layout as ``t_min_s``), ``definition``,
    ``paper``, ``controller``, ``task``, ``settle_s``, ``accel_fraction``, ``travel_m``,
    ``period_s``, ``self_collision_active`` (True if the built robot still has arm-arm
    link sources although the task says ``self_collision: false``), ``profiles``
    (``{mode: [per speed {t, box_speed_mps, ee_speed_mps, distance_m}]}``, every
    :data:`PROFILE_EVERY` ticks). ``accel_fraction`` None keeps the task file's
    ``a_max`` (the peak speed may then not be reached); ``travel_m`` None keeps its
    distance. With ``out_dir``, ``exp2.png`` (increase vs speed) and ``exp2_fig16.png``
    (time profiles) are written there (paths under ``plots``). ``progress`` gets a line
    per finished run.
    """
    from kssf_qp.scenario.build import build_robot
    from kssf_qp.scenario.task import parse_task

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
    variants = {(v, m): variant(raw, v, m == "kinetostatic", settle_s, accel_fraction,
                                travel_m) for v in speeds for m in MODES}
    spec0 = parse_task(variants[(speeds[0], "frozen")], path)
    robot = build_robot(spec0)  # one model for every run: same robot, field, self_collision
    runs: dict[str, list[Exp2Run]] = {m: [] for m in MODES}
    for v in speeds:
        for mode in MODES:
            ctrl = "none" if mode == "frozen" else controller
            r = _one_run(variants[(v, mode)], path, ctrl, v, mode, robot)
            runs[mode].append(r)
            if progress is not None:
                progress(f"{v:g} m/s (reached {r.reached_speed_mps:.3f}) {mode:>12}: "
                         f"d_min {r.min_distance_m * 100:.2f} cm")
    dist = {mode: [r.min_distance_m for r in rs] for mode, rs in runs.items()}
    fz = dist["frozen"]
    result: dict[str, Any] = {
        "speeds_mps": speeds,
        "reached_speeds_mps": [r.reached_speed_mps for r in runs["frozen"]],
        "accel_mps2": [r.accel_mps2 for r in runs["frozen"]],
        "static_increase_pct": [increase_pct(d, f) for d, f in
                                zip(dist["static"], fz, strict=True)],
        "kinetostatic_increase_pct": [increase_pct(d, f) for d, f in
                                      zip(dist["kinetostatic"], fz, strict=True)],
        "increase_cm": {m: [(d - f) * 100 for d, f in zip(dist[m], fz, strict=True)]
                        for m in ("static", "kinetostatic")},
        "kinetostatic_over_static_pct": [_pct(k, s) for k, s in
                                         zip(dist["kinetostatic"], dist["static"], strict=True)],
        "fast_over_slow_pct": {m: _pct(dist[m][-1], dist[m][0]) for m in MODES},
        "min_distance_m": dist,
        "final_distance_m": {mode: [r.final_distance_m for r in rs] for mode, rs in runs.items()},
        "frozen_final_distance_m": [r.final_distance_m for r in runs["frozen"]],
        "t_min_s": {mode: [r.t_min_s for r in rs] for mode, rs in runs.items()},
        "protective_stops": {mode: [r.protective_stops for r in rs]
                             for mode, rs in runs.items()},
        "reversed_gradient_ticks": [r.reversed_gradient_ticks for r in runs["kinetostatic"]],
        "ee_speed_at_arrival_mps": {mode: [r.ee_speed_at_arrival_mps for r in rs]
                             for mode, rs in runs.items()},
        "self_collision_active": any(r.self_collision_pairs > 0 for rs in runs.values()
                                     for r in rs),
        "definition": DEFINITION,
        "paper": dict(PAPER),
        "controller": controller,
        "task": recorded_path(path),
        "settle_s": float(settle_s),
        "accel_fraction": accel_fraction,
        "travel_m": float(raw["sources"][FOREARM]["motion"]["distance"]
                          if travel_m is None else travel_m),
        "period_s": float(spec0.period_s),
        "profiles": {mode: [r.profile for r in rs] for mode, rs in runs.items()},
    }
    if out_dir is not None:
        from kssf_qp.plots import plot_exp2
        from kssf_qp.reproduce.figures import plot_exp2_profiles

        out = Path(out_dir)
        png = plot_exp2(speeds, result["static_increase_pct"],
                        result["kinetostatic_increase_pct"], out / "exp2.png")
        fig16 = plot_exp2_profiles(result, out / "exp2_fig16.png")
        result["plots"] = [str(png), str(fig16)]
    return result
