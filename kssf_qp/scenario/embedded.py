"""One call per control tick for one's own loop (a real robot, a ROS 2 node): a task file's
robot, controller, targets and sources behind ``step(q, t) -> qdot``.

    ctrl = kssf_qp.TaskController.from_task("tasks/panda_moving_obstacle.yaml", "hqp")
    ctrl.reset(q)                                # targets relative to where the robot is
    while running:
        qdot = ctrl.step(q, t)                   # or, with a tracker: step(q, t, sources=
        #   [ctrl.source_state("box", T_wl, v_o, omega)])
        send(qdot); q, t = read()

What a tick does is what the simulator does (:mod:`kssf_qp.sim.simulator`): the kinematics
at ``q`` (Pinocchio), the sources' states at ``t``, the targets at ``t``, one controller step;
the time spent before the controller counts in the fail-safe's tick budget
(``failsafe.max_tick_s``, default the task's ``tick_budget_s``, itself the control period).
A protective stop returns ``qdot = 0``, is counted (:attr:`TaskController.protective_stops`,
per kind :attr:`TaskController.stop_reasons`) and logged as a warning on the logger
``kssf_qp.failsafe`` -- never silent. A non-finite ``q`` or measured ``qdot`` is such a stop
(``NONFINITE_KINEMATICS``, through the controller's fail-safe), never an exception in the
loop; wrong shapes and unknown names (a source, a target's arm) are a KssfError. On a
loaded machine, or in a loop slower than the task's period, raise the budget
(``from_task(..., tick_budget_s=0.02)``) rather than let overruns stop the robot.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kssf_qp.controllers.base import ControlInput, ControlOutput, EETarget
from kssf_qp.controllers.stops import Stop, StopReason
from kssf_qp.errors import ConfigError, KssfError
from kssf_qp.world.source import SourceState, state_factory


class TaskController:
    """A controller of a task file with its robot model, targets and sources.

    Attributes: ``robot`` (:class:`~kssf_qp.robot.RobotModel`), ``controller`` (the
    ``none``/``pinv``/``hqp`` :class:`~kssf_qp.controllers.base.Controller`), ``sources`` (the
    task's sources, :class:`~kssf_qp.world.Source`), ``targets`` (arm ->
    :class:`~kssf_qp.sim.targets.TargetTrajectory`, built by :meth:`reset` from the end
    effectors' poses then), ``q0`` (the task's initial posture), ``period_s`` and ``last``
    (the last :class:`~kssf_qp.controllers.base.ControlOutput`: m, SF, stop reason ...).
    """

    def __init__(self, spec, controller_name: str, robot, controller, sources: Sequence,
                 q0: np.ndarray):
        self.spec = spec
        self.name = controller_name
        self.robot = robot
        self.controller = controller
        self.sources = list(sources)
        self.q0 = np.array(q0, dtype=float)
        self.period_s = float(spec.period_s)
        self.targets: dict[str, Any] = {}
        self.last: ControlOutput | None = None
        self._qdot = np.zeros(robot.n)
        self._ready = False    # the targets are built (at the first finite q)
        self._started = False  # the controller and its counters are reset
        self._makers: dict[str, Any] = {}  # source name -> its state factory

    @classmethod
    def from_task(cls, task: str | Path, controller: str | None = None, *,
                  tick_budget_s: float | None = None) -> TaskController:
        """The controller ``controller`` (default: the task's ``default_controller``) of the
        task file ``task``, with ``tick_budget_s`` [s] replacing the task's tick budget.
        Before it returns, the controller runs the untimed warm-up ticks of a simulation
        (:func:`kssf_qp.sim.warm_up.warm_up`): the kernels a relaxed tick, violated safety
        rows or a recovery reach are compiled before your loop's first tick, not in it."""
        from kssf_qp.scenario.build import build_simulation
        from kssf_qp.scenario.task import load_task
        from kssf_qp.sim.warm_up import run_times, warm_up

        spec = load_task(task)
        sim = build_simulation(spec, controller, duration_s=spec.period_s, ground_truth=False,
                               tick_budget_s=tick_budget_s)
        warm_up(sim.controller, sim.robot, sim.q0, sim.targets, sim.sources, spec.period_s,
                run_times(spec.duration_s, spec.period_s))
        name = controller or spec.default_controller
        return cls(spec, name, sim.robot, sim.controller, sim.sources, sim.q0)

    # ------------------------------------------------------------------ loop
    def reset(self, q: Any = None) -> None:
        """Start over at ``q`` (n,) [rad] (default: the task's initial posture): the targets'
        start poses (``offset`` waypoints, ``hold``) are the end effectors' poses at ``q``,
        the controller forgets its state and the counters restart."""
        q = self.q0 if q is None else self._q(q)
        self._start(q)
        self._aim(q)

    def _start(self, q: np.ndarray) -> None:
        """The controller forgets its state; the counters restart."""
        self.controller.reset(q.copy())
        self._qdot = np.zeros(self.robot.n)
        self.last = None
        self._started = True

    def _aim(self, q: np.ndarray) -> None:
        """The targets' start poses: the end effectors' poses at ``q``."""
        from kssf_qp.scenario.task import build_trajectory

        kin = self.robot.kinematics(q, np.zeros(self.robot.n))
        self.targets = {arm: build_trajectory(tcfg, np.array(kin.ee_pose(arm)))
                        for arm, tcfg in self.spec.targets.items()}
        self._ready = True

    def target(self, arm: str, t: float) -> EETarget:
        """The task's target of ``arm`` at ``t`` [s] (pose (4,4) and twist (6,))."""
        return self.targets[arm](t)

    def step(self, q: Any, t: float, sources: Sequence | None = None, *,
             qdot: Any = None, targets: Mapping[str, Any] | None = None) -> np.ndarray:
        """The joint velocity command qdot (n,) [rad/s] at joint positions ``q`` (n,) and
        time ``t`` [s] (the task's clock: t = 0 at :meth:`reset`, called here if it was not).

        ``sources``: None for the task's own sources at ``t``, else a list of
        :class:`~kssf_qp.world.SourceState` (e.g. from a tracker) or of sources with
        ``state(t)``; ``qdot`` (n,): the measured joint velocities (default: the last
        command); ``targets``: arm -> (4,4) pose or :class:`EETarget` replacing the task's
        (arms not named keep the task's; an arm the robot does not have is a KssfError).

        A non-finite ``q`` or measured ``qdot`` is a protective stop (``qdot = 0``, counted
        and logged as every stop is), not an error; a tick before the first finite ``q``
        stops as well, and the targets start at the first finite ``q``."""
        t0 = time.perf_counter()
        q = self._q(q)
        v = self._qdot if qdot is None else self._q(qdot, "qdot")
        arms = [a.name for a in self.robot.arms]
        for arm in targets or {}:
            if arm not in arms:
                raise KssfError(f"step: targets: unknown arm {arm!r}; the robot's arms: "
                                f"{', '.join(arms)}")
        bad = "q" if not np.all(np.isfinite(q)) else (
            "the measured qdot" if qdot is not None and not np.all(np.isfinite(v)) else None)
        if bad is not None:
            if not self._started:
                self._start(self.q0)
            out = self.controller.failsafe.stop(
                float(t), Stop(StopReason.NONFINITE_KINEMATICS, f"in {bad}"), self.robot.n,
                arms, t0)
            self.last, self._qdot = out, np.zeros(self.robot.n)
            return self._qdot.copy()
        if not self._ready:
            if self._started:   # ticks before this one stopped: keep their count
                self._aim(q)
            else:
                self.reset(q)
        kin = self.robot.kinematics(q, v)
        if sources is None:
            states = [s.state(t) for s in self.sources]
        else:
            states = [s.state(t) if hasattr(s, "state") else s for s in sources]
            for i, s in enumerate(states):
                if not hasattr(s, "T_wl"):
                    raise KssfError(
                        f"sources[{i}]: must be a SourceState or a source with state(t), got "
                        f"{type(s).__name__}; a tracked pose and twist become one with "
                        f"source_state(name, T_wl, v_o, omega)")
        desired = {arm: traj(t) for arm, traj in self.targets.items()}
        for arm, tgt in (targets or {}).items():
            desired[arm] = tgt if isinstance(tgt, EETarget) else EETarget(
                np.asarray(tgt, dtype=float))
        out = self.controller.step(ControlInput(
            t=float(t), kin=kin, targets=desired, sources=states,
            tick_elapsed_s=time.perf_counter() - t0, q=q))
        self.last = out
        self._qdot = np.array(out.qdot, dtype=float)
        return self._qdot.copy()

    def source_state(self, name: str, T_wl: Any, v_o: Any = (0.0, 0.0, 0.0),
                     omega: Any = (0.0, 0.0, 0.0), *, valid: bool = True) -> SourceState:
        """The state of the task's source ``name`` (its kind, shape and field, as the task
        file declares it) at the pose ``T_wl`` (4,4) and the twist ``v_o`` (3,) [m/s],
        ``omega`` (3,) [rad/s] (world frame) that a tracker reports, for
        ``step(q, t, sources=[...])``; ``valid`` False marks a lost track (the fail-safe
        stops the robot). KssfError for an unknown name or a wrong shape."""
        make = self._makers.get(name)
        if make is None:
            src = next((s for s in self.sources if s.name == name), None)
            if src is None:
                names = ", ".join(repr(s.name) for s in self.sources) or "none"
                raise KssfError(f"source_state: unknown source {name!r}; the task's: {names}")
            tpl = src.state(0.0)  # its kind, field and kinetic flag
            make = self._makers[name] = state_factory(tpl.name, tpl.kind, tpl.field,
                                                      tpl.kinetic)
        arrs = []
        for key, value, shape in (("T_wl", T_wl, (4, 4)), ("v_o", v_o, (3,)),
                                  ("omega", omega, (3,))):
            a = np.array(value, dtype=float)
            if a.shape != shape:
                raise KssfError(f"source_state({name!r}): {key} must have shape {shape}, "
                                f"got {a.shape}")
            a.setflags(write=False)
            arrs.append(a)
        return make(*arrs, valid=bool(valid))

    # ------------------------------------------------------------------ counters
    @property
    def protective_stops(self) -> int:
        """Protective stops since :meth:`reset` (ticks that returned qdot = 0)."""
        return int(self.controller.failsafe.protective_stops)

    @property
    def stop_reasons(self) -> Counter:
        """Protective stops since :meth:`reset` by kind
        (:class:`~kssf_qp.controllers.stops.StopReason`: ``TICK_OVERRUN``,
        ``INVALID_SOURCE``, ``STALE_SOURCE``, ``SOLVER`` ...)."""
        return Counter(self.controller.failsafe.reasons)

    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        a = np.asarray(q, dtype=float).reshape(-1)
        if a.shape != (self.robot.n,):
            raise ConfigError(name, f"must have {self.robot.n} entries (the robot's controlled "
                                    f"joints {', '.join(self.robot.joint_names)}), got {a.shape}")
        return a
