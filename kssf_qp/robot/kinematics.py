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

* the capsules of ``robot.capsules`` (:mod:`kssf_qp.robot.capsules`): their segment ends
  (stored in their joint frames) in the world, and the LOCAL_WORLD_ALIGNED Jacobian
  ``[S_j (Jv + E(o) Jw); S_j Jw]`` of their joint's origin o, from which the distance
  constraints build the Jacobian of any witness point.

Control points are stored relative to their parent joint frame (Pinocchio's
``model.inertias[j].lever`` convention), link-source and end-effector frames as placements
relative to their parent joint. The arrays handed out are read-only. Units: m, rad, s.

Speed (per tick, the controller's hot path): the joint placements are read in bulk through
one (njoints, 12) view of ``data.oMi``'s storage (rotation column-major, then translation;
checked against the per-joint reads when the plan is built, else the plan reads joint by
joint) and ``data.J`` through one view kept by the plan. One numba kernel checks that q and
qdot are finite and writes q, qdot and all the products above into one fresh float64 buffer
per state (``KSSF_QP_NO_NUMBA=1`` or a missing numba: the same formulas in numpy,
:func:`_derive_numpy`). The buffer is made read-only once and every array of
:class:`Kinematics` is a view of it (through a 0-d structured array,
:attr:`KinematicsPlan.layout`), so a state costs one allocation and no per-array flags.
The buffer's sections and the plan's two packed tables the kernel reads are declared once,
in :mod:`kssf_qp.robot._kinematics_layout`; the numpy path reads views of the same tables.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

import kssf_qp.robot._kinematics_layout as KL
from kssf_qp._jit import enabled, njit
from kssf_qp.errors import KssfError, StateError
from kssf_qp.robot.se3_block import se3_block

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
#: ``(p @ _E9).reshape(-1, 3, 3)`` is E(p), with ``E(p)_ij = eps_ijk p_k``, so E(p) w = w x p.
_E9 = _EPS.transpose(2, 0, 1).reshape(3, 9).copy()


def _cross_matrices(p: np.ndarray) -> np.ndarray:
    """E(p) (N,3,3) for points p (N,3): ``E(p) @ w = w x p``."""
    return (p @ _E9).reshape(-1, 3, 3)


class _Derived(NamedTuple):
    """Everything one state gives, world frame (shapes: U joints used, P control points, L
    link sources, A arms, n joints); the fields after T_u are named as the sections of
    ``_kinematics_layout.OUT`` they fill."""

    T_u: np.ndarray  # (U,4,4) T_wj of the joints used
    cp_p: np.ndarray  # (P,3) [m]
    cp_J: np.ndarray  # (P,3,n) [m/rad]
    cp_v: np.ndarray  # (P,3) [m/s]
    ls_T: np.ndarray  # (L,4,4)
    ls_v: np.ndarray  # (L,3) [m/s] origin velocity
    ls_w: np.ndarray  # (L,3) [rad/s]
    ee_T: np.ndarray  # (A,4,4)
    ee_J: np.ndarray  # (A,6,n) LOCAL_WORLD_ALIGNED [v; omega]
    cap_E: np.ndarray  # (C,2,3) capsule segment ends [m]
    cap_o: np.ndarray  # (C,3) origin of each capsule's joint frame [m]
    cap_J: np.ndarray  # (C,6,n) LOCAL_WORLD_ALIGNED [v; omega] of that origin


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
    Tc = T_u[plan.cap_u]  # capsules: ends R p + t, Jacobian of the joint origin t
    E = np.einsum("cij,ckj->cki", Tc[:, :3, :3], plan.cap_ends) + Tc[:, None, :3, 3]
    o = np.ascontiguousarray(Tc[:, :3, 3])
    Jc = J[None] * plan.cap_mask[:, None, :]
    Jc[:, :3] += _cross_matrices(o) @ Jc[:, 3:]
    return _Derived(T_u, p, Jp, Jp @ qdot, Tl, v_o, w, Te, Je, E, o, Jc)


if enabled():
    # The kernel indexes flat arrays with explicit offsets: with numba reshapes and
    # sub-array views of them it took about twice as long (Panda, control points only).

    @njit(inline="always")
    def _pose(raw, j, ftab, m, out, o):  # pragma: no cover - compiled
        """out[o:o+16] = T_wj @ M (4,4, C order): T_wj from the row ``raw[j]`` = [R
        column-major (9), t (3)], M = ftab[m:m+16] homogeneous (last row 0, 0, 0, 1)."""
        for i in range(3):
            a0, a1, a2 = raw[j, i], raw[j, 3 + i], raw[j, 6 + i]  # row i of R
            for k in range(4):
                out[o + 4 * i + k] = a0 * ftab[m + k] + a1 * ftab[m + 4 + k] + a2 * ftab[m + 8 + k]
            out[o + 4 * i + 3] += raw[j, 9 + i]
        out[o + 12], out[o + 13], out[o + 14], out[o + 15] = 0.0, 0.0, 0.0, 1.0

    @njit(inline="always")
    def _point_jacobian(J, p0, p1, p2, ftab, m, qdot, out, o, v):  # pragma: no cover
        """out[o:o+3n] = (3,n) mask * (Jv + Jw x p) for the point p (mask = ftab[m:m+n]);
        out[v:v+3] = that Jacobian times qdot, unless v < 0."""
        n = J.shape[1]
        v0 = v1 = v2 = 0.0
        for k in range(n):
            mk = ftab[m + k]
            if mk == 0.0:  # joint k does not move the point (most columns of a long robot)
                out[o + k] = out[o + n + k] = out[o + 2 * n + k] = 0.0
                continue
            wx, wy, wz = J[3, k], J[4, k], J[5, k]
            a0 = mk * (J[0, k] + (wy * p2 - wz * p1))
            a1 = mk * (J[1, k] + (wz * p0 - wx * p2))
            a2 = mk * (J[2, k] + (wx * p1 - wy * p0))
            out[o + k], out[o + n + k], out[o + 2 * n + k] = a0, a1, a2
            v0 += a0 * qdot[k]
            v1 += a1 * qdot[k]
            v2 += a2 * qdot[k]
        if v >= 0:
            out[v], out[v + 1], out[v + 2] = v0, v1, v2

    @njit
    def _derive_kernel(raw, J, q, qdot, itab, ftab, out):  # pragma: no cover - compiled
        """The module docstring's formulas, written into ``out``, the flat buffer of
        :attr:`KinematicsPlan.layout`. ``raw`` (njoints,12) rows [R column-major, t] of
        data.oMi, ``J`` (6,n) data.J; ``itab``, ``ftab`` the plan's tables
        (:mod:`kssf_qp.robot._kinematics_layout`: the dimensions and every section's start
        are read from the head of ``itab``; within a section, entries follow its declared
        C-ordered shape). Returns False, with ``out`` only partly written, when q or qdot
        has a non-finite entry."""
        n = J.shape[1]
        o_q, o_qd = itab[KL.H_OUT + KL.O_Q], itab[KL.H_OUT + KL.O_QDOT]
        for k in range(n):
            if not (np.isfinite(q[k]) and np.isfinite(qdot[k])):
                return False
            out[o_q + k] = q[k]
            out[o_qd + k] = qdot[k]
        dims = itab[KL.H_DIMS:KL.H_ITAB]  # written by the plan (KL.Layout.header)
        P, L, A, C = dims[KL.D_P], dims[KL.D_L], dims[KL.D_A], dims[KL.D_C]
        ti = itab[KL.H_ITAB:KL.H_FTAB]  # section starts in itab, ftab, out
        tf = itab[KL.H_FTAB:KL.H_OUT]
        to = itab[KL.H_OUT:KL.HEADER]
        i_j = ti[KL.I_JOINTS]  # joint row of item x: itab[i_j + itab[i_x + x]]
        i_cp, i_ls, i_ee, i_cap = ti[KL.I_CP_U], ti[KL.I_LS_U], ti[KL.I_EE_U], ti[KL.I_CAP_U]
        f_cpo, f_lsM, f_eeM = tf[KL.F_CP_OFF], tf[KL.F_LS_M], tf[KL.F_EE_M]
        f_cpm, f_lsm, f_eem = tf[KL.F_CP_MASK], tf[KL.F_LS_MASK], tf[KL.F_EE_MASK]
        f_cape, f_capm = tf[KL.F_CAP_ENDS], tf[KL.F_CAP_MASK]
        o_cpp, o_cpJ, o_cpv = to[KL.O_CP_P], to[KL.O_CP_J], to[KL.O_CP_V]
        o_lsT, o_lsv, o_lsw = to[KL.O_LS_T], to[KL.O_LS_V], to[KL.O_LS_W]
        o_eeT, o_eeJ = to[KL.O_EE_T], to[KL.O_EE_J]
        o_capE, o_capo, o_capJ = to[KL.O_CAP_E], to[KL.O_CAP_O], to[KL.O_CAP_J]
        for c in range(P):  # p = R off + t; J_p; v = J_p qdot
            j = itab[i_j + itab[i_cp + c]]
            x, y, z = ftab[f_cpo + 3 * c], ftab[f_cpo + 3 * c + 1], ftab[f_cpo + 3 * c + 2]
            p0 = raw[j, 0] * x + raw[j, 3] * y + raw[j, 6] * z + raw[j, 9]
            p1 = raw[j, 1] * x + raw[j, 4] * y + raw[j, 7] * z + raw[j, 10]
            p2 = raw[j, 2] * x + raw[j, 5] * y + raw[j, 8] * z + raw[j, 11]
            o = o_cpp + 3 * c
            out[o], out[o + 1], out[o + 2] = p0, p1, p2
            _point_jacobian(J, p0, p1, p2, ftab, f_cpm + n * c, qdot, out,
                            o_cpJ + 3 * n * c, o_cpv + 3 * c)  # fmt: skip
        for li in range(L):  # T_wl = T_wj M; [v0; w] = S_j J qdot; v_o = v0 + w x o
            o = o_lsT + 16 * li
            _pose(raw, itab[i_j + itab[i_ls + li]], ftab, f_lsM + 16 * li, out, o)
            m = f_lsm + n * li
            V0 = V1 = V2 = V3 = V4 = V5 = 0.0
            for k in range(n):
                s = ftab[m + k] * qdot[k]
                if s == 0.0:
                    continue
                V0 += J[0, k] * s
                V1 += J[1, k] * s
                V2 += J[2, k] * s
                V3 += J[3, k] * s
                V4 += J[4, k] * s
                V5 += J[5, k] * s
            x, y, z = out[o + 3], out[o + 7], out[o + 11]
            w = o_lsw + 3 * li
            out[w], out[w + 1], out[w + 2] = V3, V4, V5
            v = o_lsv + 3 * li
            out[v] = V0 + (V4 * z - V5 * y)
            out[v + 1] = V1 + (V5 * x - V3 * z)
            out[v + 2] = V2 + (V3 * y - V4 * x)
        for a in range(A):  # T_we = T_wj M; [J_p at the EE origin; S_j Jw]
            o = o_eeT + 16 * a
            _pose(raw, itab[i_j + itab[i_ee + a]], ftab, f_eeM + 16 * a, out, o)
            m = f_eem + n * a
            e = o_eeJ + 6 * n * a
            _point_jacobian(J, out[o + 3], out[o + 7], out[o + 11], ftab, m, qdot, out, e, -1)
            for r3 in range(3, 6):
                for k in range(n):
                    out[e + r3 * n + k] = ftab[m + k] * J[r3, k]
        for c in range(C):  # capsule ends R p + t, origin t, [J_p at t; S_j Jw]
            j = itab[i_j + itab[i_cap + c]]
            for e2 in range(2):
                f = f_cape + 6 * c + 3 * e2
                x, y, z = ftab[f], ftab[f + 1], ftab[f + 2]
                o = o_capE + 6 * c + 3 * e2
                out[o] = raw[j, 0] * x + raw[j, 3] * y + raw[j, 6] * z + raw[j, 9]
                out[o + 1] = raw[j, 1] * x + raw[j, 4] * y + raw[j, 7] * z + raw[j, 10]
                out[o + 2] = raw[j, 2] * x + raw[j, 5] * y + raw[j, 8] * z + raw[j, 11]
            o = o_capo + 3 * c
            out[o], out[o + 1], out[o + 2] = raw[j, 9], raw[j, 10], raw[j, 11]
            m = f_capm + n * c
            e = o_capJ + 6 * n * c
            _point_jacobian(J, raw[j, 9], raw[j, 10], raw[j, 11], ftab, m, qdot, out, e, -1)
            for r3 in range(3, 6):
                for k in range(n):
                    out[e + r3 * n + k] = ftab[m + k] * J[r3, k]
        return True

else:  # pragma: no cover - numba is a dependency
    _derive_kernel = None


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
        self._arm_pos = {name: i for i, name in enumerate(self.arm_names)}
        ee_joint, ee_M = [], []
        for a in robot.arms:
            f = model.frames[model.getFrameId(a.ee_frame)]
            ee_joint.append(f.parentJoint)
            ee_M.append(f.placement.homogeneous)

        caps = robot.capsules
        cap_joint = [int(j) for j in caps.joint_id]
        uniq = sorted(set(cp_joint) | set(ls_joint) | set(ee_joint) | set(cap_joint))
        self.joints = uniq
        pos = {j: i for i, j in enumerate(uniq)}
        mask = np.zeros((len(uniq), self.n))
        for i, j in enumerate(uniq):
            for k in model.supports[j]:
                if k > 0:
                    mask[i, model.joints[k].idx_v] = 1.0
        cp_u = np.array([pos[j] for j in cp_joint], dtype=np.int64)
        ls_u = np.array([pos[j] for j in ls_joint], dtype=np.int64)
        ee_u = np.array([pos[j] for j in ee_joint], dtype=np.int64)
        cap_u = np.array([pos[j] for j in cap_joint], dtype=np.int64)
        self.P, self.L = len(cp_joint), len(ls_joint)
        self._lay = KL.layout(self.n, self.P, self.L, len(ee_joint), len(cap_joint), len(uniq))
        self._itab, self._ftab = self._lay.pack(
            {"joints": uniq, "cp_u": cp_u, "ls_u": ls_u, "ee_u": ee_u, "cap_u": cap_u},
            {"cp_off": np.array(cp_off, dtype=float).reshape(-1, 3),
             "ls_M": np.array(ls_M, dtype=float).reshape(-1, 4, 4),
             "ee_M": np.array(ee_M, dtype=float).reshape(-1, 4, 4),
             "cp_mask": mask[cp_u], "ls_mask": mask[ls_u], "ee_mask": mask[ee_u],
             "cap_ends": np.stack([caps.p0_l, caps.p1_l], axis=1).reshape(-1, 2, 3),
             "cap_mask": mask[cap_u].reshape(-1, self.n)})
        # the numpy reference reads the very tables the kernel reads (read-only views)
        t = self._lay.table_views(self._itab, self._ftab)
        self._joints_arr = t["joints"]
        self.cp_u, self.ls_u, self.ee_u, self.cap_u = t["cp_u"], t["ls_u"], t["ee_u"], t["cap_u"]
        self.cp_off, self.ls_M, self.ee_M = t["cp_off"], t["ls_M"], t["ee_M"]
        self.cp_mask, self.ls_mask, self.ee_mask = t["cp_mask"], t["ls_mask"], t["ee_mask"]
        self.cap_ends, self.cap_mask = t["cap_ends"], t["cap_mask"]
        #: link frames that coincide with their joint frames (the URDF norm) skip a product
        self.ls_identity = bool(np.allclose(self.ls_M, np.eye(4), rtol=0.0, atol=0.0))
        self._zero = np.zeros(self.n)  # (writable like every qdot the kernel sees; never written)
        #: structured dtype of one state's buffer (the sections of ``_kinematics_layout.OUT``)
        self.layout = self._lay.out_dtype()
        self._size = self._lay.out_size

        # bulk views of Pinocchio's outputs (the buffers live as long as self.data)
        self._oMi_items = self.data.oMi.tolist()  # live references into data.oMi
        self._oMi = se3_block(self.data.oMi, model.njoints) if bulk_read else None
        if self._oMi is not None:  # check the view against the per-joint reads once
            pin.forwardKinematics(model, self.data, pin.randomConfiguration(model))
            ref = np.array([self._oMi_items[j].homogeneous for j in uniq])
            if not np.array_equal(_joint_poses(self._oMi[self._joints_arr]), ref):
                self._oMi = None  # pragma: no cover - layout differs: read joint by joint
        self._kernel = _derive_kernel if use_numba else None
        # data.J's storage never moves (fixed (6,n)): keep one view instead of asking
        # eigenpy for a new one each call (checked here; else read data.J each call)
        J = self.data.J
        pin.computeJointJacobians(model, self.data, pin.randomConfiguration(model))
        same = J.__array_interface__["data"][0] == self.data.J.__array_interface__["data"][0]
        self._J = J if same and np.array_equal(J, self.data.J) else None

    def _arm_index(self, arm) -> int:
        """Position in ``robot.arms`` of ``arm`` (a name or an ``Arm``)."""
        try:
            return self._arm_pos[arm]
        except (KeyError, TypeError):  # an Arm (or an unknown name)
            pass
        name = getattr(arm, "name", None)
        if name in self._arm_pos:
            return self._arm_pos[name]
        raise KssfError(f"unknown arm {arm!r}; arms: {', '.join(self.arm_names)}")

    def compute(self, q, qdot=None) -> Kinematics:
        """Kinematics of state ``q`` (n,) [rad], ``qdot`` (n,) [rad/s] (None: zero).

        Raises :class:`StateError` for a wrong shape or a non-finite entry. The result owns
        one fresh buffer (a 0-d array of :attr:`layout`), so earlier results stay valid."""
        n = self.n
        q = np.asarray(q, dtype=float)
        if q.shape != (n,):
            raise StateError(f"q must have shape ({n},), got {q.shape}")
        if not q.flags.writeable:  # (numba types read-only arrays apart: a second compile,
            q = q.copy()           # then inside a loop, for the same kernel)
        if qdot is None:
            qdot = self._zero
        else:
            qdot = np.asarray(qdot, dtype=float)
            if qdot.shape != (n,):
                raise StateError(f"qdot must have shape ({n},), got {qdot.shape}")
            if not qdot.flags.writeable:
                qdot = qdot.copy()
        kern, raw, J = self._kernel, self._oMi, self._J
        if kern is None and not _finite_np(q, qdot):
            _raise_non_finite(q, qdot)
        # a non-finite q only makes Pinocchio's scratch data NaN; the kernel rejects it
        pin.computeJointJacobians(self.model, self.data, q)
        if J is None:
            J = self.data.J  # pragma: no cover - data.J's storage moved
        if raw is None:
            raw = self._read_joints()
        flat = np.empty(self._size)  # this state's own storage
        if kern is not None:
            if not kern(raw, J, q, qdot, self._itab, self._ftab, flat):
                _raise_non_finite(q, qdot)
        else:
            d = _derive_numpy(self, _joint_poses(raw[self._joints_arr]), np.array(J), qdot)
            w = np.ndarray((), self.layout, flat)
            w["q"], w["qdot"] = q, qdot
            for name, _ in KL.OUT[2:]:
                w[name] = getattr(d, name)
        flat.setflags(write=False)
        # a structured 0-d view made after setflags: read-only, and its fields are ~60 ns
        # views (np.empty((), layout) itself would cost ~80 ns per field)
        return Kinematics(self, np.ndarray((), self.layout, flat))

    def _read_joints(self) -> np.ndarray:
        """(njoints, 12) rows ``[R column-major, t]`` of data.oMi, read joint by joint."""
        raw = np.zeros((self.model.njoints, 12))
        for j in self.joints:
            M = self._oMi_items[j]
            raw[j, :9] = M.rotation.T.reshape(9)
            raw[j, 9:] = M.translation
        return raw


def _finite_np(q: np.ndarray, qdot: np.ndarray) -> bool:
    return bool(np.isfinite(q).all() and np.isfinite(qdot).all())


def _raise_non_finite(q: np.ndarray, qdot: np.ndarray):
    raise StateError(
        f"non-finite state: q has {np.count_nonzero(~np.isfinite(q))} and qdot has "
        f"{np.count_nonzero(~np.isfinite(qdot))} non-finite entries; need finite values"
    )


class Kinematics:
    """Everything the controller needs about one state, from one Pinocchio pass.

    Attributes (read-only arrays, world frame, SI units):
    ``q`` (n,) [rad], ``qdot`` (n,) [rad/s] (copies of the inputs);
    ``cp_positions`` (P,3) [m]; ``cp_jacobians`` (P,3,n) [m/rad] (linear, d cp / d q);
    ``cp_velocities`` (P,3) [m/s];
    ``link_poses`` (L,4,4) ``T_wl`` of each link source's frame; ``link_v_o`` (L,3) [m/s]
    velocity of that frame's origin; ``link_omega`` (L,3) [rad/s];
    ``ee_poses`` (A,4,4) ``T_we`` and ``ee_jacobians`` (A,6,n) of the arms' end-effector
    frames, in ``robot.arms`` order (index access for loops over arms);
    ``capsule_endpoints`` (C,2,3) [m] the segment ends of ``robot.capsules``,
    ``capsule_origins`` (C,3) [m] the origin of each capsule's joint frame and
    ``capsule_jacobians`` (C,6,n) its LOCAL_WORLD_ALIGNED Jacobian ``[v; omega]`` (a point
    w rigid with the capsule moves with ``J_v - skew(w - o) J_omega``).
    Methods: ``ee_pose(arm)`` (4,4) ``T_we``; ``ee_jacobian(arm)`` (6,n) LOCAL_WORLD_ALIGNED
    ``[v; omega]`` of the EE frame; ``ee_velocity(arm)`` (6,); ``arm`` is a name or an
    ``Arm``.
    Built by :meth:`KinematicsPlan.compute`: all arrays are views of one read-only buffer
    that this object owns (no other state shares it).
    """

    __slots__ = (
        "_buf",
        "_plan",
        "capsule_endpoints",
        "capsule_jacobians",
        "capsule_origins",
        "cp_jacobians",
        "cp_positions",
        "cp_velocities",
        "ee_jacobians",
        "ee_poses",
        "link_omega",
        "link_poses",
        "link_v_o",
    )

    def __init__(self, plan: KinematicsPlan, buf: np.ndarray):
        self._plan = plan
        self._buf = buf
        self.cp_positions = buf["cp_p"]
        self.cp_jacobians = buf["cp_J"]
        self.cp_velocities = buf["cp_v"]
        self.link_poses = buf["ls_T"]
        self.link_v_o = buf["ls_v"]
        self.link_omega = buf["ls_w"]
        self.ee_poses = buf["ee_T"]
        self.ee_jacobians = buf["ee_J"]
        self.capsule_endpoints = buf["cap_E"]
        self.capsule_origins = buf["cap_o"]
        self.capsule_jacobians = buf["cap_J"]

    @property
    def q(self) -> np.ndarray:
        """(n,) joint configuration [rad] of this state (read-only)."""
        return self._buf["q"]

    @property
    def qdot(self) -> np.ndarray:
        """(n,) joint velocity [rad/s] of this state (read-only)."""
        return self._buf["qdot"]

    def ee_pose(self, arm) -> np.ndarray:
        """World pose ``T_we`` (4,4) of the arm's end-effector frame."""
        return self.ee_poses[self._plan._arm_index(arm)]

    def ee_jacobian(self, arm) -> np.ndarray:
        """(6,n) Jacobian ``[v; omega]`` of the EE frame, LOCAL_WORLD_ALIGNED (world axes, at
        the EE origin); zero in the columns of joints that do not move it."""
        return self.ee_jacobians[self._plan._arm_index(arm)]

    def ee_velocity(self, arm) -> np.ndarray:
        """(6,) twist ``[v; omega]`` [m/s, rad/s] of the EE frame (world axes)."""
        return self.ee_jacobian(arm) @ self.qdot
