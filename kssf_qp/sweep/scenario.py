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
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError, KssfWarning
from kssf_qp.scenario.keypath import set_path
from kssf_qp.scenario.task import TaskFile, in_task, parse_task


@dataclass
class Scenario:
    """Scenario ``index`` (grid ``cell``, ``replicate``): its task ``raw`` mapping, the
    drawn ``params`` (``family.*``, the params' and the grid's key paths) and the
    ``origins`` of the sweep file's values (:meth:`SweepSpec.origins`)."""

    index: int
    cell: int
    replicate: int
    raw: dict
    params: dict[str, Any]
    origins: dict[str, str] = field(default_factory=dict)


def make_scenario(spec, index: int, frozen_for: Callable[[TaskFile], Any]) -> Scenario:
    """Scenario ``index`` of sweep ``spec``; ``frozen_for(task)`` gives the
    :class:`~kssf_qp.sweep.frozen.FrozenRobot` of a task (the worker caches it). An error
    in a value from the sweep file names the file and the value's key there
    (``sweeps/x.yaml: grid.KEY[1]: ...``, ``sweeps/x.yaml: family.links[0]: ...``)."""
    cell, rep = divmod(int(index), spec.n)
    rng = np.random.default_rng([spec.seed, rep, 1])
    values = {key: _plain(dist.sample(rng)) for key, dist in spec.params.items()}
    values.update(spec.cells[cell])
    origins = spec.origins(cell)
    raw = _write(copy.deepcopy(spec.base), values, origins, in_sources=False)
    raw["name"] = f"{spec.name}#{index}"
    params: dict[str, Any] = {}
    if spec.family is not None:
        probe = parse_task({**raw, "sources": []}, spec.base_path, origins=origins)
        try:
            draw = spec.family.draw(np.random.default_rng([spec.seed, rep, 0]),
                                    frozen_for(probe))
        except ConfigError as exc:
            raise _in_sweep(exc, spec, probe) from None
        raw["sources"], raw["duration_s"] = draw.sources, round(draw.duration_s, 3)
        params.update(draw.params)
    raw = _write(raw, values, origins, in_sources=True)
    if spec.duration_s is not None:
        raw["duration_s"] = spec.duration_s
    params.update(values)
    params["duration_s"] = float(raw["duration_s"])
    return Scenario(int(index), cell, rep, raw, params, origins)


def check_values(spec, robot_for: Callable[[TaskFile], Any],
                 frozen_for: Callable[[TaskFile], Any]) -> None:
    """Validate the sweep file's values before anything runs, as scenario 0 is validated
    (task schema, robot, targets, sources, every controller's block built on the robot; the
    family's links): every grid cell (with the params at their first probe value), and
    each further probe value of every param (:meth:`Distribution.probes`: the ends of a
    range, every choice) in cell 0. A bad value raises the ConfigError of its run, naming
    the sweep file and the key (``sweeps/x.yaml: grid.KEY[1]: must be > 0, got -1``).
    With a family, values inside ``sources`` go into the draw's sources and are not
    checked here (their errors are their scenarios' rows). ``robot_for`` and
    ``frozen_for`` give a task's robot model and frozen robot (a worker's caches)."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep.spec import placeholder_sources

    first = {k: d.probes()[0] for k, d in spec.params.items()}
    probes = [(c, {**first, **cell}) for c, cell in enumerate(spec.cells)]
    for key, dist in spec.params.items():
        probes += [(0, {**first, **spec.cells[0], key: v}) for v in dist.probes()[1:]]
    for cell, values in probes:
        origins = spec.origins(cell)
        raw, sets = placeholder_sources(copy.deepcopy(spec.base), spec.family, spec.sets)
        raw = _write(raw, values, origins, in_sources=False)
        if spec.family is None:
            raw = _write(raw, values, origins, in_sources=True)
        task = parse_task(raw, spec.base_path, sets=sets, origins=origins)
        if spec.family is not None:
            try:
                spec.family.links(frozen_for(task))
            except ConfigError as exc:
                raise _in_sweep(exc, spec, task) from None
        robot = robot_for(task)
        with warnings.catch_warnings():  # a run's warnings are its own, not the check's
            warnings.simplefilter("ignore", KssfWarning)
            for name in spec.controllers:
                build_simulation(task, name, robot=robot, duration_s=task.period_s,
                                 ground_truth=False)


def _write(raw: dict, values: dict[str, Any], origins: dict[str, str], *,
           in_sources: bool) -> dict:
    """``raw`` with the ``values`` outside (``in_sources`` False) or inside ``sources``
    written in by key path (errors naming the value's origin)."""
    for key, value in values.items():
        if key.startswith("sources") == in_sources:
            raw = set_path(raw, key, value, origins[key])
    return raw


def _in_sweep(exc: ConfigError, spec, task: TaskFile) -> ConfigError:
    """An error raised while a family draws: a ``family.*`` key's behind the sweep file,
    any other (the robot, the initial posture) as the task's (:func:`in_task`)."""
    if exc.path.startswith("family"):
        return cr.in_file(exc, str(spec.path))
    return in_task(exc, task.path, task.sets, origins=task.origins)


def scenario_task(spec, scenario: Scenario) -> TaskFile:
    """The validated task of a scenario (the sweep's ``--set`` values applied)."""
    return parse_task(scenario.raw, spec.base_path, sets=list(spec.sets),
                      origins=scenario.origins)


def _plain(x: Any) -> Any:
    """numpy scalars as Python numbers (YAML- and JSON-friendly)."""
    return x.item() if isinstance(x, np.generic) else x
