"""Controllers: ``none`` (plain CLIK), ``pinv`` (the paper's eq. 13) and ``hqp`` (task-priority
QP), behind the :class:`~kssf_qp.controllers.base.Controller` protocol.

Build one with :func:`~kssf_qp.controllers.factory.build_controller`.
"""

from kssf_qp.controllers.base import ControlInput, Controller, ControlOutput, EETarget
from kssf_qp.controllers.factory import CONTROLLER_TYPES, build_controller
from kssf_qp.controllers.stops import Stop, StopReason

__all__ = [
    "CONTROLLER_TYPES",
    "ControlInput",
    "ControlOutput",
    "Controller",
    "EETarget",
    "Stop",
    "StopReason",
    "build_controller",
]
