"""Tasks of the task-priority controller, one per file (mink style).

Every task returns its rows of the least-squares objective ``w |A qdot - b|^2`` as a
:class:`~kssf_qp.controllers.tasks.base.TaskRows`, with a row count fixed when the task
is built (the QP objects keep a fixed size across ticks).
"""

from kssf_qp.controllers.tasks.base import CODE_CART_REP, Task, TaskRows, TickContext
from kssf_qp.controllers.tasks.damping import DampingTask
from kssf_qp.controllers.tasks.ee_pose import EEPoseTask
from kssf_qp.controllers.tasks.posture import PostureTask
from kssf_qp.controllers.tasks.repulsion_cartesian import CartesianRepulsionTask
from kssf_qp.controllers.tasks.repulsion_joint import JointRepulsionTask

__all__ = [
    "CODE_CART_REP",
    "CartesianRepulsionTask",
    "DampingTask",
    "EEPoseTask",
    "JointRepulsionTask",
    "PostureTask",
    "Task",
    "TaskRows",
    "TickContext",
]
