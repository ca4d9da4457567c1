"""What every scenario family shares: drawing with rejection, and the family keys common
to all of them.

A family turns a seeded generator and the :class:`~kssf_qp.sweep.frozen.FrozenRobot` into
one encounter: the task file's ``sources`` list, the scenario's duration and the drawn
parameters (``family.*`` columns of the sweep's rows). A draw that fails one of the
family's checks is rejected with a reason and drawn again, up to ``max_tries``; the
rejections are counted per reason in the accepted draw's parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError, KssfError

#: Keys every family accepts (besides its own).
COMMON_KEYS = ("type", "links", "speed_mps", "t_start_s", "accel_fraction", "start_clearance_m",
               "floor_z", "max_tries", "path_samples")


class Draw(NamedTuple):
    """One accepted encounter: task ``sources``, ``duration_s`` [s], ``params``."""

    sources: list[dict]
    duration_s: float
    params: dict[str, Any]


@dataclass(frozen=True)
class Common:
    """``links`` (None: every moving link), ``speed_mps`` (low, high) peak speed [m/s],
    ``t_start_s`` [s] motion start, ``accel_fraction`` of each trapezoid segment,
    ``start_clearance_m`` [m] free space at the start, ``floor_z`` [m] (None: the robot
    base's lowest point), ``max_tries`` per scenario, ``path_samples`` checked poses."""

    links: tuple[str, ...] | None = None
    speed_mps: tuple[float, float] = (0.25, 2.0)
    t_start_s: float = 0.2
    accel_fraction: float = 0.25
    start_clearance_m: float = 0.05
    floor_z: float | None = None
    max_tries: int = 200
    path_samples: int = 24

    @classmethod
    def from_config(cls, d: Mapping[str, Any], path: str) -> Common:
        links = d.get("links")
        if links is not None:
            if not isinstance(links, list) or not links:
                raise ConfigError(f"{path}.links", f"must be a non-empty list of link names, "
                                                   f"got {links!r}")
            links = tuple(cr.string(x, f"{path}.links[{i}]") for i, x in enumerate(links))
        return cls(
            links=links,
            speed_mps=range2(d, "speed_mps", path, (0.25, 2.0)),
            t_start_s=cr.get_float(d, "t_start_s", path, 0.2, ge=0),
            accel_fraction=cr.get_float(d, "accel_fraction", path, 0.25, gt=0, le=0.5),
            start_clearance_m=cr.get_float(d, "start_clearance_m", path, 0.05, ge=0),
            floor_z=cr.get_float(d, "floor_z", path, None),
            max_tries=cr.get_int(d, "max_tries", path, 200, ge=1),
            path_samples=cr.get_int(d, "path_samples", path, 24, ge=2),
        )


def range2(d: Mapping[str, Any], key: str, path: str, default: tuple[float, float],
           *, positive: bool = True) -> tuple[float, float]:
    """``[low, high]`` with ``0 < low <= high`` (a single number: ``low = high``)."""
    if key not in d:
        return default
    v = d[key]
    where = f"{path}.{key}"
    vals = cr.vector(v if isinstance(v, list) else [v, v], where, 2)
    lo, hi = float(vals[0]), float(vals[1])
    if (positive and lo <= 0) or lo > hi:
        raise ConfigError(where, f"must be [low, high] with 0 < low <= high, got {v!r}")
    return lo, hi


class Family:
    """Base of the families: subclasses set ``name``, ``KEYS``, ``REASONS`` and implement
    ``_parse(d, path)`` and ``_try(rng, robot) -> Draw | str`` (a string: the reason the
    draw is rejected, one of ``REASONS``)."""

    name = ""
    KEYS: tuple[str, ...] = ()
    REASONS: tuple[str, ...] = ()

    def __init__(self, d: Mapping[str, Any], path: str):
        cr.check_keys(d, path, (*COMMON_KEYS, *self.KEYS))
        self.common = Common.from_config(d, path)
        self._parse(d, path)

    def _parse(self, d: Mapping[str, Any], path: str) -> None:
        raise NotImplementedError

    def _try(self, rng: np.random.Generator, robot) -> Draw | str:
        raise NotImplementedError

    def links(self, robot) -> tuple[str, ...]:
        """The links this family aims at (checked against the robot)."""
        if self.common.links is None:
            return robot.links
        for i, name in enumerate(self.common.links):
            if name not in robot.links:
                raise ConfigError(f"family.links[{i}]", f"unknown link {name!r}; allowed "
                                                        f"(the robot's moving links): "
                                                        f"{', '.join(robot.links)}")
        return self.common.links

    def aim(self, rng: np.random.Generator, robot) -> tuple[str, np.ndarray]:
        """A link drawn uniformly among :meth:`links` and a point [m] on its surface."""
        links = self.links(robot)
        link = links[int(rng.integers(len(links)))]
        return link, robot.surface_point(link, rng)

    def floor(self, robot) -> float:
        return robot.floor_z if self.common.floor_z is None else self.common.floor_z

    def draw(self, rng: np.random.Generator, robot) -> Draw:
        """An accepted encounter; rejections are counted in ``params``
        (``family.rejected`` and ``family.rejected.<reason>``)."""
        counts = dict.fromkeys(self.REASONS, 0)
        for _ in range(self.common.max_tries):
            out = self._try(rng, robot)
            if isinstance(out, Draw):
                params = {"family": self.name, **out.params,
                          "family.rejected": sum(counts.values())}
                params.update({f"family.rejected.{k}": v for k, v in counts.items()})
                return Draw(out.sources, out.duration_s, params)
            counts[out] += 1
        raise KssfError(f"family {self.name}: no acceptable draw in {self.common.max_tries} "
                        f"tries (rejected: {counts}); widen the family's ranges")


def pose_cfg(T: np.ndarray) -> dict:
    """A task-file pose mapping ``{position, rpy}`` of a (4,4) transform."""
    import pinocchio as pin

    return {"position": [float(x) for x in T[:3, 3]],
            "rpy": [float(x) for x in pin.rpy.matrixToRpy(T[:3, :3])]}


def segment_time(length: float, speed: float, accel_fraction: float) -> float:
    """Duration [s] of a rest-to-rest trapezoid segment of ``length`` [m] peaking at
    ``speed`` [m/s] (``v_peak = length / (T (1 - accel_fraction))``)."""
    return length / (speed * (1.0 - accel_fraction))
