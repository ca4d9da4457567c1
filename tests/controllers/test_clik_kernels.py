"""The compiled CLIK algebra (``_clik_kernels.py``, ``clik.py``) against the numpy reference:
pseudo-inverse solves (damped, undamped, ill-conditioned, rank-deficient), the stacked
command of ``none``/``pinv``, and both controllers' closed loops."""

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers import clik
from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.clik import ClikCommand
from kssf_qp.controllers.config import (
    EvasionConfig,
    FailSafeConfig,
    NoneConfig,
    PinvConfig,
    RecoveryConfig,
    RelaxationConfig,
)
from kssf_qp.controllers.none import NoneController
from kssf_qp.controllers.pinv import PinvController
from kssf_qp.controllers.pose_error import pose_error
from kssf_qp.controllers.pseudo_inverse import RCOND, right_pinv

from .fakes import FakeBank, PointField, baxter, box_points, box_source, panda

kk = clik._kk
needs_numba = pytest.mark.skipif(kk is None, reason="numba disabled (KSSF_QP_NO_NUMBA=1)")


def _with_cond(rng, r, n, cond):
    """Random (r, n) matrix with singular values log-spaced from 1 down to 1/cond."""
    U = np.linalg.qr(rng.normal(size=(r, r)))[0]
    V = np.linalg.qr(rng.normal(size=(n, n)))[0][:, :r]
    return U @ np.diag(np.logspace(0, -np.log10(cond), r)) @ V.T


def _solve(J, b, damping):
    y = np.full(J.shape[1], np.nan)
    return kk.pinv_solve(J, b, damping, RCOND, y), y


@needs_numba
@pytest.mark.parametrize("shape", [(6, 7), (12, 14), (6, 6), (3, 7), (1, 4)])
@pytest.mark.parametrize("damping", [0.0, 1e-3, 0.05])
def test_pinv_solve_matches_reference(shape, damping):
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    for _ in range(20):
        J = rng.uniform(0.2, 3.0) * _with_cond(rng, *shape, 10 ** rng.uniform(0, 3))
        b = rng.normal(size=shape[0])
        st, y = _solve(J, b, damping)
        assert st == kk.OK
        ref = right_pinv(J, damping) @ b
        # both solve the same system: forward error ~ eps * its condition number
        kappa = np.linalg.cond(J @ J.T + damping**2 * np.eye(shape[0]) if damping else J)
        np.testing.assert_allclose(y, ref, rtol=0,
                                   atol=(1e-13 + 1e-15 * kappa) * max(1.0, np.abs(ref).max()))


@needs_numba
@pytest.mark.parametrize("cond", [1e2, 1e4, 3e4])
def test_pinv_solve_ill_conditioned_but_full_rank(cond):
    """cond(J) within the QR path: agrees with the SVD to round-off (~ eps cond)."""
    rng = np.random.default_rng(int(cond))
    for _ in range(10):
        J = _with_cond(rng, 6, 7, cond)
        b = rng.normal(size=6)
        st, y = _solve(J, b, 0.0)
        assert st == kk.OK
        ref = right_pinv(J) @ b
        np.testing.assert_allclose(y, ref, rtol=0, atol=1e-13 * cond * np.abs(ref).max())
        np.testing.assert_allclose(J @ y, b, atol=1e-12 * cond)


@needs_numba
def test_pinv_solve_falls_back_when_rank_deficient_or_too_ill_conditioned():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 7))
    deficient = [J.copy(), J.copy(), J.copy(), _with_cond(rng, 6, 7, 1e9), rng.normal(size=(8, 7))]
    deficient[0][5] = deficient[0][2]  # repeated row
    deficient[1][4] = 0.0  # zero row
    deficient[2][:, :] = 0.0  # all zero
    for Jd in deficient:
        st, _ = _solve(Jd, rng.normal(size=Jd.shape[0]), 0.0)
        assert st == kk.FALLBACK
    # damped: always solvable (J J^T + lam^2 I is positive definite), equal to the reference
    for Jd in deficient[:4]:
        b = rng.normal(size=6)
        st, y = _solve(Jd, b, 0.01)
        assert st == kk.OK
        np.testing.assert_allclose(y, right_pinv(Jd, 0.01) @ b, atol=1e-10)


class _Kin:
    """Kinematics stub: per-arm EE poses/Jacobians and their stacked arrays."""

    def __init__(self, T, J):
        self._T, self._J, self._names = T, J, [f"a{i}" for i in range(len(T))]
        self.ee_poses, self.ee_jacobians = np.array(T), np.array(J)

    def ee_pose(self, arm):
        return self._T[self._names.index(arm)]

    def ee_jacobian(self, arm):
        return self._J[self._names.index(arm)]


def _random_pose(rng):
    return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)).homogeneous


@needs_numba
@pytest.mark.parametrize("deficient", [False, True])
@pytest.mark.parametrize("damping", [0.0, 0.02])
def test_clik_command_numba_equals_numpy(deficient, damping):
    rng = np.random.default_rng(7)
    for A, n in ((1, 7), (2, 14), (2, 15)):
        arms = [f"a{i}" for i in range(A)]
        for _ in range(10):
            T = [_random_pose(rng) for _ in arms]
            J = [rng.normal(size=(6, n)) for _ in arms]
            if deficient:
                J[0][3] = J[0][1]  # rank-deficient: the SVD fallback on the compiled path
            kin = _Kin(T, J)
            pose = {a: T[i] @ pin.SE3(pin.exp3(0.5 * rng.normal(size=3)),
                                      0.1 * rng.normal(size=3)).homogeneous
                    for i, a in enumerate(arms)}
            twist = {a: rng.normal(size=6) for a in arms}
            gain = rng.uniform(1.0, 10.0, 6)
            m = {a: float(rng.choice([0.0, 0.4, 1.0])) for a in arms}
            qdot0 = rng.normal(size=n)
            fast = ClikCommand(arms, n, gain, damping)
            ref = ClikCommand(arms, n, gain, damping, use_numba=False)
            assert fast.use_numba
            for args in ((), (m, qdot0)):
                a, b = fast(kin, pose, twist, *args), ref(kin, pose, twist, *args)
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * max(1, np.abs(b).max()))
            # none's form: exactly J^+ v
            Js = np.vstack(J)
            v = np.concatenate([twist[a] + gain * pose_error(pose[a], T[i]).error
                                for i, a in enumerate(arms)])
            np.testing.assert_allclose(fast(kin, pose, twist), right_pinv(Js, damping) @ v,
                                       atol=1e-10 * max(1, np.abs(v).max()))


@pytest.mark.parametrize("use_numba", [True, False])
def test_clik_command_non_finite_gives_none(use_numba):
    rng = np.random.default_rng(2)
    T, J = [_random_pose(rng)], [rng.normal(size=(6, 7))]
    cmd = ClikCommand(["a0"], 7, np.full(6, 3.0), 0.0, use_numba=use_numba)
    pose, twist = {"a0": _random_pose(rng)}, {"a0": np.zeros(6)}
    assert cmd(_Kin(T, J), pose, twist) is not None
    Jb = [J[0].copy()]
    Jb[0][2, 3] = np.nan
    assert cmd(_Kin(T, Jb), pose, twist) is None
    assert cmd(_Kin(T, J), pose, {"a0": np.array([0, 0, np.inf, 0, 0, 0.0])}) is None


def _link_field(name):
    return PointField(box_points((0.08, 0.08, 0.25), n=3), 2.0)


def _loop(ctrl, robot, targets, sources, ticks):
    q = robot.q_neutral + 0.05
    ctrl.reset(q)
    out_q = []
    for k in range(ticks):
        kin = robot.kinematics(q)
        out = ctrl.step(ControlInput(k * 0.004, kin, targets, sources, q=q))
        assert not out.stopped, out.reason
        out_q.append(out.qdot)
        q = q + 0.004 * out.qdot
    return np.array(out_q)


@needs_numba
@pytest.mark.parametrize("damping", [0.0, 0.02])
def test_controllers_closed_loop_numba_equals_numpy(damping):
    fs = FailSafeConfig(max_tick_s=1e6)
    rng = np.random.default_rng(5)
    robot = baxter(_link_field)
    kin = robot.kinematics(robot.q_neutral)
    targets = {a: EETarget(kin.ee_pose(a) @ pin.SE3(pin.exp3(rng.normal(size=3) * 0.2),
                                                   rng.normal(size=3) * 0.05).homogeneous,
                           rng.normal(size=6) * 0.02)
               for a in ("left",)}  # "right" holds its first pose
    T = pin.SE3(np.eye(3), np.array([0.7, 0.0, 0.3])).homogeneous
    src = [box_source("box", T, kind="human", v_o=np.array([-0.1, 0.0, 0.0]))]
    relax = RelaxationConfig(True, delta=25.0, eps=0.5)  # m about 0.5
    runs = []
    for use_numba in (True, False):
        pc = PinvController(robot, PinvConfig(damping=damping, evasion=EvasionConfig(k_v=0.3),
                                              relaxation=relax, failsafe=fs,
                                              recovery=RecoveryConfig(enabled=True)),
                            bank_factory=FakeBank)
        pc.clik.use_numba = use_numba
        nc = NoneController(panda(with_cps=False), NoneConfig(damping=damping, failsafe=fs))
        nc.clik.use_numba = use_numba
        probot = nc.robot
        pt = {"arm": EETarget(probot.kinematics(probot.q_neutral + 0.3).ee_pose("arm").copy())}
        runs.append((_loop(pc, robot, targets, src, 60), _loop(nc, probot, pt, [], 60)))
    for fast, ref in zip(runs[0], runs[1], strict=True):
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)
