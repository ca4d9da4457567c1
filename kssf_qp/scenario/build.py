"""Build a ready-to-run :class:`~kssf_qp.sim.simulator.Simulation` from a task file.

The task schema (:mod:`kssf_qp.scenario.task`) is validated first; then each layer parses
its own part: the robot YAML (:mod:`kssf_qp.robot`), the sources (:mod:`kssf_qp.world`),
the controller parameters (:mod:`kssf_qp.controllers.config`). Every error names the
task file and the key path.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np

from kssf_qp.errors import ConfigError, KssfError, KssfWarning
from kssf_qp.scenario.task import TaskFile, build_trajectory, in_task, load_task
from kssf_qp.sim.ground_truth import true_pose
from kssf_qp.yaml_file import read_yaml


def _prefixed(spec: TaskFile, exc: ConfigError) -> ConfigError:
    """``exc`` naming the task file, or the ``--set`` or sweep value behind it
    (:func:`~kssf_qp.scenario.task.in_task`), unless it already names a file."""
    return in_task(exc, spec.path, spec.sets, also=(str(spec.robot_yaml),),
                   origins=spec.origins)


@contextmanager
def _warnings_in_file(spec: TaskFile):
    """Re-issue the :class:`KssfWarning` s raised inside with the task file's name in front
    (as :func:`_prefixed` does for errors); other warnings pass unchanged."""
    where = str(spec.path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            pending = list(caught)
    for w in pending:
        text = str(w.message)
        if issubclass(w.category, KssfWarning) and not text.startswith(where):
            warnings.warn(KssfWarning(f"{where}: {text}"), stacklevel=3)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _warn_no_redundancy(robot, arm: str) -> None:
    """A warning when ``arm`` has no joint to spare for its 6-D pose target."""
    k = len(robot.arm(arm).joint_idx)
    if k > 6:
        return
    what = ("no redundancy: the safety field can act only by relaxing (giving up) the "
            "target") if k == 6 else "fewer joints than a pose has: it cannot track a 6-D pose"
    warnings.warn(KssfWarning(
        f"targets.{arm}: arm {arm!r} of robot {robot.name!r} has {k} joints for a 6-D pose "
        f"target, {what}"), stacklevel=3)


def _warn_self_kind(spec: TaskFile) -> None:
    """A warning for every source declared ``kind: self`` (a part of the robot itself)."""
    for i, sc in enumerate(spec.sources):
        if isinstance(sc, dict) and sc.get("kind") == "self":
            warnings.warn(KssfWarning(
                f"sources[{i}].kind: self declares the source a part of the robot: hqp's "
                "distance constraints give it no rows (only its field repels the arm) and no "
                "distance metric counts it; obstacle or human for anything the robot must "
                "keep clear of"), stacklevel=3)


def _warn_overlaps(spec: TaskFile, checker, sources, q0) -> None:
    """A warning for every source whose true geometry overlaps the robot at t = 0."""
    if not sources:
        return
    d = checker.external_distances(q0, [true_pose(s, 0.0) for s in sources])
    names = [str(sc.get("name", "")) for sc in spec.sources]
    for s, dist in zip(sources, d, strict=True):
        if not dist <= 0.0:
            continue
        key = next((f"sources[{i}]" for i, n in enumerate(names)
                    if n and (s.name == n or s.name.startswith(n + "."))), "sources")
        warnings.warn(KssfWarning(
            f"{key}: source {s.name!r} overlaps the robot at t = 0 (distance {dist:.3g} m): "
            "the run starts in collision"), stacklevel=3)


def build_robot(spec: TaskFile):
    from kssf_qp.robot import RobotModel

    overrides = {"link_sources": {"gamma": spec.field.gamma,
                                  "weighting": spec.field.weighting}}
    if not spec.self_collision:
        # the override is deep-merged: name every arm with an empty list of acting arms
        doc = read_yaml(spec.robot_yaml, "robot file")
        arms = (doc.get("arms") if isinstance(doc, dict) else None) or {}
        overrides["self_collision"] = {"acting": {arm: [] for arm in arms}}
    return RobotModel.from_yaml(spec.robot_yaml, overrides)


def initial_q(spec: TaskFile, robot) -> np.ndarray:
    q = np.array(robot.q_neutral, dtype=float)
    names = list(robot.joint_names)
    for name, value in spec.initial_q.items():
        if name not in names:
            raise ConfigError(f"initial_q.{name}",
                              f"unknown joint; the robot's joints: {', '.join(names)}")
        i = names.index(name)
        if not robot.q_min[i] <= value <= robot.q_max[i]:
            raise ConfigError(f"initial_q.{name}", f"must be within the joint limits "
                              f"[{robot.q_min[i]:.4g}, {robot.q_max[i]:.4g}] rad, got {value:g}")
        q[i] = value
    return q


def make_controller(spec: TaskFile, name: str, robot):
    """Controller ``name`` of the task (a type or a named variant) through the one
    factory, :func:`~kssf_qp.controllers.factory.build_controller`, with the task's period
    and (unless the block sets ``failsafe.max_tick_s``) its tick budget."""
    from kssf_qp.controllers.factory import build_controller

    typ = spec.controller_type(name)
    where = f"controllers.{name}"
    params = dict(spec.controllers.get(name, {}))
    if "period_s" in params:
        raise ConfigError(f"{where}.period_s", "is set by the task's period_s; remove it here")
    params["period_s"] = spec.period_s
    failsafe = params.get("failsafe")
    if failsafe is None or (isinstance(failsafe, dict) and failsafe.get("max_tick_s") is None):
        params["failsafe"] = {**(failsafe or {}), "max_tick_s": spec.tick_budget_s}
    return build_controller(typ, robot, params, where)


def build_sources(spec: TaskFile):
    from kssf_qp.world import sources_from_config

    return sources_from_config(
        spec.sources, "sources", spec.field.gamma, spec.field.weighting, spec.field.kinetic,
        human_kinetic=spec.raw.get("field", {}).get("kinetic", False)
        if isinstance(spec.raw.get("field"), dict) else False,
        base_dir=spec.path.parent,
    )


def build_simulation(spec: TaskFile | str | Path, controller: str | None = None, *,
                     duration_s: float | None = None, ground_truth: bool | str = True,
                     tick_budget_s: float | None = None, robot=None,
                     convex_meshes: bool = False):
    """The simulation of ``spec`` with ``controller`` (default: the task's default).

    ``tick_budget_s`` overrides the task's ``tick_budget_s`` (the fail-safe's overrun limit).
    ``ground_truth``: True measures coal distances every ``distance_every`` ticks,
    ``"minimum"`` only the run's minima exactly
    (:class:`~kssf_qp.sim.ground_truth.MinimumGroundTruth`, several times cheaper), False
    none. ``robot``: a :class:`~kssf_qp.robot.RobotModel` already built by :func:`build_robot`
    for this task's robot file and field settings (loading one takes seconds; a sweep
    worker keeps it and builds many simulations on it). ``convex_meshes``: the ground
    truth measures convex robot meshes as their hulls (see
    :class:`~kssf_qp.robot.collision.CollisionChecker`).
    """
    if not isinstance(spec, TaskFile):
        spec = load_task(spec)
    with _warnings_in_file(spec):
        return _build_simulation(spec, controller, duration_s, ground_truth, tick_budget_s,
                                 robot, convex_meshes)


def _build_simulation(spec: TaskFile, controller, duration_s, ground_truth, tick_budget_s,
                      robot, convex_meshes):
    from kssf_qp.robot.collision import CollisionChecker
    from kssf_qp.sim.ground_truth import GroundTruth, MinimumGroundTruth
    from kssf_qp.sim.simulator import Simulation

    if tick_budget_s is not None:
        if not tick_budget_s > 0:
            raise ConfigError("tick_budget_s", f"must be > 0 [s], got {tick_budget_s:g}")
        spec = replace(spec, tick_budget_s=float(tick_budget_s))
    name = controller or spec.default_controller
    try:
        if robot is None:
            robot = build_robot(spec)
        q0 = initial_q(spec, robot)
        kin0 = robot.kinematics(q0, np.zeros(robot.n))
        arms = [a.name for a in robot.arms]
        targets = {}
        for arm, tcfg in spec.targets.items():
            if arm not in arms:
                raise ConfigError(f"targets.{arm}", f"unknown arm; the robot's arms: "
                                                    f"{', '.join(arms)}")
            targets[arm] = build_trajectory(tcfg, np.array(kin0.ee_pose(arm)))
            _warn_no_redundancy(robot, arm)
        sources, _humans = build_sources(spec)
        _warn_self_kind(spec)
        ctrl = make_controller(spec, name, robot)
    except ConfigError as exc:
        raise _prefixed(spec, exc) from None
    gt = None
    if ground_truth:
        checker = CollisionChecker(robot, [s.geometry() for s in sources],
                                   convex_meshes=convex_meshes)
        kind = MinimumGroundTruth if ground_truth == "minimum" else GroundTruth
        gt = kind(checker, sources, self_distance=spec.self_distance)
        _warn_overlaps(spec, checker, sources, q0)
    meta = {"task": spec.name, "task_file": str(spec.path), "robot_yaml": str(spec.robot_yaml),
            "controller_name": name, "provenance": provenance(spec)}
    sim = Simulation(robot, ctrl, targets, sources, q0=q0, period_s=spec.period_s,
                     duration_s=duration_s or spec.duration_s, ground_truth=gt,
                     distance_every=spec.distance_every, meta=meta)
    return sim


def provenance(spec: TaskFile) -> dict:
    """What a result was made from: the task file and its hash, the overrides (``--set``
    and ``--seed``'s, by key path), the seed (None: the file's own) and the package
    version."""
    import kssf_qp

    return {"task_file": str(spec.path), "task_sha256": spec.file_sha256,
            "overrides": {k: v for k, v in spec.sets}, "seed": spec.seed,
            "kssf_qp_version": kssf_qp.__version__}


def make_live_viewer(spec: TaskFile, host: str | None = None):
    """A meshcat live viewer for the task's robot and sources (``run --viz``), its camera
    framing the robot at q0 and the sources at t = 0; the server binds ``host``
    (default 127.0.0.1)."""
    from kssf_qp.sim.ground_truth import true_pose
    from kssf_qp.viz.live import LiveViewer
    from kssf_qp.viz.server import DEFAULT_HOST

    robot = build_robot(spec)
    sim = build_simulation(spec, ground_truth=False, duration_s=spec.period_s)
    meta = sim.describe()
    source_T0 = np.stack([true_pose(s, 0.0) for s in sim.sources]) if sim.sources else None
    viewer = LiveViewer(robot.pin_model, robot.visual_model, meta["sources"],
                        meta["control_points"], meta["arms"], q0=sim.q0, source_T0=source_T0,
                        host=host or DEFAULT_HOST)
    print(f"meshcat live view: {viewer.web_url}", flush=True)
    return viewer


def write_recording(path: Path, sim, result) -> None:
    """A self-contained HTML recording of a finished run."""
    from kssf_qp.viz.recording import write_recording as _write

    run = result.run_data()
    try:
        _write(path, sim.robot.pin_model, sim.robot.visual_model, run, title=sim.meta.get("task"))
    except OSError as exc:
        raise KssfError(f"cannot write recording {path}: {exc}") from None
