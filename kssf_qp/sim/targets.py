"""End-effector reference trajectories: hold, fixed pose, timed waypoints.

A trajectory gives, at time t [s], the desired world pose ``T_we`` (4x4) and twist
``[v; omega]`` (6,) [m/s, rad/s] of one end effector. Between two waypoints the pose moves
along a straight line in position and a geodesic (slerp) in orientation, timed by the
minimum-jerk scaling ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` so that velocity and
acceleration start and end at zero.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kssf_qp.controllers.base import EETarget


def min_jerk(tau: float) -> tuple[float, float]:
    """Minimum-jerk scaling s(tau) and ds/dtau for tau in [0, 1] (clamped outside)."""
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    return s, ds


@dataclass(frozen=True)
class Waypoint:
    """Reach ``pose`` (4x4, world) at time ``t_s`` [s]."""

    t_s: float
    pose: np.ndarray


class TargetTrajectory:
    """Piecewise minimum-jerk pose trajectory through timed waypoints.

    ``waypoints[0]`` is the pose at ``t = waypoints[0].t_s``; before it and after the last
    one the pose is held. A single waypoint is a fixed pose.
    """

    def __init__(self, waypoints: list[Waypoint]):
        if not waypoints:
            raise ValueError("a target trajectory needs at least one waypoint")
        self.waypoints = sorted(waypoints, key=lambda w: w.t_s)

    def __call__(self, t: float) -> EETarget:
        wps = self.waypoints
        if t <= wps[0].t_s:
            return EETarget(pose=wps[0].pose.copy(), twist=np.zeros(6))
        for a, b in itertools.pairwise(wps):
            if t < b.t_s:
                dt = b.t_s - a.t_s
                s, ds = min_jerk((t - a.t_s) / dt)
                sdot = ds / dt
                pa, pb = a.pose[:3, 3], b.pose[:3, 3]
                Ra, Rb = a.pose[:3, :3], b.pose[:3, :3]
                w = pin.log3(Ra.T @ Rb)  # body-frame rotation vector a -> b
                T = np.eye(4)
                T[:3, 3] = pa + s * (pb - pa)
                T[:3, :3] = Ra @ pin.exp3(s * w)
                twist = np.concatenate([sdot * (pb - pa), sdot * (Ra @ w)])
                return EETarget(pose=T, twist=twist)
        return EETarget(pose=wps[-1].pose.copy(), twist=np.zeros(6))

    @property
    def final_pose(self) -> np.ndarray:
        return self.waypoints[-1].pose
