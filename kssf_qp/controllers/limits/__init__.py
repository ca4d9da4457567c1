"""Hard limits of the QP, one per file, as box bounds on ``qdot`` (every level)."""

from kssf_qp.controllers.limits.box import Box, intersect
from kssf_qp.controllers.limits.position import PositionLimit
from kssf_qp.controllers.limits.velocity import VelocityLimit

__all__ = ["Box", "PositionLimit", "VelocityLimit", "intersect"]
