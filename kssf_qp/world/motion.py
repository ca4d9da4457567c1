"""Rigid-body motions over time: pose ``T_wl(t)`` and exact twist ``(v_o, omega)(t)``.

Every motion returns a :class:`MotionSample`: ``T_wl`` (4,4), ``v_o`` (3,) [m/s] the world
velocity of the body-frame origin, ``omega`` (3,) [rad/s] the world angular velocity
(``dR/dt = [omega]x R``). Twists are analytic, not differenced.

Kinds (and their YAML ``type``):

* :class:`Static` (``static``): fixed pose.
* :class:`ConstantTwist` (``constant_twist``): ``p(t) = p0 + v (t - t0)``,
  ``R(t) = exp([omega]x (t - t0)) R0`` -- the origin translates at ``v`` while the body
  spins about its own origin at ``omega`` (world frame), for all t.
* :class:`LinearTrapezoid` (``linear_trapezoid``): straight line at constant orientation
  with a trapezoidal velocity profile under ``v_max``/``a_max`` starting at ``t_start``
  -- the virtual human forearm of the paper's experiment #2 (sec. 4.3).
* :class:`Waypoints` (``waypoints``): poses reached at given times, each segment
  rest-to-rest with a trapezoidal profile of its fraction s (see
  :func:`~kssf_qp.world.trapezoid.waypoint_phase`); the position moves on a straight
  line, the rotation about a fixed axis: ``R = R_i exp(s log(R_i^T R_{i+1}))``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from kssf_qp.config_reader import join, rewrap
from kssf_qp.errors import ConfigError
from kssf_qp.world._checks import (
    as_float,
    as_pose,
    as_str,
    as_vec3,
    check_keys,
    pose_from_config,
    readonly,
)
from kssf_qp.world._pose_rows import PoseRows, pack
from kssf_qp.world.rotation import log_so3
from kssf_qp.world.trapezoid import TrapezoidProfile, WaypointTimeline, check_times

_ZERO3 = readonly(np.zeros(3))
_tuple_new = tuple.__new__  # MotionSample((T, v, w)) without the NamedTuple __new__ call


class MotionSample(NamedTuple):
    """Pose and twist of a rigid body at one instant (world frame)."""

    T_wl: np.ndarray  # (4,4)
    v_o: np.ndarray  # (3,) [m/s]
    omega: np.ndarray  # (3,) [rad/s]


@runtime_checkable
class Motion(Protocol):
    """A rigid motion: ``sample(t)`` gives the pose and exact twist at ``t`` [s]."""

    def sample(self, t: float) -> MotionSample: ...


class Static:
    """A fixed pose ``T_wl`` (4,4); zero twist."""

    def __init__(self, T_wl: Any):
        self.T_wl = readonly(as_pose(T_wl, "T_wl"))
        self._sample = MotionSample(self.T_wl, _ZERO3, _ZERO3)

    def sample(self, t: float) -> MotionSample:
        return self._sample


class ConstantTwist:
    """Constant world twist from pose ``T0`` at time ``t0`` [s].

    ``p(t) = p0 + v (t - t0)`` [m], ``R(t) = exp([omega]x (t - t0)) R0``; the sample's
    ``v_o = v`` [m/s] and ``omega`` [rad/s] are constant.
    """

    def __init__(self, T0: Any, v: Any, omega: Any, t0: float = 0.0):
        self.T0 = readonly(as_pose(T0, "T0"))
        self.v = readonly(as_vec3(v, "v"))
        self.omega = readonly(as_vec3(omega, "omega"))
        self.t0 = as_float(t0, "t0")
        # R(t) = exp(|omega| dt [k]x) R0 (Rodrigues), p(t) = p0 + v dt: affine in
        # sin, 1 - cos of |omega| dt and dt (kssf_qp.world._pose_rows)
        P, self._rate = pack(self.T0, self.omega, self.v, self.v, self.omega, left=True)
        self._P = P[None]
        self._rows = PoseRows()

    def sample(self, t: float) -> MotionSample:
        dt = float(t) - self.t0
        T = self._rows.pose(self._P, 0, self._rate * dt, dt)
        return _tuple_new(MotionSample, (T, self.v, self.omega))


class LinearTrapezoid:
    """Straight-line translation at constant orientation, trapezoidal velocity profile.

    Starts at rest from ``T_start`` (4,4) at ``t_start`` [s] and stops at rest at the goal:
    either ``p_goal`` (3,) [m], or ``direction`` (3,, normalised here) and ``distance``
    [m] -- give exactly one of the two forms. The speed along the line follows
    ``TrapezoidProfile.from_limits(distance, v_max, a_max)`` [m/s, m/s^2]. Before
    ``t_start`` the body rests at the start, after arrival at the goal.
    """

    def __init__(
        self,
        T_start: Any,
        v_max: float,
        a_max: float,
        t_start: float = 0.0,
        p_goal: Any = None,
        direction: Any = None,
        distance: float | None = None,
    ):
        self.T_start = readonly(as_pose(T_start, "T_start"))
        self.t_start = as_float(t_start, "t_start")
        p0 = self.T_start[:3, 3]
        if p_goal is not None and (direction is not None or distance is not None):
            raise ConfigError(
                "p_goal", "give either a goal (p_goal) or direction + distance, not both"
            )
        if p_goal is not None:
            delta = as_vec3(p_goal, "p_goal") - p0
            dist = float(np.linalg.norm(delta))
            u = delta / dist if dist > 0.0 else np.zeros(3)
        elif direction is not None and distance is not None:
            d = as_vec3(direction, "direction")
            n = float(np.linalg.norm(d))
            if n < 1e-12:
                raise ConfigError("direction", f"must be a non-zero vector, got {d.tolist()}")
            u = d / n
            dist = as_float(distance, "distance", nonneg=True)
        else:
            raise ConfigError("p_goal", "give a goal (p_goal), or both direction and distance")
        self.direction = readonly(u)
        self.profile = TrapezoidProfile.from_limits(dist, v_max, a_max)
        self.p_goal = readonly(p0 + u * dist)
        # T = T_start + s(tau) [0, u; 0, 0], v_o = s_dot(tau) u (kssf_qp.world._pose_rows)
        self._P = pack(self.T_start, _ZERO3, u, u, _ZERO3, left=True)[0][None]
        self._duration = self.profile.duration
        self._rows = PoseRows()
        # at rest before the start and after arrival: the same sample every time
        self._rest_start = MotionSample(self.T_start, _ZERO3, _ZERO3)
        self._rest_goal = self._sample_moving(self.profile.duration)

    @property
    def t_end(self) -> float:
        """Arrival time at the goal [s]."""
        return self.t_start + self.profile.duration

    def sample(self, t: float) -> MotionSample:
        tau = float(t) - self.t_start
        if tau <= 0.0:
            return self._rest_start
        if tau >= self._duration:
            return self._rest_goal
        return self._sample_moving(tau)

    def _sample_moving(self, tau: float) -> MotionSample:
        s, sd = self.profile.scalars(tau)
        T, v_o, _ = self._rows.pose_twist(self._P, 0, 0.0, s, sd)
        return _tuple_new(MotionSample, (T, v_o, _ZERO3))


class Waypoints:
    """Poses ``poses`` (M,4,4) reached at ``times`` (M,) [s], strictly increasing.

    Holds ``poses[0]`` before ``times[0]`` and ``poses[-1]`` after ``times[-1]``. On
    segment i the fraction s(t) in [0, 1] follows a rest-to-rest trapezoid whose
    acceleration phases last ``accel_fraction`` of the segment duration:
    ``p = p_i + s (p_{i+1} - p_i)``, ``R = R_i exp(s phi_i)`` with
    ``phi_i = log(R_i^T R_{i+1})`` (body frame, ``|phi_i| < pi``); hence
    ``v_o = s_dot (p_{i+1} - p_i)`` and ``omega = s_dot R_i phi_i``.
    """

    def __init__(self, poses: Sequence[Any], times: Any, accel_fraction: float = 0.25):
        self.times = readonly(check_times(times, "times"))
        if not isinstance(poses, Sequence | np.ndarray):
            raise ConfigError("poses", f"must be a list of poses, got {type(poses).__name__}")
        if len(poses) != len(self.times):
            raise ConfigError(
                "poses", f"must be a list of {len(self.times)} poses (one per entry of times), "
                f"got {len(poses)}"
            )
        self.poses = readonly(np.stack([as_pose(T, join("poses", i)) for i, T in enumerate(poses)]))
        self.accel_fraction = as_float(accel_fraction, "accel_fraction", positive=True)
        if self.accel_fraction > 0.5:
            raise ConfigError("accel_fraction", f"must be in (0, 0.5], got {self.accel_fraction}")
        phis = []
        for i in range(len(self.times) - 1):
            phi = log_so3(self.poses[i, :3, :3].T @ self.poses[i + 1, :3, :3])
            if np.linalg.norm(phi) > np.pi - 1e-3:
                raise ConfigError(
                    join("poses", i + 1),
                    "rotation from the previous pose must be < pi rad (ambiguous axis); "
                    "insert an intermediate waypoint",
                )
            phis.append(phi)
        self._phis = np.array(phis).reshape(-1, 3)
        self._timeline = WaypointTimeline(self.times, self.accel_fraction)
        #: per segment: position increment (S,3) and world rotation axis R_i phi_i (S,3)
        self._dp = self.poses[1:, :3, 3] - self.poses[:-1, :3, 3]
        self._Rphi = np.einsum("sij,sj->si", self.poses[:-1, :3, :3], self._phis)
        # per segment: T = T_i exp(s |phi_i| [k_i]x) with the origin at p_i + s dp_i, affine
        # in sin, 1 - cos of s |phi_i| and s; [v_o; omega] = s_dot [dp_i; R_i phi_i]
        S = len(self.times) - 1
        self._P = np.zeros((max(S, 1), 5, 4, 4))
        self._theta: list[float] = []
        for i in range(S):
            self._P[i], th = pack(self.poses[i], self._phis[i], self._dp[i], self._dp[i],
                                  self._Rphi[i], left=False)  # fmt: skip
            self._theta.append(th)
        self._rows = PoseRows()
        self._t_first = float(self.times[0]) if S else math.inf
        self._t_last = float(self.times[-1])
        self._hold_first = MotionSample(self.poses[0], _ZERO3, _ZERO3)
        self._hold_last = (
            self._sample_segment(len(self.times) - 2, 1.0, 0.0)
            if len(self.times) > 1
            else self._hold_first
        )

    def sample(self, t: float) -> MotionSample:
        if t <= self._t_first:  # one waypoint only: _t_first = inf, always held
            return self._hold_first
        if t >= self._t_last:
            return self._hold_last
        i, s, s_dot = self._timeline.phase(t)
        return self._sample_segment(i, s, s_dot)

    def _sample_segment(self, i: int, s: float, s_dot: float) -> MotionSample:
        return _tuple_new(
            MotionSample, self._rows.pose_twist(self._P, i, s * self._theta[i], s, s_dot)
        )


#: YAML ``type`` -> the keys each motion accepts (besides ``type``).
MOTION_KEYS: dict[str, tuple[str, ...]] = {
    "static": ("pose",),
    "constant_twist": ("pose", "v", "omega", "t0"),
    "linear_trapezoid": ("pose", "goal", "direction", "distance", "v_max", "a_max", "t_start"),
    "waypoints": ("poses", "times", "accel_fraction"),
}


def motion_from_config(cfg: Mapping[str, Any], path: str) -> Motion:
    """Build a motion from its YAML mapping (what ``yaml.safe_load`` gives).

    ``{type: static, pose: POSE}``,
    ``{type: constant_twist, pose: POSE, v: [3] m/s, omega: [3] rad/s, t0: s}``,
    ``{type: linear_trapezoid, pose: POSE, goal: [3] m | direction: [3] + distance: m,
    v_max: m/s, a_max: m/s^2, t_start: s}``,
    ``{type: waypoints, poses: [POSE, ...], times: [s, ...], accel_fraction: 0.25}``,
    where ``POSE = {position: [x, y, z] m, rpy: [r, p, y] rad}``. Errors name the key path.
    """
    if not isinstance(cfg, Mapping):
        raise ConfigError(path, f"must be a mapping with a 'type' key, got {cfg!r}")
    kind = as_str(cfg.get("type"), join(path, "type"), MOTION_KEYS)
    check_keys(cfg, path, ("type", *MOTION_KEYS[kind]))

    def pose(key: str) -> np.ndarray:
        return pose_from_config(cfg.get(key, {}), join(path, key))

    try:
        if kind == "static":
            return Static(pose("pose"))
        if kind == "constant_twist":
            return ConstantTwist(
                pose("pose"), cfg.get("v", [0, 0, 0]), cfg.get("omega", [0, 0, 0]),
                cfg.get("t0", 0.0),
            )  # fmt: skip
        if kind == "linear_trapezoid":
            for key in ("v_max", "a_max"):
                if key not in cfg:
                    raise ConfigError(key, "required key is missing")
            return LinearTrapezoid(
                pose("pose"), cfg["v_max"], cfg["a_max"], cfg.get("t_start", 0.0),
                p_goal=cfg.get("goal"), direction=cfg.get("direction"),
                distance=cfg.get("distance"),
            )  # fmt: skip
        if "poses" not in cfg or "times" not in cfg:
            raise ConfigError("poses" if "poses" not in cfg else "times", "required key is missing")
        poses = cfg["poses"]
        if not isinstance(poses, Sequence) or isinstance(poses, str):
            raise ConfigError("poses", f"must be a list of poses, got {poses!r}")
        Ts = [pose_from_config(p, join(join(path, "poses"), i)) for i, p in enumerate(poses)]
        return Waypoints(Ts, cfg["times"], cfg.get("accel_fraction", 0.25))
    except ConfigError as exc:
        if exc.path.startswith(path) and path:
            raise
        raise rewrap(exc, path, {"T_wl": "pose", "T0": "pose", "T_start": "pose",
                                 "p_goal": "goal"}) from None  # fmt: skip
