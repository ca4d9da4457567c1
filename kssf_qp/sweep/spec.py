"""Sweep files: the validated YAML schema of a sweep (docs/SWEEPS.md is the reference).

::

    name: panda_approach             # optional, defaults to the file name
    description: ...
    seed: 1                          # every scenario follows from (seed, index)
    n: 1000                          # scenarios (per grid cell)
    controllers: [none, pinv, hqp]   # types or variants named in the base task
    task: ../tasks/panda_moving_obstacle.yaml   # base task (relative to this file)
    family:                          # optional: generated sources (replace the task's)
      type: approach                 # approach | reach | obstacle
      ...
    robot: panda                     # only with a family and no task: a default task
    duration_s: 3.0                  # optional: fixes every scenario's duration [s]
    params:                          # randomized task-file values, by key path
      controllers.hqp.evasion.k_v: {uniform: [0.05, 0.3]}
    grid:                            # parameter study: every combination, n scenarios each
      controllers.hqp.relaxation.delta: [6.0, 12.0]
    speed_bands: [0.5, 1.0, 1.5]     # summary bands of the approach speed [m/s]

Scenario ``index`` in ``[0, n * cells)`` is grid cell ``index // n`` and replicate
``index % n``; the replicate's draws (family and params) come from generators seeded by
``(seed, replicate)``, so every grid cell sees the same encounters.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError
from kssf_qp.scenario.keypath import parse_path
from kssf_qp.scenario.task import SWEEP_MARKERS, parse_task, read_yaml, resolve_robot
from kssf_qp.scenario.task import TOP_KEYS as TASK_KEYS
from kssf_qp.sweep.draws import Distribution
from kssf_qp.sweep.families import FAMILIES, family_from_config

TOP_KEYS = ("name", "description", "seed", "n", "controllers", "task", "family", "robot",
            "duration_s", "params", "grid", "speed_bands")
DEFAULT_SPEED_BANDS = (0.5, 1.0, 1.5)
#: a sweep file's keys that a task file does not have (``--set`` cannot reach them)
SWEEP_ONLY_KEYS = tuple(k for k in TOP_KEYS if k not in TASK_KEYS)


@dataclass
class SweepSpec:
    """A validated sweep file; ``base`` is the base task's parsed mapping and ``base_path``
    the path its errors and relative file names are resolved against."""

    path: Path
    name: str
    description: str
    seed: int
    n: int
    controllers: tuple[str, ...]
    base: dict
    base_path: Path
    family: Any
    duration_s: float | None
    params: dict[str, Distribution]
    grid: dict[str, list]
    speed_bands: tuple[float, ...]
    sets: tuple = ()
    file_sha256: str = ""
    raw: dict = field(repr=False, default_factory=dict)

    @property
    def cells(self) -> list[dict[str, Any]]:
        """The grid cells: one ``{key path: value}`` per combination (``[{}]`` without grid)."""
        keys = list(self.grid)
        return [dict(zip(keys, vals, strict=True))
                for vals in itertools.product(*(self.grid[k] for k in keys))]

    def origins(self, cell: int) -> dict[str, str]:
        """Where grid cell ``cell``'s values and the params' values come from, by key path:
        ``{"controllers.hqp.evasion.k_v": "sweeps/x.yaml: params.controllers.hqp...",
        "<grid key>": "sweeps/x.yaml: grid.<grid key>[j]"}`` (``j`` the value's position on
        its axis), the names errors about them give (:attr:`TaskFile.origins`)."""
        out = {k: f"{self.path}: params.{k}" for k in self.params}
        axes = itertools.product(*(range(len(v)) for v in self.grid.values()))
        position = next(itertools.islice(axes, cell, None))
        out.update({k: f"{self.path}: grid.{k}[{j}]"
                    for k, j in zip(self.grid, position, strict=True)})
        return out

    @property
    def total(self) -> int:
        """Number of scenarios: ``n`` per grid cell."""
        return self.n * len(self.cells)

    @property
    def identity(self) -> str:
        """A hash of everything that decides a scenario's content (not ``n``): an output
        directory holds rows of one identity only, so ``--n`` may grow a finished sweep."""
        body = {k: v for k, v in self.raw.items() if k != "n"}
        blob = json.dumps({"sweep": body, "base": self.base, "sets": list(self.sets)},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def load_sweep(path: str | Path, *, n: int | None = None,
               sets: list[tuple[str, Any]] | None = None,
               controllers: list[str] | None = None, seed: int | None = None) -> SweepSpec:
    """Read and validate a sweep file; ``n`` overrides its ``n``, ``controllers`` its
    ``controllers`` (``--controllers``), ``seed`` its ``seed`` (``--seed``: other draws of
    the same family), ``sets`` (``--set``) are applied to every scenario's task. Errors
    name the file and the key path."""
    path = Path(path)
    where = str(path)
    if n is not None:
        cr.integer(n, "--n", ge=1)
    for key, _ in sets or ():
        head = parse_path(key, f"--set {key}")[0]
        if head in SWEEP_ONLY_KEYS:
            rest = ", ".join(k for k in SWEEP_ONLY_KEYS if k not in ("family", "grid", "params"))
            raise ConfigError(f"--set {key}", "--set on a sweep sets keys of its base task "
                                              "(e.g. controllers.hqp.evasion.k_v=0.1); family, "
                                              f"grid and params keys (and {rest}) are edited "
                                              f"in the sweep file {path}")
    raw, data = read_yaml(path, "sweep file")
    raw = cr.mapping(raw, where)
    if "targets" in raw and not SWEEP_MARKERS & set(raw):
        raise ConfigError(where, "this is a task file (it has targets, no family, task or "
                                 "grid); kssf-qp sweep takes a sweep file (docs/SWEEPS.md), "
                                 "kssf-qp run or compare takes a task file")
    if controllers is not None:
        raw = {**raw, "controllers": list(controllers)}
    if seed is not None:
        raw = {**raw, "seed": cr.integer(seed, "--seed", ge=0)}
    try:
        spec = _parse(raw, path, n, list(sets or []))
    except ConfigError as exc:
        if controllers is not None and exc.path.startswith("controllers"):
            # the names came from the command line, not from the file
            raise ConfigError("--controllers", exc.message) from None
        raise cr.in_file(exc, where) from None
    spec.file_sha256 = hashlib.sha256(data).hexdigest()
    return spec


def _parse(raw: dict, path: Path, n_override: int | None, sets: list) -> SweepSpec:
    cr.check_keys(raw, "", TOP_KEYS, required=("seed", "n", "controllers"))
    seed = cr.get_int(raw, "seed", "", ge=0)
    n = cr.get_int(raw, "n", "", ge=1)
    if n_override is not None:
        n = int(n_override)
    ctrl = cr.get_list(raw, "controllers", "")
    if not ctrl:
        raise ConfigError("controllers", "must name at least one controller")
    names = tuple(cr.string(c, f"controllers[{i}]") for i, c in enumerate(ctrl))
    if len(set(names)) != len(names):
        raise ConfigError("controllers", f"names a controller twice: {list(names)}")
    family = None
    if "family" in raw:
        family = family_from_config(raw["family"], "family")
    if "task" in raw:
        if "robot" in raw:
            raise ConfigError("robot", "give either task (its robot is used) or robot, not both")
        task_path = (path.parent / cr.get_str(raw, "task", "")).resolve()
        if not task_path.is_file():
            raise ConfigError("task", f"task file not found: {task_path}")
        try:
            base = yaml.safe_load(task_path.read_text())
        except yaml.YAMLError as exc:
            raise ConfigError("task", f"{task_path}: not valid YAML: {exc}") from None
        base_path = task_path
    elif family is not None:
        base, base_path = _default_task(raw, path), path
    else:
        raise ConfigError("task", f"required unless a family ({', '.join(FAMILIES)}) generates "
                                  "the scenarios")
    duration = cr.get_float(raw, "duration_s", "", None, gt=0)
    params = {}
    for key, dist in cr.mapping(raw.get("params", {}) or {}, "params").items():
        parse_path(key, f"params.{key}")
        params[key] = Distribution.from_config(dist, f"params.{key}")
    grid = {}
    for key, values in cr.mapping(raw.get("grid", {}) or {}, "grid").items():
        parse_path(key, f"grid.{key}")
        if key in params:
            raise ConfigError(f"grid.{key}", "is also randomized in params; choose one")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"grid.{key}", f"must be a non-empty list of values, got {values!r}")
        grid[key] = list(values)
    bands = cr.get_list(raw, "speed_bands", "", list(DEFAULT_SPEED_BANDS))
    bands = tuple(cr.number(b, f"speed_bands[{i}]", gt=0) for i, b in enumerate(bands))
    if list(bands) != sorted(set(bands)):
        raise ConfigError("speed_bands", f"must increase, got {list(bands)}")
    # the base task must be a valid task (with placeholder sources when a family makes them)
    probe, probe_sets = placeholder_sources(base, family, sets)
    try:
        task = parse_task(probe, base_path, sets=probe_sets)
    except ConfigError as exc:
        raise ConfigError("task", str(exc)) from None
    for i, name in enumerate(names):
        task.controller_type(name, f"controllers[{i}]")
    return SweepSpec(
        path=path, name=cr.get_str(raw, "name", "", path.stem),
        description=cr.get_str(raw, "description", "", "", empty=True), seed=seed, n=n,
        controllers=names, base=dict(base), base_path=base_path, family=family,
        duration_s=duration, params=params, grid=grid, speed_bands=bands,
        sets=tuple(sets), raw=dict(raw),
    )


def placeholder_sources(raw: Any, family: Any, sets: list) -> tuple[Any, list]:
    """A task mapping and ``--set`` values to validate before a family has drawn the
    sources: with a family, no sources and no ``--set`` into them (they are the draw's)."""
    if family is None or not isinstance(raw, dict):
        return raw, list(sets)
    return {**raw, "sources": []}, [(k, v) for k, v in sets if not k.startswith("sources")]


def _default_task(raw: dict, path: Path) -> dict:
    """The base task of a family sweep without ``task``: the robot at its neutral
    posture, every arm holding its pose, default controllers, a 1 s tick budget."""
    if "robot" not in raw:
        raise ConfigError("robot", "required with a family and no task (e.g. robot: panda)")
    robot = cr.get_str(raw, "robot", "")
    robot_yaml = resolve_robot(robot, "robot", path.parent)
    arms = (yaml.safe_load(robot_yaml.read_text()) or {}).get("arms") or {}
    return {"name": path.stem, "robot": str(robot_yaml), "duration_s": 1.0,
            "tick_budget_s": 1.0, "targets": {str(a): "hold" for a in arms}, "sources": []}
