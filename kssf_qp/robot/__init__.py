"""Robot models (Pinocchio + example-robot-data), per-tick kinematics, link danger sources
and coal ground-truth distances. See docs/ARCHITECTURE.md, section kssf_qp.robot."""

from kssf_qp.robot.collision import CollisionChecker, DistanceReport, ExcludedPair
from kssf_qp.robot.kinematics import Kinematics
from kssf_qp.robot.link_fields import LinkFieldCache
from kssf_qp.robot.model import RobotModel
from kssf_qp.robot.records import Arm, ControlPoint, LinkSource

__all__ = [
    "Arm",
    "CollisionChecker",
    "ControlPoint",
    "DistanceReport",
    "ExcludedPair",
    "Kinematics",
    "LinkFieldCache",
    "LinkSource",
    "RobotModel",
]
