"""The tracked skeleton: keypoint names, their order, and what each one marks.

A frame of keypoints is a (K,3) array [m], world frame, rows in :data:`KEYPOINT_NAMES`
order (K = 11). They mirror what a skeletal tracker such as the Microsoft Kinect used in
the paper (sec. 4.3) delivers for the upper body:

==================  ===========================================  ==================
name                anatomical point                             Kinect v2 joint
==================  ===========================================  ==================
``head``            top of the head (vertex)                     (Head, moved up)
``neck``            base of the neck, between the shoulders      SpineShoulder
``pelvis``          between the hip joints                       SpineBase
``shoulder_left``   left shoulder joint centre                   ShoulderLeft
``shoulder_right``  right shoulder joint centre                  ShoulderRight
``elbow_left``      left elbow joint centre                      ElbowLeft
``elbow_right``     right elbow joint centre                     ElbowRight
``wrist_left``      left wrist joint centre                      WristLeft
``wrist_right``     right wrist joint centre                     WristRight
``hand_left``       tip of the left hand (middle finger)         HandTipLeft
``hand_right``      tip of the right hand (middle finger)        HandTipRight
==================  ===========================================  ==================

``head`` is the vertex rather than the head's centre so that every box of
:mod:`kssf_qp.world.human.body` spans two keypoints with its origin at their midpoint.
"""

from __future__ import annotations

from kssf_qp.errors import ConfigError

KEYPOINT_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "pelvis",
    "shoulder_left",
    "shoulder_right",
    "elbow_left",
    "elbow_right",
    "wrist_left",
    "wrist_right",
    "hand_left",
    "hand_right",
)
#: name -> row of a (K,3) keypoint frame.
KEYPOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(KEYPOINT_NAMES)}
N_KEYPOINTS = len(KEYPOINT_NAMES)


def keypoint_index(name: str, where: str = "keypoint") -> int:
    """Row of keypoint ``name``; unknown names raise ConfigError listing the valid ones."""
    try:
        return KEYPOINT_INDEX[name]
    except (KeyError, TypeError):
        raise ConfigError(
            where, f"unknown keypoint {name!r}; valid keypoints: {', '.join(KEYPOINT_NAMES)}"
        ) from None
