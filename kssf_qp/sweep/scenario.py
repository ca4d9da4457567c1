"""One scenario of a sweep, from (seed, index) alone: the task mapping and its parameters.

Scenario ``index`` is grid cell ``index // n``, replicate ``index % n``. Two generators are
seeded from ``(seed, replicate)``: one for the family's encounter, one for the ``params``
values (drawn in the file's order), so each grid cell repeats the same encounters with the
cell's values. Values are written into the base task by key path: first those outside
``sources`` (they may move the robot the family aims at, e.g. ``initial_q``), then the
family's sources and duration, then values inside ``sources``; the sweep's ``duration_s``
last. The result is validated by the task schema like any task file.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from kssf_qp.scenario.keypath import set_path
from kssf_qp.scenario.task import TaskFile, parse_task


@dataclass
class Scenario:
    """Scenario ``index`` (grid ``cell``, ``replicate``): its task ``raw`` mapping and the
    drawn ``params`` (``family.*``, the params' and the grid's key paths)."""

    index: int
    cell: int
    replicate: int
    raw: dict
    params: dict[str, Any]


def make_scenario(spec, index: int, frozen_for: Callable[[TaskFile], Any]) -> Scenario:
    """Scenario ``index`` of sweep ``spec``; ``frozen_for(task)`` gives the
    :class:`~kssf_qp.sweep.frozen.FrozenRobot` of a task (the worker caches it)."""
    cell, rep = divmod(int(index), spec.n)
    values: dict[str, Any] = {}
    rng = np.random.default_rng([spec.seed, rep, 1])
    for key, dist in spec.params.items():
        values[key] = _plain(dist.sample(rng))
    values.update(spec.cells[cell])
    raw = copy.deepcopy(spec.base)
    raw["name"] = f"{spec.name}#{index}"
    late = {k: v for k, v in values.items() if k.startswith("sources")}
    for key, value in values.items():
        if key not in late:
            raw = set_path(raw, key, value, f"params.{key}")
    params: dict[str, Any] = {}
    if spec.family is not None:
        probe = parse_task({**raw, "sources": []}, spec.base_path)
        draw = spec.family.draw(np.random.default_rng([spec.seed, rep, 0]), frozen_for(probe))
        raw["sources"], raw["duration_s"] = draw.sources, round(draw.duration_s, 3)
        params.update(draw.params)
    for key, value in late.items():
        raw = set_path(raw, key, value, f"params.{key}")
    if spec.duration_s is not None:
        raw["duration_s"] = spec.duration_s
    params.update(values)
    params["duration_s"] = float(raw["duration_s"])
    return Scenario(int(index), cell, rep, raw, params)


def scenario_task(spec, scenario: Scenario) -> TaskFile:
    """The validated task of a scenario (the sweep's ``--set`` values applied)."""
    return parse_task(scenario.raw, spec.base_path, sets=list(spec.sets))


def _plain(x: Any) -> Any:
    """numpy scalars as Python numbers (YAML- and JSON-friendly)."""
    return x.item() if isinstance(x, np.generic) else x
