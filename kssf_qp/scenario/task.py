"""Task files: the validated YAML schema of a run, and building the objects from it.

A task file (``tasks/*.yaml``) has these top-level keys (unknown keys are rejected, every
error names its key path)::

    name: exp1_self_collision          # optional, defaults to the file name
    description: ...                   # free text
    robot: baxter                      # a shipped robot (kssf_qp/data/robots/<name>.yaml),
                                       # or a robot file's path (relative: to this file)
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
    controllers:                       # parameters per controller name
      hqp: {...}                       # a controller type: none | pinv | hqp
      hqp_field_only: {type: hqp, ...} # a named variant: any name, with its `type`
    default_controller: hqp            # a type or a variant named above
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

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from kssf_qp import config_reader as cr
from kssf_qp import data as shipped
from kssf_qp.controllers.factory import CONTROLLER_TYPES
from kssf_qp.errors import ConfigError
from kssf_qp.scenario.keypath import apply_sets
from kssf_qp.yaml_file import read_yaml_bytes as read_yaml

TOP_KEYS = (
    "name", "description", "robot", "duration_s", "period_s", "tick_budget_s", "initial_q",
    "field",
    "self_collision", "controllers", "default_controller", "targets", "sources", "metrics",
)
#: top-level keys of a sweep file that a task file never has (telling the two apart)
SWEEP_MARKERS = frozenset({"family", "task", "grid"})
_VARIANT_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")


@dataclass(frozen=True)
class FieldDefaults:
    gamma: float = 2.75
    weighting: str = "triangle"
    kinetic: bool = True


@dataclass
class TaskFile:
    """A validated task file. ``raw`` keeps the mapping for the sub-layers' parsers.

    ``controllers`` maps every controller block's name to its parameters (without
    ``type``), ``controller_types`` the same names to their type (none | pinv | hqp);
    ``sets`` the ``(key path, value)`` overrides applied to the file, ``file_sha256``
    the hash of the file's bytes (None for a task built in memory); ``origins`` maps the
    key paths of values written in from elsewhere (a sweep's grid and params) to where
    they come from (``sweeps/x.yaml: grid.KEY[1]``), which errors about them name.
    """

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
    controller_types: dict[str, str]
    default_controller: str
    targets: dict[str, Any]
    sources: list[dict]
    self_distance: bool
    distance_every: int
    raw: dict = field(repr=False, default_factory=dict)
    sets: tuple = ()
    file_sha256: str | None = None
    seed: int | None = None
    origins: dict = field(repr=False, default_factory=dict)

    @property
    def controller_names(self) -> tuple[str, ...]:
        """Every name ``run --controller`` accepts: the types, then the file's variants."""
        return (*CONTROLLER_TYPES, *(n for n in self.controllers if n not in CONTROLLER_TYPES))

    def controller_type(self, name: str, where: str = "controller") -> str:
        """The type (none | pinv | hqp) of controller ``name`` (a type or a variant)."""
        if name in self.controller_types:
            return self.controller_types[name]
        if name in CONTROLLER_TYPES:
            return name
        raise ConfigError(where, f"unknown controller {name!r}; known: "
                                 f"{', '.join(self.controller_names)}")


def resolve_robot(value: str, path: str, base: Path) -> Path:
    """A shipped robot's file (``value`` a name), else the robot file at ``value``
    relative to the task file's folder ``base``. A missing file is said as such when
    ``value`` looks like a path (ends in .yaml/.yml or holds a slash), else the error
    lists the shipped robots."""
    candidates = [shipped.ROBOTS_DIR / f"{value}.yaml", base / value]
    for c in candidates:
        if value and c.is_file():
            return c.resolve()
    if value.endswith((".yaml", ".yml")) or "/" in value:
        raise ConfigError(path, f"no such robot file {(base / value).resolve()}")
    raise ConfigError(path, f"unknown robot {value!r}; shipped robots: "
                            f"{', '.join(shipped.robot_names())} (or a robot file's path, "
                            f"relative to the task file)")


def load_task(path: str | Path, *, overrides: dict | None = None,
              sets: list[tuple[str, Any]] | None = None, seed: int | None = None) -> TaskFile:
    """Read and validate a task file (structure and values; sub-layers validate later).

    ``overrides`` replaces top-level keys; ``sets`` are ``(key path, value)`` pairs
    (``--set sources[0].motion.v_max=1.5``) applied after them, in order; ``seed`` reseeds
    the task's random parts (:func:`seed_sets`). ``path`` may also name a shipped example
    task (``panda_reach``).
    """
    path = Path(path)
    if not path.is_file() and str(path) in shipped.task_names():
        path = shipped.task_file(str(path))
    raw, data = read_yaml(path, "task file")
    if overrides:
        raw = {**raw, **overrides}
    sets = list(sets or [])
    if seed is not None:
        sets += seed_sets(raw, seed)
    spec = parse_task(raw, path, sets=sets, file_sha256=hashlib.sha256(data).hexdigest())
    spec.seed = seed
    return spec


def seed_sets(raw: Any, seed: int, where: str = "--seed") -> list[tuple[str, Any]]:
    """The key-path overrides that reseed a task's random parts with ``seed``.

    The random parts of a task are the humans' trackers (their keypoint noise and
    dropouts are drawn from the tracker's ``seed``): human source ``i`` gets ``seed + i``.
    A task without any is an error (there is nothing the seed would change).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(where, f"must be an integer >= 0, got {seed!r}")
    sources = raw.get("sources") if isinstance(raw, dict) else None
    out = []
    for i, s in enumerate(sources if isinstance(sources, list) else []):
        if isinstance(s, dict) and s.get("type") == "human" and s.get("tracker", {}) is not None:
            out.append((f"sources[{i}].tracker.seed", seed + i))
    if not out:
        raise ConfigError(where, "the task has no random parts (only a human's tracker "
                                 "draws random numbers); nothing to seed")
    return out


def parse_task(raw: Any, path: Path, *, sets: list[tuple[str, Any]] | None = None,
               file_sha256: str | None = None, origins: dict | None = None) -> TaskFile:
    """Validate a parsed task mapping read from (or standing for) ``path``; ``origins``:
    see :class:`TaskFile`."""
    p = ""
    raw = cr.mapping(raw, str(path))
    if "targets" not in raw and SWEEP_MARKERS & set(raw):
        raise ConfigError(str(path), "this is a sweep file (it has family, task or grid, no "
                                     "targets); "
                                     "kssf-qp run, compare and validate take a task file, "
                                     "kssf-qp sweep takes a sweep file")
    try:
        if sets:
            raw = apply_sets(raw, list(sets))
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
        controllers, types = _controllers(raw.get("controllers", {}) or {})
        default = cr.get_str(raw, "default_controller", p, "hqp", empty=True,
                             choices=(*CONTROLLER_TYPES,
                                      *(n for n in controllers if n not in CONTROLLER_TYPES)))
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
            controller_types=types,
            default_controller=default,
            targets=dict(targets),
            sources=list(sources),
            self_distance=cr.get_bool(mcfg, "self_distance", "metrics", True),
            distance_every=cr.get_int(mcfg, "distance_every", "metrics", 1, ge=1),
            raw=dict(raw),
            sets=tuple((str(k), v) for k, v in (sets or ())),
            file_sha256=file_sha256,
            origins=dict(origins or {}),
        )
    except ConfigError as exc:
        raise in_task(exc, path, sets or (), origins=origins or {}) from None


def in_task(exc: ConfigError, path: Path, sets, also: tuple[str, ...] = (),
            origins: dict | None = None) -> ConfigError:
    """``exc`` saying where it comes from: the ``--set`` that put the bad key or value
    there (``--set KEY (on FILE): message``, the file by its name only), else the place in
    ``origins`` (:class:`TaskFile`) that wrote it (``sweeps/x.yaml: grid.KEY[1]: message``,
    a key path below it appended), else the task file ``path`` (``path: key.path:
    message``); unchanged when its path already starts with the file or one of ``also``
    (the robot file)."""
    if exc.path.startswith((str(path), *also)):
        return exc
    if exc.path.startswith("--set "):
        return ConfigError(f"{exc.path} (on {path.name})", exc.message)
    key = _set_behind(exc.path, sets)
    if key is not None:
        return ConfigError(f"--set {key} (on {path.name})", exc.message)
    key = _set_behind(exc.path, (origins or {}).items())
    if key is not None:
        below = exc.path[len(key):] if exc.path.startswith(key) else ""
        return ConfigError(origins[key] + below, exc.message)
    return cr.in_file(exc, str(path))


def _set_behind(path: str, sets) -> str | None:
    """The ``--set`` key path that an error at key path ``path`` is about: the same path,
    or one inside the other (a bad value under a key that was set, a set key under a
    mapping that rejects it); None if no set key is."""
    if not path:
        return None
    for key, _ in sets:
        key = str(key)
        if key == path or key.startswith((path + ".", path + "[")) or path.startswith(
                (key + ".", key + "[")):
            return key
    return None


def _controllers(raw: Any) -> tuple[dict[str, dict], dict[str, str]]:
    """The ``controllers`` block: parameters (``type`` removed) and type per name.

    A block's ``type`` defaults to its name when the name is a controller type; any other
    name is a variant and must say its type.
    """
    ctrl = cr.mapping(raw, "controllers")
    params: dict[str, dict] = {}
    types: dict[str, str] = {}
    for name, block in ctrl.items():
        where = f"controllers.{name}"
        if not isinstance(name, str) or _VARIANT_NAME.fullmatch(name) is None:
            raise ConfigError(where, "a controller name must start with a letter and hold "
                                     f"only letters, digits, '_' and '-', got {name!r}")
        block = dict(cr.mapping(block or {}, where))
        if "type" in block:
            typ = cr.get_str(block, "type", where, choices=CONTROLLER_TYPES)
            if name in CONTROLLER_TYPES and typ != name:
                raise ConfigError(f"{where}.type", f"the block named {name!r} is of type "
                                                   f"{name!r}; name a variant otherwise, got "
                                                   f"{typ!r}")
        elif name in CONTROLLER_TYPES:
            typ = name
        else:
            raise ConfigError(where, f"a controller variant needs a type (one of "
                                     f"{', '.join(CONTROLLER_TYPES)}), e.g. {{type: hqp, ...}}")
        block.pop("type", None)
        params[name], types[name] = block, typ
    return params, types


WAYPOINT_KEYS = ("t", "position", "offset", "rpy")


def _check_target(tcfg: Any, path: str) -> None:
    if tcfg == "hold":
        return
    if isinstance(tcfg, str):
        raise ConfigError(path, f"must be hold or a mapping {{waypoints: [...]}}, got {tcfg!r}")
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
