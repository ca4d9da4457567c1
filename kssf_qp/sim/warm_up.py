"""Untimed ticks before a control loop, so that no compiled kernel is compiled inside it.

numba compiles a kernel at its first call (or loads it from its disk cache, a few ms); a
kernel first reached at a relaxed tick, a tick with violated safety rows or the first tick
of a recovery would otherwise be compiled inside the timed loop -- on a fresh install,
several hundred ms on one tick, a tick overrun and a protective stop. :func:`warm_up` runs
the controller, at the initial posture and with the time check off, through

1. the scene at the instants ``times`` (``t = 0``, what every run sees first, and a few
   more across the run: a source at rest, moving and arrived may take different code;
   the true poses of the sources that have them, too);
2. ``PROBE_TICKS`` ticks with, at each arm's end effector, a hand-sized human box and an
   obstacle box dropping onto it at ``PROBE_SPEED_MPS`` (inside the safety distances: the
   field relaxes the arm, the distance rows are violated and softened, the trajectory
   generator plans from the relaxed state);
3. ``PROBE_TICKS`` ticks of the scene alone again (the recovery toward the target);

then resets it (state, counters and solver warm starts go; caches and compiled kernels
stay). The fail-safe's log is muted meanwhile: these ticks are not the run's. What it
returns says which paths the ticks reached (:class:`WarmUp`).
"""

from __future__ import annotations

import logging
import math
from typing import NamedTuple

import numpy as np

from kssf_qp.controllers.base import ControlInput
from kssf_qp.world.box import BoxSource
from kssf_qp.world.motion import ConstantTwist

#: ticks with the probe boxes, then as many without them
PROBE_TICKS = 3
#: the probes' speed [m/s] (straight down onto the end effector) and size [m]
PROBE_SPEED_MPS = 1.5
PROBE_SIZE_M = 0.1
#: the probes' start: this far [m] above the end effector's origin (overlapping the hand)
PROBE_HEIGHT_M = 0.08
#: the field's gamma [m^2/s] of a probe when the scene has no source to copy it from
PROBE_GAMMA = 1.0


class WarmUp(NamedTuple):
    """What the warm-up ticks reached: ``ticks``; ``relaxed`` (some arm had m < 1);
    ``rows`` (a tick had safety constraint rows); ``slack`` (a tick needed slack);
    ``stops`` (ticks that ended in a protective stop, the time check being off)."""

    ticks: int
    relaxed: bool
    rows: bool
    slack: bool
    stops: int


def probe_sources(robot, kin, gamma: float = PROBE_GAMMA) -> list:
    """Per arm, a human box and an obstacle box of :data:`PROBE_SIZE_M` starting
    :data:`PROBE_HEIGHT_M` above its end effector, moving down at :data:`PROBE_SPEED_MPS`."""
    out = []
    for i, arm in enumerate(robot.arms):
        T = np.eye(4)
        T[:3, 3] = kin.ee_poses[i][:3, 3] + (0.0, 0.0, PROBE_HEIGHT_M)
        motion = ConstantTwist(T, (0.0, 0.0, -PROBE_SPEED_MPS), (0.0, 0.0, 0.0))
        for kind in ("human", "obstacle"):
            out.append(BoxSource(f"warm-up {kind} at {arm.name}", kind, [PROBE_SIZE_M] * 3,
                                 motion, gamma))
    return out


def _gamma(sources) -> float:
    for s in sources:
        g = getattr(s, "gamma", None)
        if isinstance(g, float) and math.isfinite(g) and g > 0.0:
            return g
    return PROBE_GAMMA


def run_times(duration_s: float, period_s: float) -> tuple[float, ...]:
    """The scene instants of a run's warm-up: its first two ticks, a third and two thirds
    of the way, and its end [s]."""
    d = max(float(duration_s), 0.0)
    return tuple(sorted({0.0, min(period_s, d), d / 3.0, 2.0 * d / 3.0, d}))


def warm_up(controller, robot, q0: np.ndarray, targets: dict, sources: list,
            period_s: float, times: tuple[float, ...] = (0.0,)) -> WarmUp:
    """Run the warm-up ticks (module docstring) of ``controller`` on ``robot`` at ``q0``
    with the task's ``targets`` (arm -> trajectory) and ``sources`` (their states at the
    instants ``times`` [s], the first of them also under the probes; ``state(t)`` is a
    function of t, so reading it leaves no trace), then reset the controller to ``q0``."""
    q = np.array(q0, dtype=float)
    zero = np.zeros(robot.n)
    t0 = float(times[0])
    desired = {arm: traj(t0) for arm, traj in targets.items()}
    scenes = [[s.state(float(t)) for s in sources] for t in times]
    scene = scenes[0]
    for s in sources:  # the ground truth's poses (read by the loop, outside the tick)
        true_pose = getattr(s, "true_pose", None)
        if true_pose is not None:
            for t in times:
                true_pose(float(t))
    probes = probe_sources(robot, robot.kinematics(q, zero), _gamma(sources))
    fs = getattr(controller, "failsafe", None)
    budget = getattr(fs, "max_tick_s", None)
    log = logging.getLogger("kssf_qp.failsafe")
    muted = log.disabled
    relaxed = rows = slack = False
    stops = ticks = 0
    controller.reset(q.copy())
    try:
        log.disabled = True
        if budget is not None:
            fs.max_tick_s = math.inf
        qdot = zero
        plan = scenes + [scene + [p.state(k * period_s) for p in probes]
                         for k in range(PROBE_TICKS)] + [scene] * PROBE_TICKS
        for k, states in enumerate(plan):
            out = controller.step(ControlInput(
                t=t0 + k * period_s, kin=robot.kinematics(q, qdot), targets=desired,
                sources=states, q=q))
            ticks += 1
            stops += bool(out.stopped)
            relaxed |= any(v < 1.0 for v in out.m.values())
            rows |= out.constraint_rows > 0
            slack |= out.constraint_slack > 0.0
            qdot = np.asarray(out.qdot, dtype=float)
    finally:
        log.disabled = muted
        if budget is not None:
            fs.max_tick_s = budget
        controller.reset(q.copy())
    return WarmUp(ticks, relaxed, rows, slack, stops)
