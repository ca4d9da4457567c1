"""``approach``: a human-kind box (forearm- or hand-sized) flying at a random point of the arm.

Each draw: a link of the arm (uniformly among the family's ``links``) and a point on its
collision surface; a box size (uniformly among ``sizes``) in a uniformly random
orientation; a start ``distance_m`` away from the point in a uniformly random direction;
a straight path through the point that stops ``depth_m`` beyond it, on a rest-to-rest
trapezoid peaking at a speed drawn uniformly from ``speed_mps``; with probability
``retract`` the box goes back to the start after ``hold_s``. The scenario lasts until
``tail_s`` after the motion ends. Draws whose box starts in contact, goes below the floor,
touches the fixed base or never penetrates the frozen arm are rejected (and counted).
``family.escape_mps`` is the fastest the aimed point can move along the box's path at the
initial posture (:meth:`~kssf_qp.sweep.frozen.FrozenRobot.escape_speed`): below the peak
speed, that point cannot outrun the box.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError
from kssf_qp.sweep.families.base import Draw, Family, range2, segment_time
from kssf_qp.sweep.families.box_path import box_source, check_box_path
from kssf_qp.sweep.frozen import random_rotation

#: Human-kind box sizes [m] (the human model's forearm and hand boxes at 1.75 m stature).
DEFAULT_SIZES = {"forearm": (0.08, 0.08, 0.2555), "hand": (0.09, 0.03, 0.189)}


class ApproachFamily(Family):
    name = "approach"
    KEYS = ("sizes", "distance_m", "depth_m", "retract", "hold_s", "tail_s", "kind")
    REASONS = ("start_in_contact", "below_floor", "through_base", "misses")

    def _parse(self, d: Mapping[str, Any], path: str) -> None:
        sizes = cr.mapping(d.get("sizes", DEFAULT_SIZES), f"{path}.sizes")
        if not sizes:
            raise ConfigError(f"{path}.sizes", "must name at least one box size")
        self.sizes = {str(k): cr.vector(v, f"{path}.sizes.{k}", 3, unit="m")
                      for k, v in sizes.items()}
        for k, v in self.sizes.items():
            if np.any(v <= 0):
                raise ConfigError(f"{path}.sizes.{k}", f"must be 3 numbers > 0 [m], got "
                                                       f"{v.tolist()}")
        self.distance_m = range2(d, "distance_m", path, (0.6, 1.0))
        self.depth_m = cr.get_float(d, "depth_m", path, 0.05, ge=0)
        self.retract = cr.get_float(d, "retract", path, 0.5, ge=0, le=1)
        self.hold_s = cr.get_float(d, "hold_s", path, 0.3, ge=0)
        self.tail_s = cr.get_float(d, "tail_s", path, 0.3, ge=0)
        self.kind = cr.get_str(d, "kind", path, "human", choices=("human", "obstacle"))

    def _try(self, rng: np.random.Generator, robot) -> Draw | str:
        c = self.common
        link, aim = self.aim(rng, robot)
        names = list(self.sizes)
        size_name = names[int(rng.integers(len(names)))]
        size = self.sizes[size_name]
        R = random_rotation(rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        dist = float(rng.uniform(*self.distance_m))
        speed = float(rng.uniform(*c.speed_mps))
        retract = bool(rng.uniform() < self.retract)
        start = aim + dist * u
        goal = aim - self.depth_m * u
        why = check_box_path(robot, size, R, start, goal, samples=c.path_samples,
                             clearance=c.start_clearance_m, floor_z=self.floor(robot))
        if why is not None:
            return why
        seg = segment_time(dist + self.depth_m, speed, c.accel_fraction)
        t_arrive = c.t_start_s + seg
        points, times = [start, goal], [c.t_start_s, t_arrive]
        end = t_arrive + self.hold_s
        if retract:
            points += [goal, start]
            times += [end, end + seg]
            end = times[-1]
        source = box_source("approach", self.kind, size, R, points, times, c.accel_fraction)
        params = {"family.link": link, "family.size": size_name,
                  "family.speed_mps": speed, "family.distance_m": dist,
                  "family.retract": retract, "family.aim_x": float(aim[0]),
                  "family.aim_y": float(aim[1]), "family.aim_z": float(aim[2]),
                  "family.t_arrive_s": t_arrive,
                  "family.escape_mps": robot.escape_speed(link, aim, u),
                  "family.forced_link": robot.forced_link(size, R, start, goal, c.t_start_s,
                                                          t_arrive, c.accel_fraction)}
        return Draw([source], end + self.tail_s, params)
