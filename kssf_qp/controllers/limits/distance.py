"""Distance constraints (velocity damper) between the robot's capsules and the danger sources.

For every pair (robot capsule, source box) and (capsule of one arm, capsule of another)
whose signed distance ``d`` is below the influence distance ``d_i``, one row

    n^T (J_w qdot - v_s(w_s)) >= -xi (d - d_s) / (d_i - d_s)

i.e. ``G qdot <= h`` with ``G = -n^T J_w`` and ``h = xi (d - d_s)/(d_i - d_s) - n^T v_s``:
the distance may shrink at most at the rate ``xi`` [m/s] at ``d_i``, and at a rate that
falls linearly to zero at the safety distance ``d_s`` (below it, the row asks the robot
to move away). ``n`` is the unit normal from the source to the robot, ``w`` the robot's
witness point, ``J_w = J_v - skew(w - o) J_omega`` the translational Jacobian of ``w``
from the 6-D LOCAL_WORLD_ALIGNED Jacobian of the capsule's joint origin ``o``, and
``v_s(w_s) = v_o + omega x (w_s - p_wl)`` the velocity of the source's witness point
``w_s`` from its tracked twist: the row anticipates the source's motion. Since
``d`` changes at the rate ``n^T (J_w qdot - v_s)`` (the witness points' velocities along
the normal; exact wherever the witness is unique), the row bounds ``dd/dt`` itself. For
arm-arm pairs both witness points move: ``n^T (J_a - J_b) qdot >= -xi (d - d_s)/(d_i - d_s)``.

Geometry (:mod:`kssf_qp.robot.capsules`, :mod:`kssf_qp.robot._distance_kernels`): the
robot side is the capsule cover of its moving collision geometry, so ``d`` is a lower
bound of the collision model's distance (a satisfied row keeps the real links at least as
far). A source is the oriented box of its field's vertices in its body frame (the
axis-aligned bounding box in frame l: the box itself for a box source, a conservative box
around a mesh obstacle). Arm-arm pairs are :attr:`CapsuleSet.pairs` (different arms, minus
the pairs the ground-truth checker excludes).

Which sources: ``sources`` names the kinds that count, "obstacle", "human" and "self"
("self": the arm-arm capsule pairs). SourceStates of kind "self" (the link field sources
of the kinetostatic field) are never used here: the capsules of the other arm stand for
them. A state with ``valid`` False is skipped (the fail-safe decides what a stale source
means). Slack: a row gets ``slack_weight`` only when ``qdot = 0`` already violates it
(``h < 0``: the source approaches faster than the margin allows, or the pair is inside
``d_s``); every other row is hard, which keeps the QP small and always feasible
(``qdot = 0`` satisfies the hard rows).

Margins: the tracked human arrives late (latency ``tau``) and the tick holds a command for
one period ``T``; a source moving at speed ``v`` covers ``v (tau + T)`` meanwhile, so
``d_s`` should be at least the wanted clearance plus that distance (0.05 m of latency
at 1 m/s is 5 cm), and ``d_i`` far enough above ``d_s`` that the rows engage before the
robot must move at ``xi``.

Cost: one numba call per tick for the pairs and rows (``KSSF_QP_NO_NUMBA=1``: the numpy
reference ``_distance_rows.damper_rows_np``, tested equal); the Python part copies each
source's pose and twist into one packed array (three small assignments per source).
:meth:`DistanceLimit.compute_qp_inequalities` leaves the tick's diagnostics in
``n_pairs``, ``min_distance`` (+inf when no pair is within ``d_i``) and ``last_pairs``
(the pair behind each row: indices, d, witness points, normal).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from kssf_qp._jit import kernels
from kssf_qp.controllers.limits._distance_rows import damper_rows_np
from kssf_qp.controllers.limits.constraint import Constraint, ConstraintTick
from kssf_qp.controllers.limits.source_pack import SourcePack, box_of_vertices
from kssf_qp.errors import ConfigError
from kssf_qp.robot._distance_kernels import PairResult

_dr = kernels("kssf_qp.controllers.limits._distance_rows")

__all__ = ["KINDS", "DistanceLimit", "box_of_vertices"]

#: source kinds a DistanceLimit can use
KINDS = ("obstacle", "human", "self")


def _number(value, key: str, *, minimum: float | None = None, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigError(key, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(key, f"must be finite, got {v!r}")
    if minimum is not None and (v <= minimum if strict else v < minimum):
        raise ConfigError(key, f"must be {'>' if strict else '>='} {minimum:g}, got {v:g}")
    return v


class DistanceLimit:
    """Velocity-damper rows between ``robot.capsules`` and the tick's sources (module
    docstring). ``d_s`` >= 0 [m] safety distance, ``d_i`` > ``d_s`` [m] influence distance,
    ``xi`` > 0 [m/s] the approach rate allowed at ``d_i``, ``sources`` a subset of
    :data:`KINDS`, ``slack_weight`` >= 0 (the weight of rows that ``qdot = 0`` violates),
    ``lookahead_s`` >= 0 [s]: a tracked (human) source is seen late, so its rows use the
    distance ``d - lookahead_s max(n^T v_s, 0)`` it reaches by approaching that long at
    its tracked velocity (a receding source is not credited; obstacles get none).
    ``path`` prefixes the key paths of configuration errors."""

    name = "distance"

    def __init__(self, robot, d_s: float, d_i: float, xi: float,
                 sources: Iterable[str] = KINDS, slack_weight: float = 1e4, *,
                 lookahead_s: float = 0.0, path: str = "distance"):  # fmt: skip
        key = (lambda k: f"{path}.{k}") if path else (lambda k: k)
        self.d_s = _number(d_s, key("d_s"), minimum=0.0)
        self.d_i = _number(d_i, key("d_i"), minimum=0.0, strict=True)
        if self.d_i <= self.d_s:
            raise ConfigError(key("d_i"), f"must be > d_s = {self.d_s:g}, got {self.d_i:g}")
        self.xi = _number(xi, key("xi"), minimum=0.0, strict=True)
        self.slack_weight = _number(slack_weight, key("slack_weight"), minimum=0.0)
        self.lookahead_s = _number(lookahead_s, key("lookahead_s"), minimum=0.0)
        if isinstance(sources, str):
            raise ConfigError(key("sources"), f"must be a list of kinds, got {sources!r}")
        kinds = tuple(sources)
        for i, k in enumerate(kinds):
            if k not in KINDS:
                raise ConfigError(f"{key('sources')}[{i}]",
                                  f"unknown kind {k!r}; allowed: {', '.join(KINDS)}")  # fmt: skip
        self.sources = kinds
        self.box_kinds = frozenset(k for k in kinds if k != "self")
        self.robot = robot
        caps = robot.capsules
        self.capsules = caps
        self._radius = np.ascontiguousarray(caps.radius, dtype=float)
        pairs = caps.pairs if "self" in kinds else np.zeros((0, 2), dtype=np.int64)
        self._pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
        self._pack = SourcePack(self.box_kinds, self.lookahead_s)
        #: the box sources packed by the last :meth:`compute_qp_inequalities` (a view that
        #: the next call overwrites; ``box_kinds`` says which kinds it holds)
        self.last_packed = self._pack.pack([])
        self._oi = np.empty((0, 3), dtype=np.int64)  # pair records (scratch, grown as needed)
        self._of = np.empty((0, 10))
        self.n_pairs = 0
        self.min_distance = math.inf
        self._m = 0
        #: the compiled rows (``_distance_rows.damper_rows``), else the numpy reference
        self.use_numba = _dr is not None

    def pack_sources(self, sources, stacked: tuple | None = None) -> np.ndarray:
        """The tick's box sources packed for the rows (:meth:`SourcePack.pack`)."""
        return self._pack.pack(sources, stacked)

    def compute_qp_inequalities(self, tick: ConstraintTick) -> Constraint:
        """One row per pair within ``d_i`` at the tick's state (module docstring)."""
        kin = tick.kin
        S = self.last_packed = self.pack_sources(tick.sources, tick.stacked)
        size = len(self._radius) * len(S) + len(self._pairs)
        if size == 0:
            self.n_pairs, self.min_distance, self._m = 0, math.inf, 0
            return Constraint.empty(len(tick.q))
        J = kin.capsule_jacobians
        n = J.shape[2]
        if len(self._oi) < size:
            self._oi = np.empty((size, 3), dtype=np.int64)
            self._of = np.empty((size, 10))
        oi, of = self._oi, self._of
        G = np.empty((size, n))
        h = np.empty(size)
        w = np.empty(size)
        if self.use_numba:
            m, d_min = _dr.damper_rows(kin.capsule_endpoints, self._radius, kin.capsule_origins,
                                       J, S, self._pairs, self.d_i, self.d_s, self.xi,
                                       self.slack_weight, oi, of, G, h, w)  # fmt: skip
        else:
            m, d_min = self._rows_numpy(kin, S, oi, of, G, h, w)
        self.n_pairs, self.min_distance = int(m), float(d_min)
        self._m = int(m)
        return Constraint(G[:m], h[:m], w[:m])

    def _rows_numpy(self, kin, S, oi, of, G, h, w) -> tuple[int, float]:
        """:func:`~kssf_qp.controllers.limits._distance_rows.damper_rows_np` (the numpy
        reference, ``KSSF_QP_NO_NUMBA=1``) written into the compiled kernel's outputs."""
        Gn, hn, wn, pr = damper_rows_np(kin.capsule_endpoints, self._radius,
                                        kin.capsule_origins, kin.capsule_jacobians, S,
                                        self._pairs, self.d_i, self.d_s, self.xi,
                                        self.slack_weight)  # fmt: skip
        m = len(hn)
        G[:m], h[:m], w[:m] = Gn, hn, wn
        oi[:m, 0], oi[:m, 1], oi[:m, 2] = pr.capsule, pr.other, pr.kind
        of[:m, 0], of[:m, 1:4], of[:m, 4:7], of[:m, 7:10] = pr.d, pr.w_robot, pr.w_other, pr.n
        return m, float(pr.d.min()) if m else math.inf

    @property
    def last_pairs(self) -> PairResult:
        """The pairs of the last :meth:`compute_qp_inequalities`, row k of the constraint
        = pair k (views of scratch arrays that the next call overwrites)."""
        m, oi, of = self._m, self._oi, self._of
        return PairResult(oi[:m, 0], oi[:m, 1], oi[:m, 2], of[:m, 0], of[:m, 1:4],
                          of[:m, 4:7], of[:m, 7:10])  # fmt: skip
