"""Danger sources and their motions: boxes, meshes and the human made of boxes.

Contract in docs/ARCHITECTURE.md: every source offers ``state(t) -> SourceState`` (pose
``T_wl``, twist ``v_o``/``omega`` in the world frame, its ``SafetyField``) and
``geometry()`` (``("box", size)`` or ``("mesh", V, F)``) for coal and viz; sources also
offer ``true_pose(t)`` (the ground truth; differs from the state for the tracked human).
"""

from kssf_qp.world.box import BoxSource
from kssf_qp.world.config import sources_from_config
from kssf_qp.world.human import HumanBody, HumanSource, KeypointScript, TrackerSettings
from kssf_qp.world.mesh_source import MeshSource
from kssf_qp.world.motion import (
    ConstantTwist,
    LinearTrapezoid,
    Motion,
    MotionSample,
    Static,
    Waypoints,
    motion_from_config,
)
from kssf_qp.world.source import BoxGeometry, MeshGeometry, Source, SourceState
from kssf_qp.world.trapezoid import TrapezoidProfile

__all__ = [
    "BoxGeometry",
    "BoxSource",
    "ConstantTwist",
    "HumanBody",
    "HumanSource",
    "KeypointScript",
    "LinearTrapezoid",
    "MeshGeometry",
    "MeshSource",
    "Motion",
    "MotionSample",
    "Source",
    "SourceState",
    "Static",
    "TrackerSettings",
    "TrapezoidProfile",
    "Waypoints",
    "motion_from_config",
    "sources_from_config",
]
