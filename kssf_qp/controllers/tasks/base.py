"""Task base class: rows of a least-squares objective from the tick record
(:class:`~kssf_qp.controllers.tasks.tick.Tick`).

A task is a linear least-squares objective on the joint velocity ``qdot`` (n,):

    w * |A qdot - b|^2,    A = compute_jacobian(tick) (r, n),  b = target velocity (r,)

mink style: ``compute_error`` is the task error ``e(q)`` and ``compute_jacobian`` its
Jacobian with ``de/dt = -A qdot`` for the pose task (error = desired - actual) and
``A`` the map from ``qdot`` to the task velocity for the velocity-level tasks; the
target ``b`` combines a feed-forward velocity and ``gain * error``.

A task type is one class: besides its rows it declares how a task file names and
configures it (:attr:`Task.summary`, :attr:`Task.config_keys`,
:attr:`Task.defaults`, :attr:`Task.role`) and builds its instances from a level entry
(:meth:`Task.from_spec`); the registry ``tasks.TASK_TYPES`` maps type names to classes
(the name is the key there) and is what the config schema and the hqp builder read.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np

from kssf_qp.controllers.tasks.tick import Tick

#: task kernel codes (``Task.kernel_code``) of the compiled cascade
#: (``_cascade_kernels.fill_rows``); 0 = rows copied from ``Task.rows`` (Python)
CODE_PYTHON, CODE_EE_POSE, CODE_POSTURE, CODE_DAMPING, CODE_JOINT_REP, CODE_CART_REP = range(6)


class TaskRows(NamedTuple):
    """``A`` (r, n), ``b`` (r,), ``w`` (r,) row weights >= 0; objective ``sum w (A qdot - b)^2``."""

    A: np.ndarray
    b: np.ndarray
    w: np.ndarray


class TaskBuild(NamedTuple):
    """What :meth:`Task.from_spec` builds tasks for: ``robot`` (its ``n``, ``arms``,
    ``q_neutral``, ``control_points``), ``n`` joints, ``arms`` (names, in the robot's
    order), ``ee_gain`` (6,) the controller's end-effector gain K_e [1/s]."""

    robot: Any
    n: int
    arms: tuple[str, ...]
    ee_gain: np.ndarray


class Task:
    """A least-squares task with a fixed number of rows ``n_rows`` and a ``weight`` > 0."""

    #: one line for the task-file reference (``docs/TASKS.md``)
    summary: ClassVar[str] = ""
    #: the level-entry keys the type reads besides ``type`` and ``weight`` (a level entry
    #: is a ``controllers.config.TaskSpec``; keys the type does not read are ignored)
    config_keys: ClassVar[tuple[str, ...]] = ()
    #: defaults of those keys where they differ from ``TaskSpec``'s
    defaults: ClassVar[Mapping[str, Any]] = {}
    #: the type's place in the level rules of hqp's config: ``"ee"`` tasks sit on a level
    #: above every ``"repulsion"`` task and there is one ``"ee"`` task per arm; ``""``: free
    role: ClassVar[str] = ""

    name: str = "task"
    n_rows: int = 0
    weight: float = 1.0
    #: True when ``A`` is always the identity (n, n): the cascade then adds ``diag(w)``
    #: instead of forming ``A^T diag(w) A``
    identity_jacobian: bool = False
    #: how the compiled cascade builds this task's rows (``_cascade_kernels.fill_rows``):
    #: 0 = it copies :meth:`rows` (any task); the built-in tasks set their own code and
    #: :meth:`kernel_params`, and ``rows`` stays their readable reference (tested equal)
    kernel_code: int = 0

    def kernel_params(self, arms: list[str], n: int) -> tuple[int, float, np.ndarray]:
        """``(arm index, gain, vector (n,))`` for the compiled rows (unused entries 0)."""
        return 0, 0.0, np.zeros(n)

    @classmethod
    def from_spec(cls, spec: Any, build: TaskBuild, path: str) -> list[Task]:
        """The tasks of one level entry ``spec`` (a ``TaskSpec`` of this type) for
        ``build``; ``path`` is the entry's key path (``levels[i][j]``) for ConfigErrors."""
        raise NotImplementedError(f"{cls.__name__}.from_spec")  # pragma: no cover

    def rows(self, tick: Tick) -> TaskRows:  # pragma: no cover - interface
        raise NotImplementedError
