"""Kinematics computed once per tick: one Pinocchio pass, then cheap vectorised reads.

For a state ``(q, qdot)`` :meth:`KinematicsPlan.compute` calls
``pin.computeJointJacobians`` once (forward kinematics + the world-frame joint Jacobian
``J = [Jv; Jw]`` (6,n), whose column k is the spatial twist of joint k's unit motion
expressed in the world frame at the world origin). Everything else follows:

* a point p (world) rigid with joint j has the linear Jacobian, column k,

      J_p[:, k] = s_jk (Jv[:, k] + Jw[:, k] x p)                     (s_jk = 1 if joint k
                                                                      supports joint j)

  i.e. ``J_p = S_j (Jv + E(p) Jw)`` with ``E(p) w = w x p``; this is the
  LOCAL_WORLD_ALIGNED Jacobian of a frame at p. Its velocity is ``J_p qdot``.
* the spatial twist of joint j, ``[v0; w] = S_j J qdot``, gives the velocity of any point p
  on the link, ``v = v0 + w x p``, and the angular velocity ``omega = w`` (eqs. 3-4 need the
  link source's ``v_o`` = velocity of its frame origin and ``omega``, world frame).

Control points are stored relative to their parent joint frame (Pinocchio's
``model.inertias[j].lever`` convention), link-source and end-effector frames as placements
relative to their parent joint. The arrays handed out are read-only. Units: m, rad, s.

Speed (per tick, the controller's hot path): the joint placements are read in bulk through
one (njoints, 12) view of ``data.oMi``'s storage (rotation column-major, then translation;
checked against the per-joint reads when the plan is built, else the plan reads joint by
joint), and the products above run in one numba kernel (``KSSF_QP_NO_NUMBA=1`` or a missing
numba: the same formulas in numpy, :func:`_derive_numpy`).
"""

from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from kssf_qp.errors import KssfError, StateError

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
#: ``(p @ _E9).reshape(-1, 3, 3)`` is E(p), with ``E(p)_ij = eps_ijk p_k``, so E(p) w = w x p.
_E9 = _EPS.transpose(2, 0, 1).reshape(3, 9).copy()

try:
    if os.environ.get("KSSF_QP_NO_NUMBA") == "1":
        raise ImportError("numba disabled by KSSF_QP_NO_NUMBA=1")
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None


def _cross_matrices(p: np.ndarray) -> np.ndarray:
    """E(p) (N,3,3) for points p (N,3): ``E(p) @ w = w x p``."""
    return (p @ _E9).reshape(-1, 3, 3)


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class _Derived(NamedTuple):
    """Everything one state gives, world frame (shapes: U joints used, P control points, L
    link sources, A arms, n joints)."""

    T_u: np.ndarray  # (U,4,4) T_wj of the joints used
    cp_p: np.ndarray  # (P,3) [m]
    cp_J: np.ndarray  # (P,3,n) [m/rad]
    cp_v: np.ndarray  # (P,3) [m/s]
    ls_T: np.ndarray  # (L,4,4)
    ls_v: np.ndarray  # (L,3) [m/s] origin velocity
    ls_w: np.ndarray  # (L,3) [rad/s]
    ee_T: np.ndarray  # (A,4,4)
    ee_J: np.ndarray  # (A,6,n) LOCAL_WORLD_ALIGNED [v; omega]


def _joint_poses(R9t: np.ndarray) -> np.ndarray:
    """(U,4,4) homogeneous poses from rows ``[R column-major (9), t (3)]`` (U,12)."""
    U = len(R9t)
    T = np.zeros((U, 4, 4))
    T[:, :3, :3] = R9t[:, :9].reshape(U, 3, 3).transpose(0, 2, 1)
    T[:, :3, 3] = R9t[:, 9:]
    T[:, 3, 3] = 1.0
    return T


def _derive_numpy(plan: KinematicsPlan, T_u: np.ndarray, J: np.ndarray, qdot) -> _Derived:
    """The module docstring's formulas in numpy (the reference of the numba kernel)."""
    Jv, Jw = J[:3], J[3:]
    Tc = T_u[plan.cp_u]
    p = (Tc[:, :3, :3] @ plan.cp_off[:, :, None])[:, :, 0] + Tc[:, :3, 3]
    Jp = (Jv + _cross_matrices(p) @ Jw) * plan.cp_mask[:, None, :]
    Tl = T_u[plan.ls_u] if plan.ls_identity else T_u[plan.ls_u] @ plan.ls_M
    V = plan.ls_mask @ (J * qdot).T  # (L,6) spatial twists [v0; w] at the world origin
    w = np.ascontiguousarray(V[:, 3:])
    v_o = V[:, :3] + (_cross_matrices(Tl[:, :3, 3]) @ w[:, :, None])[:, :, 0]
    Te = T_u[plan.ee_u] @ plan.ee_M
    Je = J[None] * plan.ee_mask[:, None, :]  # (A,6,n)
    Je[:, :3] += _cross_matrices(Te[:, :3, 3]) @ Je[:, 3:]
    return _Derived(T_u, p, Jp, Jp @ qdot, Tl, v_o, w, Te, Je)


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _finite2(a, b):  # pragma: no cover - compiled
        for x in a:
            if not np.isfinite(x):
                return False
        for x in b:
            if not np.isfinite(x):
                return False
        return True

    @numba.njit(cache=True, nogil=True)
    def _point_jacobian(J, p, mask, out):  # pragma: no cover - compiled
        """out (3,n) = mask * (Jv + Jw x p), column by column."""
        for k in range(J.shape[1]):
            m = mask[k]
            wx, wy, wz = J[3, k], J[4, k], J[5, k]
            out[0, k] = m * (J[0, k] + (wy * p[2] - wz * p[1]))
            out[1, k] = m * (J[1, k] + (wz * p[0] - wx * p[2]))
            out[2, k] = m * (J[2, k] + (wx * p[1] - wy * p[0]))

    @numba.njit(cache=True, nogil=True)
    def _mul44(A, B, out):  # pragma: no cover - compiled
        """out = A @ B for homogeneous (4,4) (last row of B (0, 0, 0, 1))."""
        for i in range(3):
            for k in range(4):
                out[i, k] = A[i, 0] * B[0, k] + A[i, 1] * B[1, k] + A[i, 2] * B[2, k]
            out[i, 3] += A[i, 3]
        out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0

    @numba.njit(cache=True, nogil=True)
    def _derive_kernel(
        raw, joints, J, qdot, cp_u, cp_off, cp_mask, ls_u, ls_M, ls_mask, ee_u, ee_M, ee_mask
    ):  # pragma: no cover - compiled
        n = J.shape[1]
        U, P, L, A = joints.shape[0], cp_u.shape[0], ls_u.shape[0], ee_u.shape[0]
        T_u = np.zeros((U, 4, 4))
        for u in range(U):
            r = raw[joints[u]]
            for i in range(3):
                for k in range(3):
                    T_u[u, i, k] = r[3 * k + i]
                T_u[u, i, 3] = r[9 + i]
            T_u[u, 3, 3] = 1.0
        cp_p = np.empty((P, 3))
        cp_J = np.empty((P, 3, n))
        cp_v = np.zeros((P, 3))
        for c in range(P):
            T = T_u[cp_u[c]]
            for i in range(3):
                cp_p[c, i] = (
                    T[i, 0] * cp_off[c, 0] + T[i, 1] * cp_off[c, 1] + T[i, 2] * cp_off[c, 2]
                ) + T[i, 3]
            _point_jacobian(J, cp_p[c], cp_mask[c], cp_J[c])
            for i in range(3):
                s = 0.0
                for k in range(n):
                    s += cp_J[c, i, k] * qdot[k]
                cp_v[c, i] = s
        ls_T = np.empty((L, 4, 4))
        ls_v = np.empty((L, 3))
        ls_w = np.empty((L, 3))
        V = np.empty(6)
        for li in range(L):
            _mul44(T_u[ls_u[li]], ls_M[li], ls_T[li])
            for r6 in range(6):
                s = 0.0
                for k in range(n):
                    s += ls_mask[li, k] * (J[r6, k] * qdot[k])
                V[r6] = s
            o = ls_T[li, :3, 3]
            ls_w[li, 0], ls_w[li, 1], ls_w[li, 2] = V[3], V[4], V[5]
            ls_v[li, 0] = V[0] + (V[4] * o[2] - V[5] * o[1])
            ls_v[li, 1] = V[1] + (V[5] * o[0] - V[3] * o[2])
            ls_v[li, 2] = V[2] + (V[3] * o[1] - V[4] * o[0])
        ee_T = np.empty((A, 4, 4))
        ee_J = np.empty((A, 6, n))
        for a in range(A):
            _mul44(T_u[ee_u[a]], ee_M[a], ee_T[a])
            _point_jacobian(J, ee_T[a, :3, 3], ee_mask[a], ee_J[a, :3])
            for r3 in range(3):
                for k in range(n):
                    ee_J[a, 3 + r3, k] = ee_mask[a, k] * J[3 + r3, k]
        return T_u, cp_p, cp_J, cp_v, ls_T, ls_v, ls_w, ee_T, ee_J

else:  # pragma: no cover - numba is a dependency
    _derive_kernel = None


def _se3_block(vec, count: int) -> np.ndarray | None:
    """A read-only (count, 12) view ``[R column-major, t]`` over the storage of the
    pinocchio SE3 vector ``vec`` (e.g. ``data.oMi``), or None when its layout is not the
    contiguous one this relies on (the caller then reads element by element)."""
    items = vec.tolist()
    if count < 1 or len(items) != count:
        return None

    def addr(a: np.ndarray) -> int:
        return int(a.__array_interface__["data"][0])

    R0 = items[0].rotation
    if R0.dtype != np.float64 or R0.strides != (8, 24):
        return None
    base = addr(R0)
    for i, it in enumerate(items):
        R, t = it.rotation, it.translation
        if addr(R) != base + 96 * i or addr(t) != base + 96 * i + 72 or R.strides != (8, 24):
            return None
    view = np.lib.stride_tricks.as_strided(R0, shape=(count, 12), strides=(96, 8))
    view.setflags(write=False)
    return view


class KinematicsPlan:
    """Index tables of one robot, built once; :meth:`compute` evaluates a state.

    ``use_numba`` False forces the numpy formulas (:func:`_derive_numpy`); ``bulk_read``
    False reads ``data.oMi`` joint by joint (both for tests and fallbacks).
    """

    def __init__(self, robot, *, use_numba: bool = True, bulk_read: bool = True):
        model = robot.pin_model
        self.robot = robot
        self.model = model
        self.data = model.createData()
        self.n = robot.n

        cp_joint, cp_off = [], []
        for cp in robot.control_points:
            f = model.frames[model.getFrameId(cp.frame_name)]
            cp_joint.append(f.parentJoint)
            cp_off.append(np.array(f.placement.act(cp.offset_l), dtype=float))
        ls_joint, ls_M = [], []
        for s in robot.link_sources:
            f = model.frames[model.getFrameId(s.frame_name)]
            ls_joint.append(f.parentJoint)
            ls_M.append(f.placement.homogeneous)
        self.arm_names = [a.name for a in robot.arms]
        ee_joint, ee_M = [], []
        for a in robot.arms:
            f = model.frames[model.getFrameId(a.ee_frame)]
            ee_joint.append(f.parentJoint)
            ee_M.append(f.placement.homogeneous)

        uniq = sorted(set(cp_joint) | set(ls_joint) | set(ee_joint))
        self.joints = uniq
        pos = {j: i for i, j in enumerate(uniq)}
        mask = np.zeros((len(uniq), self.n))
        for i, j in enumerate(uniq):
            for k in model.supports[j]:
                if k > 0:
                    mask[i, model.joints[k].idx_v] = 1.0
        self.cp_u = _ro(np.array([pos[j] for j in cp_joint], dtype=np.int64))
        self.cp_off = _ro(np.array(cp_off, dtype=float).reshape(-1, 3))
        self.ls_u = _ro(np.array([pos[j] for j in ls_joint], dtype=np.int64))
        self.ls_M = _ro(np.array(ls_M, dtype=float).reshape(-1, 4, 4))
        #: link frames that coincide with their joint frames (the URDF norm) skip a product
        self.ls_identity = bool(np.allclose(self.ls_M, np.eye(4), rtol=0.0, atol=0.0))
        self.ee_u = _ro(np.array([pos[j] for j in ee_joint], dtype=np.int64))
        self.ee_M = _ro(np.array(ee_M, dtype=float).reshape(-1, 4, 4))
        self.cp_mask = _ro(mask[self.cp_u])  # (P, n)
        self.ls_mask = _ro(mask[self.ls_u])  # (L, n)
        self.ee_mask = _ro(mask[self.ee_u])  # (A, n)
        self.P, self.L = len(cp_joint), len(ls_joint)
        self._joints_arr = _ro(np.array(uniq, dtype=np.int64))
        self._zero = _ro(np.zeros(self.n))

        # bulk views of Pinocchio's outputs (the buffers live as long as self.data)
        self._oMi_items = self.data.oMi.tolist()  # live references into data.oMi
        self._oMi = _se3_block(self.data.oMi, model.njoints) if bulk_read else None
        if self._oMi is not None:  # check the view against the per-joint reads once
            pin.forwardKinematics(model, self.data, pin.randomConfiguration(model))
            ref = np.array([self._oMi_items[j].homogeneous for j in uniq])
            if not np.array_equal(_joint_poses(self._oMi[self._joints_arr]), ref):
                self._oMi = None  # pragma: no cover - layout differs: read joint by joint
        self._kernel = _derive_kernel if use_numba else None

    def compute(self, q, qdot=None) -> Kinematics:
        """Kinematics of state ``q`` (n,) [rad], ``qdot`` (n,) [rad/s] (None: zero)."""
        n = self.n
        q = np.asarray(q, dtype=float)
        if q.shape != (n,):
            raise StateError(f"q must have shape ({n},), got {q.shape}")
        if qdot is None:
            qdot = self._zero
        else:
            qdot = np.asarray(qdot, dtype=float)
            if qdot.shape != (n,):
                raise StateError(f"qdot must have shape ({n},), got {qdot.shape}")
        kern = self._kernel
        if not (_finite2(q, qdot) if kern is not None else _finite_np(q, qdot)):
            raise StateError(
                f"non-finite state: q has {np.count_nonzero(~np.isfinite(q))} and qdot has "
                f"{np.count_nonzero(~np.isfinite(qdot))} non-finite entries; need finite values"
            )
        q = q.copy()
        qdot = qdot.copy()
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        J = data.J  # (6,n) world frame at the world origin (a view: used before the next call)
        if self._oMi is not None:
            raw = self._oMi
        else:
            raw = np.zeros((model.njoints, 12))
            for j in self.joints:
                M = self._oMi_items[j]
                raw[j, :9] = M.rotation.T.reshape(9)
                raw[j, 9:] = M.translation
        if kern is not None:
            d = _Derived(
                *kern(
                    raw, self._joints_arr, J, qdot, self.cp_u, self.cp_off, self.cp_mask,
                    self.ls_u, self.ls_M, self.ls_mask, self.ee_u, self.ee_M, self.ee_mask,
                )
            )  # fmt: skip
        else:
            d = _derive_numpy(self, _joint_poses(raw[self._joints_arr]), np.array(J), qdot)
        return Kinematics(self, q, qdot, d)


def _finite_np(q: np.ndarray, qdot: np.ndarray) -> bool:
    return bool(np.isfinite(q).all() and np.isfinite(qdot).all())


class Kinematics:
    """Everything the controller needs about one state, from one Pinocchio pass.

    Attributes (read-only arrays, world frame, SI units):
    ``q`` (n,), ``qdot`` (n,);
    ``cp_positions`` (P,3) [m]; ``cp_jacobians`` (P,3,n) [m/rad] (linear, d cp / d q);
    ``cp_velocities`` (P,3) [m/s];
    ``link_poses`` (L,4,4) ``T_wl`` of each link source's frame; ``link_v_o`` (L,3) [m/s]
    velocity of that frame's origin; ``link_omega`` (L,3) [rad/s].
    Methods: ``ee_pose(arm)`` (4,4) ``T_we``; ``ee_jacobian(arm)`` (6,n) LOCAL_WORLD_ALIGNED
    ``[v; omega]`` of the EE frame; ``ee_velocity(arm)`` (6,).
    Built by :meth:`KinematicsPlan.compute` from a :class:`_Derived` (its own arrays).
    """

    __slots__ = (
        "_T_u",
        "_ee_J",
        "_ee_T",
        "_plan",
        "cp_jacobians",
        "cp_positions",
        "cp_velocities",
        "link_omega",
        "link_poses",
        "link_v_o",
        "q",
        "qdot",
    )

    def __init__(self, plan: KinematicsPlan, q: np.ndarray, qdot: np.ndarray, d: _Derived):
        self._plan = plan
        self.q = _ro(q)
        self.qdot = _ro(qdot)
        self._T_u = _ro(d.T_u)
        self.cp_positions = _ro(d.cp_p)
        self.cp_jacobians = _ro(d.cp_J)
        self.cp_velocities = _ro(d.cp_v)
        self.link_poses = _ro(d.ls_T)
        self.link_v_o = _ro(d.ls_v)
        self.link_omega = _ro(d.ls_w)
        self._ee_T = _ro(d.ee_T)
        self._ee_J = _ro(d.ee_J)

    def _arm_index(self, arm) -> int:
        names = self._plan.arm_names
        if arm in names:
            return names.index(arm)
        name = getattr(arm, "name", None)
        if name in names:
            return names.index(name)
        raise KssfError(f"unknown arm {arm!r}; arms: {', '.join(names)}")

    def ee_pose(self, arm) -> np.ndarray:
        """World pose ``T_we`` (4,4) of the arm's end-effector frame."""
        return self._ee_T[self._arm_index(arm)]

    def ee_jacobian(self, arm) -> np.ndarray:
        """(6,n) Jacobian ``[v; omega]`` of the EE frame, LOCAL_WORLD_ALIGNED (world axes, at
        the EE origin); zero in the columns of joints that do not move it."""
        return self._ee_J[self._arm_index(arm)]

    def ee_velocity(self, arm) -> np.ndarray:
        """(6,) twist ``[v; omega]`` [m/s, rad/s] of the EE frame (world axes)."""
        return self.ee_jacobian(arm) @ self.qdot
