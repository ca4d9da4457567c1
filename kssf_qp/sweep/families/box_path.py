"""The checks of a box moving on a straight line past the frozen robot (approach, obstacle)."""

from __future__ import annotations

import numpy as np

from kssf_qp.sweep.families.base import pose_cfg
from kssf_qp.sweep.frozen import FrozenRobot, box_corners_min_z


def box_source(name: str, kind: str, size, R: np.ndarray, points: list, times: list,
               accel_fraction: float) -> dict:
    """A task-file box source of fixed orientation ``R`` through ``points`` [m] at
    ``times`` [s] (rest-to-rest trapezoid segments)."""
    poses = []
    for p in points:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        poses.append(pose_cfg(T))
    return {"type": "box", "name": name, "kind": kind, "size": [float(x) for x in size],
            "motion": {"type": "waypoints", "poses": poses, "times": [float(t) for t in times],
                       "accel_fraction": accel_fraction}}


def check_box_path(robot: FrozenRobot, size: np.ndarray, R: np.ndarray, start: np.ndarray,
                   end: np.ndarray, *, samples: int, clearance: float,
                   floor_z: float) -> str | None:
    """Why a box of ``size`` and orientation ``R`` moving from ``start`` to ``end`` is not a
    valid encounter, or None: ``"start_in_contact"`` (closer than ``clearance`` to any
    robot geometry at the start), ``"below_floor"`` (a corner below ``floor_z`` on the
    way), ``"through_base"`` (touches the fixed base on the way), ``"misses"`` (never
    penetrates the frozen moving links)."""
    geom = ("box", np.asarray(size, dtype=float))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = start
    if robot.below(geom, T, clearance, "all"):
        return "start_in_contact"
    hit = False
    for s in np.linspace(0.0, 1.0, samples):
        T[:3, 3] = start + s * (end - start)
        if box_corners_min_z(size, T) < floor_z:
            return "below_floor"
        if robot.below(geom, T, 0.0, "base"):
            return "through_base"
        hit = hit or robot.below(geom, T, 0.0, "moving")
    return None if hit else "misses"
