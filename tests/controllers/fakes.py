"""Stand-ins for kssf_qp.robot (RobotModel / Kinematics) built straight from Pinocchio.

They follow the contract of docs/ARCHITECTURE.md so the controller tests do not depend
on the robot layer: ``robot.arms`` (name, ee_frame, joint_idx, control_point_idx,
link_source_idx), ``robot.control_points`` (frame + offset), ``robot.link_sources``
(frame + field), ``robot.self_collision``; ``kin.ee_pose(arm)``, ``kin.ee_jacobian(arm)``,
``kin.ee_poses``, ``kin.ee_jacobians`` (stacked in arm order)
(LOCAL_WORLD_ALIGNED), ``kin.cp_positions/cp_jacobians/cp_velocities``,
``kin.link_poses/link_v_o/link_omega``, ``kin.q``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin


def _robots_dir() -> str:
    import site

    for sp in site.getsitepackages():
        d = os.path.join(sp, "cmeel.prefix", "share", "example-robot-data", "robots")
        if os.path.isdir(d):
            return d
    raise RuntimeError("example-robot-data not found")


@dataclass
class Arm:
    name: str
    ee_frame: str
    joint_idx: np.ndarray
    control_point_idx: list[int] = field(default_factory=list)
    link_source_idx: list[int] = field(default_factory=list)


@dataclass
class ControlPoint:
    name: str
    arm: str
    frame_name: str
    offset_l: np.ndarray


@dataclass
class LinkSource:
    name: str
    arm: str
    frame_name: str
    field: Any


class FakeRobot:
    def __init__(self, model: pin.Model, arms: list[Arm], cps: list[ControlPoint],
                 link_sources: list[LinkSource] | None = None,
                 self_collision: dict[str, list[int]] | None = None, name: str = "fake"):
        self.name = name
        self.pin_model = model
        self.data = model.createData()
        self.n = model.nv
        self.arms = arms
        self.control_points = cps
        self.link_sources = link_sources or []
        self.self_collision = self_collision or {a.name: [] for a in arms}
        self.q_min = model.lowerPositionLimit.copy()
        self.q_max = model.upperPositionLimit.copy()
        self.qdot_max = model.velocityLimit.copy()
        self.q_neutral = 0.5 * (self.q_min + self.q_max)
        self.joint_names = list(model.names[1:])
        self._ee_fid = {a.name: model.getFrameId(a.ee_frame) for a in arms}
        self._cp_fid = [model.getFrameId(c.frame_name) for c in cps]
        self._ls_fid = [model.getFrameId(s.frame_name) for s in self.link_sources]
        for a in arms:
            a.control_point_idx = [i for i, c in enumerate(cps) if c.arm == a.name]
            a.link_source_idx = [i for i, s in enumerate(self.link_sources) if s.arm == a.name]

    def kinematics(self, q, qdot=None):
        return FakeKinematics(self, np.asarray(q, float),
                              np.zeros(self.n) if qdot is None else np.asarray(qdot, float))


class FakeKinematics:
    def __init__(self, robot: FakeRobot, q, qdot):
        m, d = robot.pin_model, robot.data
        self.q = q.copy()
        self.qdot = qdot.copy()
        pin.computeJointJacobians(m, d, q)
        pin.forwardKinematics(m, d, q, qdot)
        pin.updateFramePlacements(m, d)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._ee = {}
        for a, fid in robot._ee_fid.items():
            self._ee[a] = (d.oMf[fid].homogeneous.copy(),
                           pin.getFrameJacobian(m, d, fid, LWA).copy())
        P = len(robot._cp_fid)
        self.cp_positions = np.zeros((P, 3))
        self.cp_jacobians = np.zeros((P, 3, robot.n))
        for i, (fid, cp) in enumerate(zip(robot._cp_fid, robot.control_points, strict=True)):
            M = d.oMf[fid]
            off_w = M.rotation @ cp.offset_l
            self.cp_positions[i] = M.translation + off_w
            Jf = pin.getFrameJacobian(m, d, fid, LWA)
            self.cp_jacobians[i] = Jf[:3] - pin.skew(off_w) @ Jf[3:]
        self.cp_velocities = np.einsum("pij,j->pi", self.cp_jacobians, qdot)
        L = len(robot._ls_fid)
        self.link_poses = np.zeros((L, 4, 4))
        self.link_v_o = np.zeros((L, 3))
        self.link_omega = np.zeros((L, 3))
        for i, fid in enumerate(robot._ls_fid):
            self.link_poses[i] = d.oMf[fid].homogeneous
            Jf = pin.getFrameJacobian(m, d, fid, LWA)
            tw = Jf @ qdot
            self.link_v_o[i] = tw[:3]
            self.link_omega[i] = tw[3:]
        for arr in (self.cp_positions, self.cp_jacobians, self.cp_velocities,
                    self.link_poses, self.link_v_o, self.link_omega):
            arr.setflags(write=False)

        # the stacked arrays of the tick record (tasks.TickKinematics), in arm order
        self.ee_poses = np.array([self._ee[a.name][0] for a in robot.arms])
        self.ee_jacobians = np.array([self._ee[a.name][1] for a in robot.arms])
        self.ee_poses.setflags(write=False)
        self.ee_jacobians.setflags(write=False)

    def ee_pose(self, arm: str) -> np.ndarray:
        return self._ee[arm][0]

    def ee_jacobian(self, arm: str) -> np.ndarray:
        return self._ee[arm][1]


def _reduced(urdf: str, keep: list[str]) -> pin.Model:
    full = pin.buildModelFromUrdf(os.path.join(_robots_dir(), urdf))
    lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
    return pin.buildReducedModel(full, lock, pin.neutral(full))


PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def panda(with_cps: bool = True) -> FakeRobot:
    model = _reduced("panda_description/urdf/panda.urdf", PANDA_JOINTS)
    arms = [Arm("arm", "panda_hand_tcp", np.arange(7))]
    cps = []
    if with_cps:
        cps = [ControlPoint(f"cp{i}", "arm", f"panda_link{i}", np.zeros(3)) for i in range(2, 8)]
    r = FakeRobot(model, arms, cps, name="panda")
    r.q_neutral = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    return r


BAXTER_ARM = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]
BAXTER_LINKS = ["upper_shoulder", "lower_shoulder", "upper_elbow", "lower_elbow",
                "upper_forearm", "lower_forearm", "wrist"]


def baxter(link_field_factory=None) -> FakeRobot:
    keep = [f"{s}_{j}" for s in ("left", "right") for j in BAXTER_ARM]
    model = _reduced("baxter_description/urdf/baxter.urdf", keep)
    idx = {s: np.array([model.getJointId(f"{s}_{j}") - 1 for j in BAXTER_ARM])
           for s in ("left", "right")}
    arms = [Arm(s, f"{s}_gripper", idx[s]) for s in ("left", "right")]
    cps = [ControlPoint(f"{s}_{ln}", s, f"{s}_{ln}", np.zeros(3))
           for s in ("left", "right") for ln in BAXTER_LINKS]
    ls = []
    sc = {"left": [], "right": []}
    if link_field_factory is not None:
        ls = [LinkSource(f"{s}_{ln}", s, f"{s}_{ln}", link_field_factory(ln))
              for s in ("left", "right") for ln in BAXTER_LINKS]
        sc = {"left": [i for i, s in enumerate(ls) if s.arm == "right"],
              "right": [i for i, s in enumerate(ls) if s.arm == "left"]}
    r = FakeRobot(model, arms, cps, ls, sc, name="baxter")
    q0 = np.zeros(model.nq)
    for s, sign in (("left", 1.0), ("right", -1.0)):
        q0[idx[s]] = [sign * 0.3, -0.6, 0.0, 1.2, 0.0, 0.9, 0.0]
    r.q_neutral = q0
    return r


@dataclass(frozen=True)
class SourceState:
    """Mirror of kssf_qp.world.SourceState (contract) for tests."""

    name: str
    kind: str
    field: Any
    T_wl: np.ndarray
    v_o: np.ndarray
    omega: np.ndarray
    kinetic: bool
    valid: bool = True


class PointField:
    """Independent stand-in for a SafetyField: the cumulative field of a point cloud.

    ``CSF(r, v) = mean_s |d_s|^2 (gamma - d_s . v)`` with ``d_s = r_s - r`` (eqs. 1, 8 with
    the points as the source), gradient ``mean_s [-2 d_s (gamma - d_s . v) + |d_s|^2 v]``.
    """

    def __init__(self, points: np.ndarray, gamma: float):
        self.points = np.asarray(points, float)
        self.gamma = float(gamma)
        self.m1 = self.points.mean(axis=0)
        self.bounding_radius = float(np.max(np.linalg.norm(self.points - self.m1, axis=1)))

    def value_grad(self, r: np.ndarray, v: np.ndarray):
        d = self.points[None, :, :] - r[:, None, :]  # (K, N, 3)
        d2 = np.einsum("kni,kni->kn", d, d)
        dv = np.einsum("kni,ki->kn", d, v)
        val = np.mean(d2 * (self.gamma - dv), axis=1)
        grad = np.mean(-2 * d * (self.gamma - dv)[..., None] + d2[..., None] * v[:, None, :],
                       axis=1)
        return val, grad


def box_points(size, n: int = 4) -> np.ndarray:
    """Grid points on the surface of a box centred at the origin."""
    s = np.asarray(size, float) / 2
    g = np.linspace(-1, 1, n)
    pts = np.array([[x, y, z] for x in g for y in g for z in g])
    pts = pts[np.max(np.abs(pts), axis=1) > 0.999]
    return pts * s


class EvalResult:
    def __init__(self, value, gradient):
        self.value, self.gradient = value, gradient


class FakeBank:
    """Stand-in for kssf_qp.field.FieldBank over PointFields."""

    def __init__(self, fields):
        self.fields = list(fields)

    def evaluate(self, index, r, v):
        val = np.zeros(len(index))
        grad = np.zeros((len(index), 3))
        for f in set(np.asarray(index).tolist()):
            sel = np.flatnonzero(np.asarray(index) == f)
            val[sel], grad[sel] = self.fields[f].value_grad(r[sel], v[sel])
        return EvalResult(val, grad)


def box_source(name: str, T_wl, size=(0.2, 0.2, 0.2), gamma: float = 3.0, kind="obstacle",
               v_o=(0, 0, 0), omega=(0, 0, 0), kinetic: bool = True, valid: bool = True):
    return SourceState(name, kind, PointField(box_points(size), gamma), np.asarray(T_wl, float),
                       np.asarray(v_o, float), np.asarray(omega, float), kinetic, valid)


def no_constraints():
    """hqp's hard safety rows off: for the tests of the field-only cascade (these fake
    robots have no collision geometry for the distance constraints)."""
    from kssf_qp.controllers.config import ConstraintsConfig, DistanceConstraintConfig

    return ConstraintsConfig(distance=DistanceConstraintConfig(enabled=False))


def rows_task(A: np.ndarray, b: np.ndarray, weight: float = 1.0):
    """A cascade task of fixed rows ``w |A qdot - b|^2`` (rows from Python)."""
    from kssf_qp.controllers.tasks import Task, TaskRows

    class _FixedRows(Task):
        def __init__(self):
            self.A, self.b, self.n_rows, self.weight = A, b, A.shape[0], weight
            self.identity_jacobian = False
            self.w = np.full(self.n_rows, weight)

        def rows(self, ctx):
            return TaskRows(self.A, self.b, self.w)

    return _FixedRows()


#: the head of a probe run in a fresh process (``python -c``): ``run_loop(ctrl, robot,
#: sources, q, ticks, pass_q)`` runs a controller in a loop of its own (no simulator
#: warm-up, ``q += qdot dt``) and returns ``(late, first, outs)``: the numba kernels whose
#: compiled specialisations grew after the first tick, those loaded by the end of it, and
#: every tick's output (``pass_q``: hand the kinematics' read-only q in the input)
LOAD_PROBE_HEAD = r"""
import gc, json, sys
import numpy as np
from numba.core.registry import CPUDispatcher
from kssf_qp.controllers.base import ControlInput, EETarget

def loaded():
    return {d.py_func.__module__ + "." + d.py_func.__name__: len(d.overloads)
            for d in gc.get_objects() if isinstance(d, CPUDispatcher)}

def run_loop(ctrl, robot, sources, q, ticks, pass_q=False):
    kin = robot.kinematics(q, np.zeros(robot.n))
    targets = {a.name: EETarget(np.array(kin.ee_pose(a.name))) for a in robot.arms}
    ctrl.reset(q.copy())
    qdot, first, outs = np.zeros(robot.n), None, []
    for k in range(ticks):
        t = k * 0.004
        kin = robot.kinematics(q, qdot)
        out = ctrl.step(ControlInput(t=t, kin=kin, targets=targets,
                                     sources=[s.state(t) for s in sources],
                                     q=kin.q if pass_q else None))
        if k == 0:
            first = loaded()
        outs.append(out)
        qdot = out.qdot
        q = q + qdot * 0.004
    return {k: v for k, v in loaded().items() if v != first.get(k, 0)}, first, outs
"""
