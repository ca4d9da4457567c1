"""The controller contract (docs/ARCHITECTURE.md, ``kssf_qp.controllers``).

Every controller (``none``, ``pinv``, ``hqp``) takes one :class:`ControlInput` per tick
and returns one :class:`ControlOutput`. The records below are the contract of the
architecture document; fields marked *extension* go beyond it and have defaults, so code
written against the contract keeps working.

Units: positions [m], angles [rad], joint velocities [rad/s] (or [m/s] for prismatic
joints), twists ``[v (m/s); omega (rad/s)]`` in the world frame, times [s].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from kssf_qp.controllers.stops import StopReason


def _zeros6() -> np.ndarray:
    return np.zeros(6)


@dataclass
class EETarget:
    """Desired end-effector state of one arm.

    ``pose`` (4, 4): desired ``T_we`` (end-effector frame e to world w).
    ``twist`` (6,): desired ``[v; omega]`` of the end effector, world frame
    (LOCAL_WORLD_ALIGNED), [m/s] and [rad/s]; it is the feed-forward ``xdot_d``.
    """

    pose: np.ndarray
    twist: np.ndarray = field(default_factory=_zeros6)


@dataclass
class ControlInput:
    """Everything a controller sees at one tick.

    ``t`` [s]; ``kin``: a ``kssf_qp.robot.Kinematics`` for the current ``(q, qdot)``;
    ``targets``: arm name -> :class:`EETarget` (an arm without a target holds the pose it
    had at :meth:`Controller.reset` / its first tick); ``sources``: the external danger
    sources (``kssf_qp.world.SourceState``, kinds ``"obstacle"`` and ``"human"``). The
    robot's own link sources (self-collision) are taken from the robot model and ``kin``,
    they need not be listed here.

    Extensions: ``tick_elapsed_s`` [s] is the time the caller already spent in this tick
    before calling ``step`` (kinematics, sources); the fail-safe adds the controller's own
    time and stops the robot if the tick overran its budget. ``q`` (n,) overrides
    ``kin.q`` when the Kinematics object does not carry it.
    """

    t: float
    kin: Any
    targets: dict[str, EETarget]
    sources: list[Any]
    tick_elapsed_s: float = 0.0
    q: np.ndarray | None = None


@dataclass
class ControlOutput:
    """A controller's command for one tick.

    ``qdot`` (n,): joint velocity command [rad/s], always finite (zeros on a stop).
    ``m``: arm name -> relaxation scalar in [0, 1] (figs. 9-10; 1 for controllers without
    relaxation). ``sf``: arm name -> ``SF = sum_S |dp0|`` [1/(field unit)].
    ``dp0`` (P, 3): evasive displacement per control point, world frame (eq. 11, summed
    over sources), or ``None`` when the controller computes none.
    ``stopped``: True on a protective stop, with ``reason`` saying why (the message of
    its :class:`~kssf_qp.controllers.stops.Stop`).

    Extensions: ``protective_stops`` (running count since reset), ``ee_ref``: arm name ->
    the (4, 4) end-effector reference pose actually tracked this tick (the on-line
    trajectory generator output when recovery is on, else the target), ``solve_time_s``:
    time spent inside the controller [s]; ``constraint_rows``: hard safety rows this tick
    (hqp), ``constraint_slack``: the largest slack the rows needed (0: all held),
    ``fallback``: the solve failed or ran out of its budget and the last command, scaled
    into the box, was sent instead (counted, not a stop); ``escape``: the escape planner's
    motion was sent instead of the command (hqp with ``escape.enabled``); ``stop_reason``:
    the kind of the stop (:class:`~kssf_qp.controllers.stops.StopReason`) or None.
    """

    qdot: np.ndarray
    m: dict[str, float]
    sf: dict[str, float]
    dp0: np.ndarray | None
    stopped: bool = False
    reason: str | None = None
    protective_stops: int = 0
    ee_ref: dict[str, np.ndarray] = field(default_factory=dict)
    solve_time_s: float = 0.0
    constraint_rows: int = 0
    constraint_slack: float = 0.0
    fallback: bool = False
    escape: bool = False
    stop_reason: StopReason | None = None


@runtime_checkable
class Controller(Protocol):
    """What the simulator drives: ``reset`` once, then ``step`` every tick."""

    name: str

    def reset(self, q0: np.ndarray) -> None: ...

    def step(self, inp: ControlInput) -> ControlOutput: ...


def input_q(inp: ControlInput) -> np.ndarray:
    """The joint configuration (n,) of a tick: ``inp.q`` if given, else ``inp.kin.q``."""
    if inp.q is not None:
        return np.asarray(inp.q, dtype=float)
    q = getattr(inp.kin, "q", None)
    if q is None:
        from kssf_qp.errors import KssfError

        raise KssfError(
            "ControlInput: the Kinematics object has no attribute q; pass ControlInput.q"
        )
    return np.asarray(q, dtype=float)
