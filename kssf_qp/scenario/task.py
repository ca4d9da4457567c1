"""Task files: the validated YAML schema of a run, and building the objects from it.

A task file (``tasks/*.yaml``) has these top-level keys (unknown keys are rejected, every
error names its key path)::

    name: exp1_self_collision          # optional, defaults to the file name
    description: ...                   # free text
    robot: baxter                      # robots/<name>.yaml, or a path to a robot YAML
    duration_s: 20.0                   # simulated time [s], > 0
    period_s: 0.004                    # control period [s], > 0 (250 Hz)
    tick_budget_s: 0.004               # compute time per tick before a protective stop [s]
                                       # (default: the period, as on a real-time controller)
    initial_q: {left_e1: 1.2, ...}     # joint name -> [rad]; unnamed joints: robot neutral
    field:                             # defaults for every source
      gamma: 2.75                      # eq. 2 (sec. 4.1: 1 m * 2.75 m/s)
      weighting: triangle              # triangle (eq. 8) | area
      kinetic: true                    # false: static field, eq. 7
    self_collision: true               # the other arm's links act on each arm (dual arm)
    controllers:                       # parameters per controller name (none, pinv, hqp)
      hqp: {...}
    default_controller: hqp
    targets:                           # per arm: what its end effector must do
      right:
        waypoints:                     # timed poses; `offset` is relative to the start pose
          - {t: 2.0, offset: [0.0, 0.2, 0.0]}
          - {t: 4.0, position: [0.7, -0.2, 0.3], rpy: [3.14, 0, 0]}
      left: hold                       # keep the pose at t = 0
    sources: [...]                     # obstacles, meshes, humans (see kssf_qp.world)
    metrics:
      self_distance: true              # measure arm-arm distance (dual arm)
      distance_every: 1                # ground-truth distances every k ticks

Sources and controller parameters are validated by their own layers' ``from_config``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError

TOP_KEYS = (
    "name", "description", "robot", "duration_s", "period_s", "tick_budget_s", "initial_q",
    "field",
    "self_collision", "controllers", "default_controller", "targets", "sources", "metrics",
)
CONTROLLER_NAMES = ("none", "pinv", "hqp")
REPO_ROOT = Path(__file__).resolve().parents[2]
ROBOTS_DIR = REPO_ROOT / "robots"


@dataclass(frozen=True)
class FieldDefaults:
    gamma: float = 2.75
    weighting: str = "triangle"
    kinetic: bool = True


@dataclass
class TaskFile:
    """A validated task file. ``raw`` keeps the mapping for the sub-layers' parsers."""

    path: Path
    name: str
    description: str
    robot_yaml: Path
    duration_s: float
    period_s: float
    tick_budget_s: float
    initial_q: dict[str, float]
    field: FieldDefaults
    self_collision: bool
    controllers: dict[str, dict]
    default_controller: str
    targets: dict[str, Any]
    sources: list[dict]
    self_distance: bool
    distance_every: int
    raw: dict = field(repr=False, default_factory=dict)


def resolve_robot(value: str, path: str, base: Path) -> Path:
    candidates = [ROBOTS_DIR / f"{value}.yaml", base / value, Path(value)]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    known = sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))
    raise ConfigError(path, f"unknown robot {value!r}; known: {', '.join(known)} "
                            "(or a path to a robot YAML file)")


def load_task(path: str | Path, *, overrides: dict | None = None) -> TaskFile:
    """Read and validate a task file (structure and values; sub-layers validate later)."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise ConfigError(where, "task file not found")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(where, f"not valid YAML: {exc}") from None
    if overrides:
        raw = {**raw, **overrides}
    return parse_task(raw, path)


def parse_task(raw: Any, path: Path) -> TaskFile:
    p = ""
    raw = cr.mapping(raw, str(path))
    try:
        cr.check_keys(raw, p, TOP_KEYS, required=("robot", "duration_s", "targets"))
        robot_yaml = resolve_robot(cr.get_str(raw, "robot", p, empty=True), "robot", path.parent)
        duration = cr.get_float(raw, "duration_s", p, gt=0)
        period = cr.get_float(raw, "period_s", p, 0.004, gt=0, le=1.0)
        if period > duration:
            raise ConfigError("period_s", f"must be <= duration_s ({duration:g}), "
                                          f"got {period:g}")
        initial_q = {}
        if "initial_q" in raw:
            iq = cr.mapping(raw["initial_q"], "initial_q")
            for name in iq:
                initial_q[str(name)] = cr.get_float(iq, name, "initial_q")
        fcfg = cr.mapping(raw.get("field", {}), "field")
        cr.check_keys(fcfg, "field", ("gamma", "weighting", "kinetic"))
        fdef = FieldDefaults(
            gamma=cr.get_float(fcfg, "gamma", "field", 2.75, gt=0),
            weighting=cr.get_str(fcfg, "weighting", "field", "triangle", empty=True,
                                 choices=("triangle", "area")),
            kinetic=cr.get_bool(fcfg, "kinetic", "field", True),
        )
        ctrl = cr.mapping(raw.get("controllers", {}) or {}, "controllers")
        cr.check_keys(ctrl, "controllers", CONTROLLER_NAMES)
        controllers = {k: dict(cr.mapping(v or {}, f"controllers.{k}")) for k, v in ctrl.items()}
        default = cr.get_str(raw, "default_controller", p, "hqp", empty=True,
                             choices=CONTROLLER_NAMES)
        targets = cr.mapping(raw["targets"], "targets")
        if not targets:
            raise ConfigError("targets", "must name at least one arm")
        for arm, tcfg in targets.items():
            _check_target(tcfg, f"targets.{arm}")
        sources = cr.get_list(raw, "sources", p, [])
        for i, s in enumerate(sources):
            cr.mapping(s, f"sources[{i}]")
        mcfg = cr.mapping(raw.get("metrics", {}) or {}, "metrics")
        cr.check_keys(mcfg, "metrics", ("self_distance", "distance_every"))
        return TaskFile(
            path=path,
            name=cr.get_str(raw, "name", p, path.stem, empty=True),
            description=cr.get_str(raw, "description", p, "", empty=True),
            robot_yaml=robot_yaml,
            duration_s=duration,
            period_s=period,
            tick_budget_s=cr.get_float(raw, "tick_budget_s", p, period, gt=0),
            initial_q=initial_q,
            field=fdef,
            self_collision=cr.get_bool(raw, "self_collision", p, True),
            controllers=controllers,
            default_controller=default,
            targets=dict(targets),
            sources=list(sources),
            self_distance=cr.get_bool(mcfg, "self_distance", "metrics", True),
            distance_every=cr.get_int(mcfg, "distance_every", "metrics", 1, ge=1),
            raw=dict(raw),
        )
    except ConfigError as exc:
        raise cr.in_file(exc, str(path)) from None


WAYPOINT_KEYS = ("t", "position", "offset", "rpy")


def _check_target(tcfg: Any, path: str) -> None:
    if tcfg == "hold":
        return
    cfg = cr.mapping(tcfg, path)
    cr.check_keys(cfg, path, ("waypoints",), required=("waypoints",))
    wps = cr.get_list(cfg, "waypoints", path)
    if not wps:
        raise ConfigError(f"{path}.waypoints", "must hold at least one waypoint")
    last_t = -np.inf
    for i, w in enumerate(wps):
        wp = f"{path}.waypoints[{i}]"
        cr.check_keys(w, wp, WAYPOINT_KEYS, required=("t",))
        t = cr.get_float(w, "t", wp, ge=0)
        if t <= last_t:
            raise ConfigError(f"{wp}.t", f"waypoint times must increase, got {t:g} after "
                                         f"{last_t:g}")
        last_t = t
        if "position" in w and "offset" in w:
            raise ConfigError(wp, "give either position or offset, not both")
        for key in ("position", "offset", "rpy"):
            if key in w:
                cr.get_vector(w, key, wp, 3)


def build_trajectory(tcfg: Any, T_start: np.ndarray):
    """The :class:`~kssf_qp.sim.targets.TargetTrajectory` of one arm (validated config)."""
    from kssf_qp.sim.targets import TargetTrajectory, Waypoint

    wps = [Waypoint(0.0, T_start.copy())]
    if tcfg == "hold":
        return TargetTrajectory(wps)
    for w in tcfg["waypoints"]:
        T = wps[-1].pose.copy()
        if "position" in w:
            T[:3, 3] = np.asarray(w["position"], dtype=float)
        elif "offset" in w:
            T[:3, 3] = T_start[:3, 3] + np.asarray(w["offset"], dtype=float)
        if "rpy" in w:
            T[:3, :3] = pin.rpy.rpyToMatrix(*np.asarray(w["rpy"], dtype=float))
        if float(w["t"]) == 0.0:
            wps[0] = Waypoint(0.0, T)
        else:
            wps.append(Waypoint(float(w["t"]), T))
    return TargetTrajectory(wps)
