"""Small typed records describing a robot: arms, control points, link danger sources."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # the field layer is only needed to build link sources
    from kssf_qp.field import SafetyField


@dataclass(frozen=True)
class Arm:
    """One kinematic chain with an end effector.

    ``joint_idx`` (k,) int: positions of the arm's joints in ``q`` (chain order).
    ``control_point_idx`` / ``link_source_idx``: indices into ``robot.control_points`` /
    ``robot.link_sources`` of the points / links that belong to this arm.
    """

    name: str
    ee_frame: str
    joint_idx: np.ndarray
    control_point_idx: np.ndarray
    link_source_idx: np.ndarray


@dataclass(frozen=True)
class ControlPoint:
    """A point S on the robot (sec. 3.2) on which evasive displacements act.

    The point is rigid with the Pinocchio frame ``frame_name`` (a link's body frame): its
    position in that frame is ``offset_l`` (3,) [m]. By default it is the link's centre of
    mass from the URDF ``<inertial>`` (sec. 3.1: "a suitable choice consists in selecting the
    robot links' centers of mass").
    """

    name: str
    arm: str
    frame_name: str
    offset_l: np.ndarray


@dataclass(frozen=True)
class LinkSource:
    """A robot link as a danger source (sec. 3.1, fig. 7): the field of its mesh.

    The field is expressed in the body frame ``frame_name`` of the link: its mesh vertices are
    the URDF geometry with ``meshScale`` and the geometry placement baked in, so that
    ``kin.link_poses[i]`` (the pose ``T_wl`` of that frame) maps them to the world.
    ``geometry_names`` lists the Pinocchio geometry objects merged into the mesh.
    """

    name: str
    arm: str
    frame_name: str
    field: SafetyField | Any
    geometry_names: tuple[str, ...] = ()
