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

    def reset(self) -> None:
        """Forget earlier calls (this measure keeps none)."""

    def distances(self, q: np.ndarray, t: float, poses: np.ndarray | None = None,
                  capsules: np.ndarray | None = None) -> Distances:
        """Distances at ``q``, time ``t`` (``poses`` (S,4,4): the sources' true poses at
        ``t`` if the caller has them already; ``capsules``: the robot's capsule segments at
        ``q``, ``Kinematics.capsule_endpoints``, which a measure may use for its bounds)."""
        if poses is None:
            poses = [true_pose(s, t) for s in self.sources]
        d = self.checker.external_distances(q, poses) if self.sources else np.zeros(0)
        self_ = float(self.checker.self_distance(q)) if self.self_distance else float("nan")
        return self._record(d, self_)

    def _record(self, d: np.ndarray, d_self: float) -> Distances:
        """The record of one instant from the per-source values ``d`` (S,) and the
        arm-arm value (used only when the self distance is measured)."""
        human = float(np.min(d[self._human])) if self._human else float("nan")
        obstacle = float(np.min(d[self._obstacle])) if self._obstacle else float("nan")
        self_ = float(d_self) if self.self_distance else float("nan")
        return Distances(human, obstacle, self_, self._per_source(d))

    def refine(self) -> dict[int, Distances]:
        """Corrections after the run, by call index: none (every call was exact)."""
        return {}


class MinimumGroundTruth(GroundTruth):
    """Ground truth that keeps only the run's minima exact (what a sweep's rows need).

    During the run a call measures nothing: it keeps the call's ``q`` and object poses and
    records NaN. After the run, :meth:`refine` finds the minima: it places the robot at
    every kept ``q`` for the bounding-sphere lower bounds of every object's distance and of
    the arm-arm distance (:meth:`CollisionChecker.lower_bounds`), then, per object, measures
    the calls in increasing order of their lower bound with coal
    (:meth:`CollisionChecker.external_distances`, the best distance found so far as the
    cutoff) until the next lower bound is at least the best distance found: no call left
    unmeasured can be closer. A call whose capsule bound
    (:meth:`CollisionChecker.capsule_bounds`) already says so is not measured either, nor
    a call whose state (``q`` and the object's pose) an earlier call measured had (a pair
    at rest repeats one state over many ticks). When
    every object is a box and every call brought the robot's capsule segments, the capsule
    bounds of all calls come from one compiled pass over the segments
    (:meth:`CollisionChecker.capsule_bounds_series`) and replace the spheres: the robot is
    placed only at the calls that are measured; the arm-arm distance is bounded the same
    way from the capsule pairs that contain its measured pairs
    (:meth:`CollisionChecker.self_bounds_series`). The
    refined series hold the measured calls (exact below the best, else a lower bound at
    least the series' minimum) and NaN elsewhere, so the minimum of each series is exactly
    the minimum over the calls, as if every call had been measured; the series are not
    distance curves (do not plot them). Call :meth:`reset` before reusing it for a run.
    """

    def __init__(self, checker, sources: Sequence, *, self_distance: bool = True):
        super().__init__(checker, sources, self_distance=self_distance)
        self.reset()

    def reset(self) -> None:
        self._q: list[np.ndarray] = []
        self._T: list[np.ndarray] = []
        self._E: list[np.ndarray] | None = []  # capsule segments, None once a call had none
        nan = float("nan")
        self._nan = Distances(nan, nan, nan, np.full(len(self.sources), nan))
        #: per object, the call (index since :meth:`reset`) whose measured, exact distance
        #: is the minimum :meth:`refine` found (-1: not measured, or no call)
        self.argmin = np.full(len(self.sources), -1)

    def distances(self, q: np.ndarray, t: float, poses: np.ndarray | None = None,
                  capsules: np.ndarray | None = None) -> Distances:
        """Keep ``q``, the objects' poses at time ``t`` (``poses`` (S,4,4): the sources'
        true poses at ``t`` if the caller has them already) and the robot's capsule
        segments at ``q`` (``capsules``, ``Kinematics.capsule_endpoints``: with them for
        every call, :meth:`refine` bounds box objects without placing the robot) for
        :meth:`refine`; the record is NaN."""
        if poses is None:
            poses = np.array([true_pose(s, t) for s in self.sources]).reshape(-1, 4, 4)
        self._q.append(np.array(q, dtype=float))
        self._T.append(np.array(poses, dtype=float))
        if capsules is None:
            self._E = None
        elif self._E is not None:
            self._E.append(np.array(capsules, dtype=float))
        return self._nan

    def refine(self) -> dict[int, Distances]:
        """The measured calls, by call index (0 = the first call since :meth:`reset`), each
        with its record (NaN for what was not measured at that call)."""
        n, S = len(self._q), len(self.sources)
        if n == 0:
            return {}
        measured = self._human + self._obstacle
        E = None if self._E is None else np.array(self._E)  # (n, C, 2, 3) per call
        cap = None  # the capsule bounds of every call at once, when every object is a box
        if E is not None and measured:
            cap = self.checker.capsule_bounds_series(E, np.array(self._T))
            if cap is not None and not np.all(cap[:, measured] > -np.inf):
                cap = None
        value = np.empty((n, S))
        value_self = np.full(n, np.nan)
        own_caps = None  # the arm-arm capsule bounds of every call at once
        if self.self_distance and E is not None:
            own_caps = self.checker.self_bounds_series(E)
        if cap is not None:
            value[:] = cap
            if own_caps is not None:
                value_self[:] = own_caps
            elif self.self_distance:
                for i in range(n):
                    value_self[i] = self.checker.lower_bounds(self._q[i], self._T[i])[1]
        else:
            for i in range(n):
                value[i], value_self[i] = self.checker.lower_bounds(
                    self._q[i], self._T[i], self_pairs=self.self_distance)
            if own_caps is not None:  # two lower bounds: the larger
                value_self = np.maximum(value_self, own_caps)
        ext = np.zeros(n, dtype=bool)  # calls measured with coal, objects / arm-arm
        own = np.zeros(n, dtype=bool)
        exact = np.zeros((n, S), dtype=bool)
        best = np.full(S, np.inf)
        self.argmin = np.full(S, -1)
        tight = np.full(n, cap is not None)  # the capsule bound is in value[i]
        for s in measured:
            v0 = value[:, s].copy()  # the order, and the stop, by the values at this point
            seen = set()  # states (q, pose of s) measured for s in this pass
            for i in np.argsort(v0, kind="stable"):
                if v0[i] >= best[s]:
                    break
                key = (self._q[i].tobytes(), self._T[i][s].tobytes())
                if key in seen:  # the same state again (a resting pair): its distance is
                    continue     # exact and >= best[s], or >= the cutoff it was measured at
                if not tight[i]:  # the capsule bound first: most calls end here
                    tight[i] = True
                    value[i] = np.maximum(value[i], self.checker.capsule_bounds(
                        self._q[i], self._T[i]))
                if exact[i, s] or value[i, s] >= best[s]:
                    continue
                cut = np.where(value[i] < best, best, -np.inf)  # measure where it may help
                d = self.checker.external_distances(self._q[i], self._T[i], cutoff=cut)
                hit = d < cut  # exact below the cutoff, else a lower bound >= it
                exact[i] |= hit
                best = np.where(hit, d, best)
                self.argmin[hit] = i
                value[i] = np.maximum(value[i], d)
                value[i, hit] = d[hit]
                ext[i] = True
                seen.add(key)
        if self.self_distance:
            best_self = np.inf
            seen_q = set()
            for i in np.argsort(value_self, kind="stable"):
                if value_self[i] >= best_self:
                    break
                key = self._q[i].tobytes()
                if key in seen_q:  # the same q again: nothing below best_self to find
                    continue
                seen_q.add(key)
                d = float(self.checker.self_distance(self._q[i], cutoff=best_self))
                value_self[i] = max(value_self[i], d) if d >= best_self else d
                best_self = min(best_self, d)
                own[i] = True
        none = np.full(S, np.nan)
        return {int(i): self._record(value[i] if ext[i] else none,
                                     value_self[i] if own[i] else np.nan)
                for i in np.flatnonzero(ext | own)}
