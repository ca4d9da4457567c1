"""``obstacle``: a box sweeping through the workspace, across a random point of the arm.

Each draw: a link and a point on its collision surface (as ``approach``); a box with each
edge drawn uniformly from ``size_m``, in a uniformly random orientation; a straight path
through the point in a uniformly random direction, from ``distance_m`` before it to
``distance_m`` beyond it (both drawn), on one rest-to-rest trapezoid peaking at a speed
from ``speed_mps``. The same rejections as ``approach``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kssf_qp import config_reader as cr
from kssf_qp.sweep.families.base import Draw, Family, range2, segment_time
from kssf_qp.sweep.families.box_path import box_source, check_box_path
from kssf_qp.sweep.frozen import random_rotation


class ObstacleFamily(Family):
    name = "obstacle"
    KEYS = ("size_m", "distance_m", "tail_s", "kind")
    REASONS = ("start_in_contact", "below_floor", "through_base", "misses")

    def _parse(self, d: Mapping[str, Any], path: str) -> None:
        self.size_m = range2(d, "size_m", path, (0.1, 0.3))
        self.distance_m = range2(d, "distance_m", path, (0.5, 0.9))
        self.tail_s = cr.get_float(d, "tail_s", path, 0.3, ge=0)
        self.kind = cr.get_str(d, "kind", path, "obstacle", choices=("human", "obstacle"))

    def _try(self, rng: np.random.Generator, robot) -> Draw | str:
        c = self.common
        link, aim = self.aim(rng, robot)
        size = rng.uniform(*self.size_m, size=3)
        R = random_rotation(rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        before, beyond = (float(x) for x in rng.uniform(*self.distance_m, size=2))
        speed = float(rng.uniform(*c.speed_mps))
        start, end = aim + before * u, aim - beyond * u
        why = check_box_path(robot, size, R, start, end, samples=c.path_samples,
                             clearance=c.start_clearance_m, floor_z=self.floor(robot))
        if why is not None:
            return why
        seg = segment_time(before + beyond, speed, c.accel_fraction)
        source = box_source("obstacle", self.kind, size, R, [start, end],
                            [c.t_start_s, c.t_start_s + seg], c.accel_fraction)
        params = {"family.link": link, "family.speed_mps": speed,
                  "family.distance_m": before, "family.size_x": float(size[0]),
                  "family.size_y": float(size[1]), "family.size_z": float(size[2]),
                  "family.aim_x": float(aim[0]), "family.aim_y": float(aim[1]),
                  "family.aim_z": float(aim[2]),
                  "family.forced_link": robot.forced_link(size, R, start, end, c.t_start_s,
                                                          c.t_start_s + seg, c.accel_fraction)}
        return Draw([source], c.t_start_s + seg + self.tail_s, params)
