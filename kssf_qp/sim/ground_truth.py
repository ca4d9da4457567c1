"""Ground-truth distances of a run: coal, on the true poses of every source.

The controller sees what the tracker delivers (``Source.state``); the yardstick uses the
truth (``Source.true_pose`` when a source has one, e.g. the human, else its state's pose).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np


class Distances(NamedTuple):
    """Distances at one instant [m]; NaN where there is nothing to measure.

    ``human``/``obstacle``: the smallest over the sources of that kind; ``self_``: the
    smallest arm-arm distance; ``per_source (S,)``: each source's own distance, in the
    order of the sources (NaN for a source of another kind, e.g. ``self``).
    """

    human: float
    obstacle: float
    self_: float
    per_source: np.ndarray


def true_pose(source, t: float) -> np.ndarray:
    """The true world pose ``T_wl`` (4x4) of a source at time t [s]."""
    getter = getattr(source, "true_pose", None)
    return getter(t) if getter is not None else source.state(t).T_wl


class GroundTruth:
    """Distances between the robot's URDF collision model and the scene, via coal.

    ``checker`` is a :class:`kssf_qp.robot.collision.CollisionChecker` built for the robot
    and the scene's source geometries; ``self_distance`` switches the arm-arm measure.
    """

    def __init__(self, checker, sources: Sequence, *, self_distance: bool = True):
        self.checker = checker
        self.sources = list(sources)
        self.self_distance = bool(self_distance) and checker.has_self_pairs
        self._human = [i for i, s in enumerate(self.sources) if s.kind == "human"]
        self._obstacle = [i for i, s in enumerate(self.sources) if s.kind == "obstacle"]

    def _per_source(self, d: np.ndarray) -> np.ndarray:
        """Each source's distance (NaN for sources of other kinds)."""
        per_source = np.full(len(self.sources), np.nan)
        measured = self._human + self._obstacle
        per_source[measured] = d[measured]
        return per_source

    def distances(self, q: np.ndarray, t: float) -> Distances:
        poses = [true_pose(s, t) for s in self.sources]
        d = self.checker.external_distances(q, poses) if self.sources else np.zeros(0)
        human = float(np.min(d[self._human])) if self._human else float("nan")
        obstacle = float(np.min(d[self._obstacle])) if self._obstacle else float("nan")
        self_ = float(self.checker.self_distance(q)) if self.self_distance else float("nan")
        return Distances(human, obstacle, self_, self._per_source(d))


class MinimumGroundTruth(GroundTruth):
    """Ground truth that keeps only the run's minima exact (what a sweep's rows need).

    Each call passes the running minimum per object (and of the arm-arm distance) to the
    checker as its cutoff: an object whose bounding spheres already say it cannot come
    closer than it has been is not measured pair by pair, and the value recorded for it
    is a lower bound at least that running minimum. The minimum of every recorded series
    is therefore the exact minimum over the ticks measured; the series between the minima
    are not distances (do not plot them). Call :meth:`reset` before reusing it for a run.
    """

    def __init__(self, checker, sources: Sequence, *, self_distance: bool = True):
        super().__init__(checker, sources, self_distance=self_distance)
        self.reset()

    def reset(self) -> None:
        self._ext_min = np.full(len(self.sources), np.inf)
        self._self_min = np.inf

    def distances(self, q: np.ndarray, t: float) -> Distances:
        if self.sources:
            poses = [true_pose(s, t) for s in self.sources]
            d = self.checker.external_distances(q, poses, cutoff=self._ext_min)
            np.minimum(self._ext_min, d, out=self._ext_min)
        else:
            d = np.zeros(0)
        human = float(np.min(d[self._human])) if self._human else float("nan")
        obstacle = float(np.min(d[self._obstacle])) if self._obstacle else float("nan")
        self_ = float("nan")
        if self.self_distance:
            self_ = float(self.checker.self_distance(q, cutoff=self._self_min))
            self._self_min = min(self._self_min, self_)
        return Distances(human, obstacle, self_, self._per_source(d))
