"""What ``kssf-qp validate`` finds out about a task's scene at t = 0, beyond its syntax.

:func:`diagnose` builds every controller block of the task (not only the default's: a bad
``controllers.pinv`` fails here, not in ``run --controller pinv``), runs one tick of each
field-based controller at t = 0 in the initial posture (SF, m and the relaxation threshold
per arm), measures the smallest distance from the robot to each source at t = 0 (coal) and
lists what is legal but probably not meant (:attr:`Diagnosis.warnings`):

* m < 1 at rest: the task is relaxed from the first tick (a ``delta`` below the scene's SF
  at rest divided by (1 - eps));
* a controller stops the robot at t = 0 (a protective stop on the first tick);
* the :class:`~kssf_qp.errors.KssfWarning` s that building the simulation gave (``build``):
  a source overlapping the robot at t = 0, an arm without redundancy for its pose target,
  an open or non-manifold mesh source (:mod:`kssf_qp.scenario.build`,
  :mod:`kssf_qp.world.mesh_source`). ``run`` and ``compare`` print those too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kssf_qp.scenario.task import TaskFile


@dataclass(frozen=True)
class ArmAtRest:
    """One arm under one controller at t = 0: ``sf`` (SF), ``m`` and the relaxation's
    ``delta`` (None: no relaxation), ``delta_auto`` whether it was derived (``auto``)."""

    controller: str
    arm: str
    sf: float
    m: float
    delta: float | None
    delta_auto: bool
    eps: float


@dataclass
class Diagnosis:
    """The findings of :func:`diagnose`."""

    controllers: list[str]
    at_rest: list[ArmAtRest]
    distances: dict[str, float]  # source name -> smallest distance to the robot at t = 0 [m]
    warnings: list[str] = field(default_factory=list)
    closest_links: dict[str, str | None] = field(default_factory=dict)  # source -> link


def diagnose(spec: TaskFile, sim, build_warnings: list[str] = ()) -> Diagnosis:
    """Diagnose ``spec`` whose simulation (default controller) is ``sim``; ``build_warnings``
    are the texts of the KssfWarnings its build gave (listed first). A controller block
    that does not build raises its :class:`~kssf_qp.errors.ConfigError` (file and key)."""
    from kssf_qp.controllers.base import ControlInput
    from kssf_qp.errors import ConfigError
    from kssf_qp.scenario.build import _prefixed, make_controller

    robot, q0, warnings = sim.robot, sim.q0, list(build_warnings)
    controllers = {}
    for name in spec.controller_names:
        try:
            controllers[name] = make_controller(spec, name, robot)
        except ConfigError as exc:
            raise _prefixed(spec, exc) from None
    kin = robot.kinematics(q0, np.zeros(robot.n))
    targets = {arm: traj(0.0) for arm, traj in sim.targets.items()}
    states = [s.state(0.0) for s in sim.sources]
    at_rest = []
    for name, ctrl in controllers.items():
        relax = getattr(ctrl, "relaxation", None)
        ctrl.reset(q0.copy())
        out = ctrl.step(ControlInput(t=0.0, kin=kin, targets=targets, sources=states, q=q0))
        if out.stopped:
            warnings.append(f"{spec.path}: controllers.{name}: protective stop at t = 0 "
                            f"({out.reason})")
        if relax is None:
            continue
        for arm in (a.name for a in robot.arms):
            sf, m = float(out.sf.get(arm, 0.0)), float(out.m.get(arm, 1.0))
            delta = relax.delta_of(arm) if relax.enabled else None
            at_rest.append(ArmAtRest(name, arm, sf, m, delta, relax.auto, relax.eps))
            if m < 1.0:
                need = sf / (1.0 - relax.eps)
                warnings.append(
                    f"{spec.path}: controllers.{name}.relaxation: arm {arm!r} is relaxed at "
                    f"rest (m = {m:.2f}: SF {sf:.3g} > (1 - eps) delta = "
                    f"{(1 - relax.eps) * delta:.3g}), so its task is suspended from t = 0; "
                    f"use delta: auto, or delta > {need:.3g}")
    dist, links = _distances(sim)
    return Diagnosis(list(controllers), at_rest, dist, warnings, links)


def _distances(sim) -> tuple[dict[str, float], dict[str, str | None]]:
    """Per source: its smallest distance to the robot at t = 0 [m] and the robot link that
    has it (where to aim a source, or what it touches)."""
    from kssf_qp.robot.collision import CollisionChecker
    from kssf_qp.sim.ground_truth import true_pose

    if not sim.sources:
        return {}, {}
    checker = (sim.ground_truth.checker if sim.ground_truth is not None
               else CollisionChecker(sim.robot, [s.geometry() for s in sim.sources]))
    poses = [true_pose(s, 0.0) for s in sim.sources]
    near = [checker.closest_link(sim.q0, poses, i) for i in range(len(poses))]
    return ({s.name: float(d) for s, (d, _) in zip(sim.sources, near, strict=True)},
            {s.name: link for s, (_, link) in zip(sim.sources, near, strict=True)})

