"""``reach``: a person standing near the robot reaches a random point of the arm.

Each draw: a link and a point on its collision surface (as ``approach``); a stature from
``stature_m``; the reaching side (``side``: right, left or random); the person stands on
the floor (``floor_z``) facing the point from a uniformly random horizontal direction, the
shoulder ``reach_fraction`` x (upper arm + forearm + hand) away from the hand's goal, which
lies ``depth_m`` beyond the point on the line from the shoulder. The arm moves from
hanging to the reach on a rest-to-rest trapezoid whose hand speed peaks at a speed drawn
from ``speed_mps`` (elbow by the two-link solution with the elbow below the arm; wrist
and hand on the shoulder-to-goal line, bone lengths kept at the goal), holds ``hold_s``,
and with probability ``retract`` goes back. The person is seen through ``tracker`` (the
task schema's tracker mapping; its seed is drawn). Rejected: out of reach, any box of the
person closer than ``start_clearance_m`` to the robot at the start, touching the fixed
base, never penetrating the frozen arm. ``family.escape_mps``: the fastest the aimed point
can move along the hand's path at the initial posture
(:meth:`~kssf_qp.sweep.frozen.FrozenRobot.escape_speed`). ``family.forced_link``: a link
that the person's boxes meet on the way in, at some instant, in every pose its joints can
reach by then (:mod:`kssf_qp.sweep.forced`), or None.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kssf_qp import config_reader as cr
from kssf_qp.sweep.families.base import Draw, Family, range2, segment_time
from kssf_qp.world.human.body import PART_NAMES, HumanBody
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX
from kssf_qp.world.trapezoid import WaypointTimeline

DEFAULT_TRACKER = {"rate_hz": 30.0, "latency_s": 0.05, "noise_std_m": 0.005,
                   "tracking_timeout_s": 0.1, "running_before_start": True}


class ReachFamily(Family):
    name = "reach"
    KEYS = ("stature_m", "side", "reach_fraction", "depth_m", "retract", "hold_s", "tail_s",
            "tracker")
    REASONS = ("out_of_reach", "start_in_contact", "through_base", "misses")

    def _parse(self, d: Mapping[str, Any], path: str) -> None:
        self.stature_m = range2(d, "stature_m", path, (1.6, 1.9))
        self.side = cr.get_str(d, "side", path, "random", choices=("right", "left", "random"))
        self.reach_fraction = range2(d, "reach_fraction", path, (0.6, 0.9))
        self.depth_m = cr.get_float(d, "depth_m", path, 0.05, ge=0)
        self.retract = cr.get_float(d, "retract", path, 0.5, ge=0, le=1)
        self.hold_s = cr.get_float(d, "hold_s", path, 0.3, ge=0)
        self.tail_s = cr.get_float(d, "tail_s", path, 0.3, ge=0)
        tracker = d.get("tracker", DEFAULT_TRACKER)
        self.tracker = None if tracker is None else dict(cr.mapping(tracker, f"{path}.tracker"))

    def _try(self, rng: np.random.Generator, robot) -> Draw | str:
        c = self.common
        link, aim = self.aim(rng, robot)
        stature = float(rng.uniform(*self.stature_m))
        side = self.side if self.side != "random" else ("right", "left")[int(rng.integers(2))]
        frac = float(rng.uniform(*self.reach_fraction))
        psi = float(rng.uniform(0.0, 2 * np.pi))
        speed = float(rng.uniform(*c.speed_mps))
        retract = bool(rng.uniform() < self.retract)
        tracker_seed = int(rng.integers(2**31 - 1))
        body = HumanBody(stature)
        kp_h = body.neutral_keypoints()
        ks, ke, kw, kh = (KEYPOINT_INDEX[f"{j}_{side}"]
                          for j in ("shoulder", "elbow", "wrist", "hand"))
        ua = np.linalg.norm(kp_h[ke] - kp_h[ks])
        fa = np.linalg.norm(kp_h[kw] - kp_h[ke])
        hand = np.linalg.norm(kp_h[kh] - kp_h[kw])
        floor = self.floor(robot)
        # shoulder S: |S - aim| = reach - depth, at the body's shoulder height above the floor
        reach = frac * (ua + fa + hand)
        dz = floor + kp_h[ks][2] - aim[2]
        if reach - self.depth_m <= abs(dz):
            return "out_of_reach"
        rho = np.sqrt((reach - self.depth_m) ** 2 - dz**2)
        S = aim + np.array([rho * np.cos(psi), rho * np.sin(psi), dz])
        u = (aim - S) / np.linalg.norm(aim - S)
        yaw = float(np.arctan2(u[1], u[0]))                # frame h's x toward the point
        Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                       [0.0, 0.0, 1.0]])
        origin = S - Rz @ kp_h[ks]
        T_wh = np.eye(4)
        T_wh[:3, :3], T_wh[:3, 3] = Rz, origin
        kp0 = body.neutral_keypoints(T_wh)
        goal_hand = aim + self.depth_m * u
        goal_wrist = goal_hand - hand * u
        w = np.linalg.norm(goal_wrist - S)
        wd = (goal_wrist - S) / w
        a = (ua**2 - fa**2 + w**2) / (2 * w)
        b = np.sqrt(max(ua**2 - a**2, 0.0))
        down = np.array([0.0, 0.0, -1.0]) + wd[2] * wd     # -z minus its part along wd
        n = down / np.linalg.norm(down) if np.linalg.norm(down) > 1e-6 else Rz[:, 1]
        goal_elbow = S + a * wd + b * n
        kp1 = kp0.copy()
        kp1[ke], kp1[kw], kp1[kh] = goal_elbow, goal_wrist, goal_hand
        why = self._check(robot, body, kp0, kp1)
        if why is not None:
            return why
        seg = segment_time(float(np.linalg.norm(goal_hand - kp0[kh])), speed, c.accel_fraction)
        t0, t1 = c.t_start_s, c.t_start_s + seg
        to_h = np.linalg.inv(T_wh)

        def h(p):
            return [float(x) for x in to_h[:3, :3] @ p + to_h[:3, 3]]

        keypoints = {}
        for k, name in ((ke, "elbow"), (kw, "wrist"), (kh, "hand")):
            wps = [{"t": t0, "position": h(kp0[k])}, {"t": t1, "position": h(kp1[k])}]
            if retract:
                wps += [{"t": t1 + self.hold_s, "position": h(kp1[k])},
                        {"t": t1 + self.hold_s + seg, "position": h(kp0[k])}]
            keypoints[f"{name}_{side}"] = wps
        end = t1 + self.hold_s + (seg if retract else 0.0)
        source = {"type": "human", "name": "human", "body": {"stature_m": stature},
                  "placement": {"position": [float(x) for x in origin], "rpy": [0.0, 0.0, yaw]},
                  "motion": {"type": "script", "keypoints": keypoints,
                             "accel_fraction": c.accel_fraction}}
        if self.tracker is not None:
            source["tracker"] = {**self.tracker, "seed": tracker_seed}
        else:
            source["tracker"] = None
        params = {"family.link": link, "family.side": side, "family.stature_m": stature,
                  "family.speed_mps": speed, "family.reach_fraction": frac,
                  "family.retract": retract, "family.aim_x": float(aim[0]),
                  "family.aim_y": float(aim[1]), "family.aim_z": float(aim[2]),
                  "family.t_arrive_s": t1,
                  "family.escape_mps": robot.escape_speed(link, aim, goal_hand - kp0[kh]),
                  "family.forced_link": self._forced(robot, body, kp0, kp1, t0, t1, speed)}
        return Draw([source], end + self.tail_s, params)

    def _forced(self, robot, body: HumanBody, kp0, kp1, t0: float, t1: float,
                speed: float) -> str | None:
        """The link the person's boxes meet in every pose its joints can reach by then, on
        the way in (the keypoints share one trapezoid from ``kp0`` to ``kp1``), or None."""
        timeline = WaypointTimeline(np.array([t0, t1]), self.common.accel_fraction)
        sizes = [body.size(p) for p in PART_NAMES]

        def poses_at(t: float):  # the phase is 0 before t0 and 1 after t1
            return body.box_poses(kp0 + timeline.phase(t)[1] * (kp1 - kp0)).T

        return robot.forced_link_on(sizes, poses_at, t0, t1, speed)

    def _check(self, robot, body: HumanBody, kp0: np.ndarray, kp1: np.ndarray) -> str | None:
        sizes = [("box", body.size(p)) for p in PART_NAMES]
        hit = False
        for j, s in enumerate(np.linspace(0.0, 1.0, self.common.path_samples)):
            T = body.box_poses(kp0 + s * (kp1 - kp0)).T
            for geom, T_i in zip(sizes, T, strict=True):
                if j == 0 and robot.below(geom, T_i, self.common.start_clearance_m, "all"):
                    return "start_in_contact"
                if robot.below(geom, T_i, 0.0, "base"):
                    return "through_base"
                hit = hit or robot.below(geom, T_i, 0.0, "moving")
        return None if hit else "misses"
