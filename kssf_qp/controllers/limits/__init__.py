"""Hard limits of the QP, one per file: box bounds on ``qdot`` (velocity, position) and
general inequality rows ``G qdot <= h`` (:class:`Constraint`), both on every level."""

from kssf_qp.controllers.limits.box import Box, intersect
from kssf_qp.controllers.limits.constraint import (
    Constraint,
    ConstraintLimit,
    ConstraintTick,
    stack,
)
from kssf_qp.controllers.limits.position import PositionLimit
from kssf_qp.controllers.limits.velocity import VelocityLimit

__all__ = ["Box", "Constraint", "ConstraintLimit", "ConstraintTick", "PositionLimit",
           "VelocityLimit", "intersect", "stack"]
