"""The human made of boxes (paper fig. 15): skeleton, body boxes, keypoint motions, tracker."""

from kssf_qp.world.human.body import PART_NAMES, BoxPoses, HumanBody, default_sizes
from kssf_qp.world.human.human_source import HumanPartSource, HumanSource, TrueBox
from kssf_qp.world.human.keypoint_motion import (
    KeypointMotion,
    KeypointRecording,
    KeypointScript,
    PointWaypoints,
)
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX, KEYPOINT_NAMES, keypoint_index
from kssf_qp.world.human.tracker import (
    TrackedFrame,
    Tracker,
    TrackerFault,
    TrackerReading,
    TrackerSettings,
)

__all__ = [
    "KEYPOINT_INDEX",
    "KEYPOINT_NAMES",
    "PART_NAMES",
    "BoxPoses",
    "HumanBody",
    "HumanPartSource",
    "HumanSource",
    "KeypointMotion",
    "KeypointRecording",
    "KeypointScript",
    "PointWaypoints",
    "TrackedFrame",
    "Tracker",
    "TrackerFault",
    "TrackerReading",
    "TrackerSettings",
    "TrueBox",
    "default_sizes",
    "keypoint_index",
]
