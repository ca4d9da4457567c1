"""Kinematics computed once per tick: one Pinocchio pass, then cheap vectorised reads.

For a state ``(q, qdot)`` :meth:`KinematicsPlan.compute` calls
``pin.computeJointJacobians`` once (forward kinematics + the world-frame joint Jacobian
``J = [Jv; Jw]`` (6,n), whose column k is the spatial twist of joint k's unit motion
expressed in the world frame at the world origin). Everything else follows in numpy:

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
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kssf_qp.errors import KssfError, StateError

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
#: ``(p @ _E9).reshape(-1, 3, 3)`` is E(p), with ``E(p)_ij = eps_ijk p_k``, so E(p) w = w x p.
_E9 = _EPS.transpose(2, 0, 1).reshape(3, 9).copy()


def _cross_matrices(p: np.ndarray) -> np.ndarray:
    """E(p) (N,3,3) for points p (N,3): ``E(p) @ w = w x p``."""
    return (p @ _E9).reshape(-1, 3, 3)


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class KinematicsPlan:
    """Index tables of one robot, built once; :meth:`compute` evaluates a state."""

    def __init__(self, robot):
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
        self.cp_u = np.array([pos[j] for j in cp_joint], dtype=np.int64)
        self.cp_off = np.array(cp_off, dtype=float).reshape(-1, 3)
        self.ls_u = np.array([pos[j] for j in ls_joint], dtype=np.int64)
        self.ls_M = np.array(ls_M, dtype=float).reshape(-1, 4, 4)
        #: link frames that coincide with their joint frames (the URDF norm) skip a product
        self.ls_identity = bool(np.allclose(self.ls_M, np.eye(4), rtol=0.0, atol=0.0))
        self.ee_u = np.array([pos[j] for j in ee_joint], dtype=np.int64)
        self.ee_M = np.array(ee_M, dtype=float).reshape(-1, 4, 4)
        self.cp_mask = mask[self.cp_u]  # (P, n)
        self.ls_mask = mask[self.ls_u]  # (L, n)
        self.ee_mask = mask[self.ee_u]  # (A, n)
        self.P, self.L = len(cp_joint), len(ls_joint)

    def compute(self, q, qdot=None) -> Kinematics:
        """Kinematics of state ``q`` (n,) [rad], ``qdot`` (n,) [rad/s] (None: zero)."""
        n = self.n
        q = np.asarray(q, dtype=float)
        if q.shape != (n,):
            raise StateError(f"q must have shape ({n},), got {q.shape}")
        if qdot is None:
            qdot = np.zeros(n)
        else:
            qdot = np.asarray(qdot, dtype=float)
            if qdot.shape != (n,):
                raise StateError(f"qdot must have shape ({n},), got {qdot.shape}")
        if not (np.isfinite(q).all() and np.isfinite(qdot).all()):
            raise StateError(
                f"non-finite state: q has {np.count_nonzero(~np.isfinite(q))} and qdot has "
                f"{np.count_nonzero(~np.isfinite(qdot))} non-finite entries; need finite values"
            )
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        oMi = data.oMi
        T_u = np.array([oMi[j].homogeneous for j in self.joints])  # (U,4,4) T_wj
        J = data.J.copy()  # (6,n) world frame at the world origin
        return Kinematics(self, q.copy(), qdot.copy(), T_u, J)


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
    """

    __slots__ = (
        "_J",
        "_Jq",
        "_T_u",
        "_ee_cache",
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

    def __init__(self, plan: KinematicsPlan, q, qdot, T_u, J):
        self._plan = plan
        self.q = _ro(q)
        self.qdot = _ro(qdot)
        self._T_u = T_u
        self._J = J
        self._ee_cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        Jv, Jw = J[:3], J[3:]

        # control points: p = R_j c_j + t_j
        Tc = T_u[plan.cp_u]
        p = (Tc[:, :3, :3] @ plan.cp_off[:, :, None])[:, :, 0] + Tc[:, :3, 3]
        E = _cross_matrices(p)
        Jp = (Jv + E @ Jw) * plan.cp_mask[:, None, :]
        self.cp_positions = _ro(p)
        self.cp_jacobians = _ro(Jp)
        self.cp_velocities = _ro(Jp @ qdot)

        # link sources: pose and twist of the link frame
        Jq = J * qdot  # (6,n): columns scaled by qdot
        self._Jq = Jq
        Tl = T_u[plan.ls_u] if plan.ls_identity else T_u[plan.ls_u] @ plan.ls_M
        V = plan.ls_mask @ Jq.T  # (L,6) spatial twists [v0; w] at the world origin
        o = Tl[:, :3, 3]
        w = V[:, 3:]
        El = _cross_matrices(o)
        self.link_poses = _ro(Tl)
        self.link_v_o = _ro(V[:, :3] + (El @ w[:, :, None])[:, :, 0])
        self.link_omega = _ro(np.ascontiguousarray(w))

    def _arm_index(self, arm: str) -> int:
        names = self._plan.arm_names
        if arm in names:
            return names.index(arm)
        name = getattr(arm, "name", None)
        if name in names:
            return names.index(name)
        raise KssfError(f"unknown arm {arm!r}; arms: {', '.join(names)}")

    def _ee(self, arm) -> tuple[np.ndarray, np.ndarray]:
        key = arm if isinstance(arm, str) else getattr(arm, "name", arm)
        hit = self._ee_cache.get(key)
        if hit is not None:
            return hit
        plan = self._plan
        i = self._arm_index(arm)
        T = self._T_u[plan.ee_u[i]] @ plan.ee_M[i]
        p = T[:3, 3]
        J = self._J * plan.ee_mask[i]
        Jv, Jw = J[:3], J[3:]
        E = _cross_matrices(p[None, :])[0]
        J6 = np.vstack((Jv + E @ Jw, Jw))
        out = (_ro(T), _ro(J6))
        self._ee_cache[key] = out
        return out

    def ee_pose(self, arm) -> np.ndarray:
        """World pose ``T_we`` (4,4) of the arm's end-effector frame."""
        return self._ee(arm)[0]

    def ee_jacobian(self, arm) -> np.ndarray:
        """(6,n) Jacobian ``[v; omega]`` of the EE frame, LOCAL_WORLD_ALIGNED (world axes, at
        the EE origin); zero in the columns of joints that do not move it."""
        return self._ee(arm)[1]

    def ee_velocity(self, arm) -> np.ndarray:
        """(6,) twist ``[v; omega]`` [m/s, rad/s] of the EE frame (world axes)."""
        return self.ee_jacobian(arm) @ self.qdot
