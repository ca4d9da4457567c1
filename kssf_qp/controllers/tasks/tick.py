"""The one per-tick record the cascade's tasks read: :class:`Tick`, stacked arrays that
the readable ``Task.rows`` and the compiled row fillers (``_cascade_kernels.fill_rows``)
read alike, built in one place (:class:`TickBuffers`).

The kinematics it is built from is anything with the stacked arrays of
:class:`TickKinematics` (``robot.Kinematics``, or a test double): the end-effector
poses and Jacobians of the arms in the robot's arm order and the control points'
translational Jacobians.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np


class TickKinematics(Protocol):
    """What a :class:`Tick` reads from the kinematics (A arms in the robot's order, P
    control points, n joints; world frame, LOCAL_WORLD_ALIGNED Jacobians ``[v; omega]``)."""

    ee_poses: np.ndarray  # (A, 4, 4) T_we per arm
    ee_jacobians: np.ndarray  # (A, 6, n)
    cp_jacobians: np.ndarray  # (P, 3, n) translational Jacobians of the control points


class Tick(NamedTuple):
    """One tick as the tasks see it (A arms in ``arms`` order, P control points).

    ``kin``: the kinematics (tasks reading more than the arrays below use it; None in a
    tick without kinematics); ``arms``: arm names; ``q`` (n,) [rad]; ``ee_T`` (A, 4, 4),
    ``ee_J`` (A, 6, n) actual end-effector poses and Jacobians; ``ref_T`` (A, 4, 4),
    ``ref_tw`` (A, 6) their references [m, m/s, rad/s]; ``m`` (A,) relaxation scalars;
    ``cp_J`` (P, 3, n); ``dp0`` (P, 3) summed evasive displacements per control point
    (world); ``qdot0`` (n,) joint-space evasive velocity ``sum_S k_v J_{S,v}^T dp0``
    [rad/s] (a relaxed EE task blends toward ``J qdot0``, see ``hqp.py``).
    """

    kin: Any
    arms: tuple[str, ...]
    q: np.ndarray
    ee_T: np.ndarray
    ee_J: np.ndarray
    ref_T: np.ndarray
    ref_tw: np.ndarray
    m: np.ndarray
    cp_J: np.ndarray
    dp0: np.ndarray
    qdot0: np.ndarray

    def arm_index(self, arm: str) -> int:
        """The row of ``arm`` in the per-arm arrays."""
        return self.arms.index(arm)


class TickBuffers:
    """The reusable arrays of the ticks of one controller: :meth:`build` fills them for a
    tick and returns the :class:`Tick` (valid until the next call). ``arms``: names in the
    kinematics' order; ``n`` joints; ``cp_jacobians``: whether the tick carries the
    control points' Jacobians (else an empty (0, 3, n) array: no task reads them)."""

    def __init__(self, arms: Sequence[str], n: int, cp_jacobians: bool = True):
        A = len(arms)
        self.arms = tuple(arms)
        self.n = int(n)
        self.cp_jacobians = cp_jacobians
        self.ref_T, self.ref_tw, self.m = np.zeros((A, 4, 4)), np.zeros((A, 6)), np.ones(A)
        self._no_cp = np.zeros((0, 3, n))
        self._no_dp0 = np.zeros((0, 3))
        self._no_qdot0 = np.zeros(n)

    def build(self, kin: TickKinematics | None, q: np.ndarray,
              ref_pose: Mapping[str, np.ndarray] | None = None,
              ref_twist: Mapping[str, np.ndarray] | None = None,
              m: Mapping[str, float] | None = None, dp0: np.ndarray | None = None,
              qdot0: np.ndarray | None = None) -> Tick:
        """The tick of ``kin`` at ``q`` with the references (arm -> (4, 4) pose, (6,)
        twist; an arm without one gets zeros), relaxation (arm -> m, default 1) and the
        evasion's ``dp0``, ``qdot0`` (None: zeros)."""
        n = self.n
        for i, a in enumerate(self.arms):
            if ref_pose is not None and a in ref_pose:
                self.ref_T[i] = ref_pose[a]
                self.ref_tw[i] = ref_twist[a]
            self.m[i] = 1.0 if m is None else m.get(a, 1.0)
        if kin is None:
            A = len(self.arms)
            ee_T, ee_J, cp_J = np.zeros((A, 4, 4)), np.zeros((A, 6, n)), self._no_cp
        else:
            ee_T, ee_J = kin.ee_poses, kin.ee_jacobians
            cp_J = kin.cp_jacobians if self.cp_jacobians else self._no_cp
        if dp0 is None:
            dp0 = self._no_dp0 if cp_J.shape[0] == 0 else np.zeros((cp_J.shape[0], 3))
        return Tick(kin, self.arms, q, ee_T, ee_J, self.ref_T, self.ref_tw, self.m, cp_J,
                    dp0, self._no_qdot0 if qdot0 is None else qdot0)


def make_tick(kin: TickKinematics | None, arms: Sequence[str], q: np.ndarray,
              ref_pose: Mapping[str, np.ndarray] | None = None,
              ref_twist: Mapping[str, np.ndarray] | None = None,
              m: Mapping[str, float] | None = None, dp0: np.ndarray | None = None,
              qdot0: np.ndarray | None = None) -> Tick:
    """A :class:`Tick` on fresh arrays (see :meth:`TickBuffers.build`)."""
    q = np.asarray(q, dtype=float)
    return TickBuffers(arms, q.shape[0]).build(kin, q, ref_pose, ref_twist, m, dp0, qdot0)
