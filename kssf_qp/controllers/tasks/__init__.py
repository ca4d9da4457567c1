"""Tasks of the task-priority controller, one per file (mink style), and their registry.

Every task returns its rows of the least-squares objective ``w |A qdot - b|^2`` as a
:class:`~kssf_qp.controllers.tasks.base.TaskRows`, with a row count fixed when the task
is built (the QP objects keep a fixed size across ticks).

:data:`TASK_TYPES` maps the type names of hqp's ``levels:`` entries to the task classes;
the config schema (``controllers/config.py``) and hqp's builder read it, so a task type
is one file plus one line here (``docs/ARCHITECTURE.md``, "Adding a task type").
"""

from kssf_qp.controllers.tasks.base import CODE_CART_REP, Task, TaskBuild, TaskRows
from kssf_qp.controllers.tasks.damping import DampingTask
from kssf_qp.controllers.tasks.ee_pose import EEPoseTask
from kssf_qp.controllers.tasks.posture import PostureTask
from kssf_qp.controllers.tasks.repulsion_cartesian import CartesianRepulsionTask
from kssf_qp.controllers.tasks.repulsion_joint import JointRepulsionTask
from kssf_qp.controllers.tasks.tick import Tick, TickBuffers, TickKinematics, make_tick

#: task-file type name -> task class (in the order the reference lists them)
TASK_TYPES: dict[str, type[Task]] = {
    "ee_pose": EEPoseTask,
    "repulsion_cartesian": CartesianRepulsionTask,
    "repulsion_joint": JointRepulsionTask,
    "posture": PostureTask,
    "damping": DampingTask,
}

__all__ = [
    "CODE_CART_REP",
    "TASK_TYPES",
    "CartesianRepulsionTask",
    "DampingTask",
    "EEPoseTask",
    "JointRepulsionTask",
    "PostureTask",
    "Task",
    "TaskBuild",
    "TaskRows",
    "Tick",
    "TickBuffers",
    "TickKinematics",
    "make_tick",
]
