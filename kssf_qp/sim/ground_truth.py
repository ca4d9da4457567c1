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

    def distances(self, q: np.ndarray, t: float) -> Distances:
        poses = [true_pose(s, t) for s in self.sources]
        d = self.checker.external_distances(q, poses) if self.sources else np.zeros(0)
        human = float(np.min(d[self._human])) if self._human else float("nan")
        obstacle = float(np.min(d[self._obstacle])) if self._obstacle else float("nan")
        self_ = float(self.checker.self_distance(q)) if self.self_distance else float("nan")
        per_source = np.full(len(self.sources), np.nan)
        measured = self._human + self._obstacle
        per_source[measured] = d[measured]
        return Distances(human, obstacle, self_, per_source)
