"""Helpers of the robot-layer tests; the robots are the session fixtures ``baxter`` and
``panda`` of ``tests/conftest.py`` (``robot`` runs a test on each)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from kssf_qp.robot import RobotModel

REPO = Path(__file__).resolve().parents[2]
BAXTER_YAML = REPO / "robots" / "baxter.yaml"
PANDA_YAML = REPO / "robots" / "panda.yaml"


@pytest.fixture(params=["baxter", "panda"])
def robot(request) -> RobotModel:
    return request.getfixturevalue(request.param)


def urdf_inertials(urdf_path) -> dict[str, tuple[float, np.ndarray]]:
    """link name -> (mass [kg], COM xyz [m] in the link frame), straight from the URDF XML."""
    out = {}
    for link in ET.parse(urdf_path).getroot().iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = float(inertial.find("mass").get("value"))
        origin = inertial.find("origin")
        xyz = np.zeros(3)
        if origin is not None:
            xyz = np.array([float(v) for v in origin.get("xyz").split()])
        out[link.get("name")] = (mass, xyz)
    return out


def urdf_joint_limits(urdf_path) -> dict[str, tuple[float, float, float]]:
    """joint name -> (lower [rad], upper [rad], velocity [rad/s]) from the URDF XML."""
    out = {}
    for joint in ET.parse(urdf_path).getroot().iter("joint"):
        lim = joint.find("limit")
        if lim is not None and joint.get("type") in ("revolute", "prismatic"):
            out[joint.get("name")] = (
                float(lim.get("lower")),
                float(lim.get("upper")),
                float(lim.get("velocity")),
            )
    return out
