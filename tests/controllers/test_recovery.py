"""ruckig task recovery (fig. 12): reaches the target, bounded velocity, no reference jump."""

import numpy as np
import pinocchio as pin

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.config import (
    FailSafeConfig,
    PinvConfig,
    RecoveryConfig,
    RelaxationConfig,
)
from kssf_qp.controllers.pinv import PinvController
from kssf_qp.controllers.safety.recovery import ArmRecovery

from .fakes import FakeBank, panda

DT = 0.004
CFG = RecoveryConfig(max_linear_velocity=0.25, max_linear_acceleration=1.0, max_linear_jerk=10.0,
                     max_angular_velocity=1.0, max_angular_acceleration=4.0,
                     max_angular_jerk=40.0)


def _pose(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _angle(Ra, Rb):
    return float(np.linalg.norm(pin.log3(Ra.T @ Rb)))


def test_reaches_target_with_bounded_velocity_and_acceleration():
    rng = np.random.default_rng(11)
    for trial in range(3):
        T_a = _pose(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        T_d = _pose(pin.exp3(rng.normal(size=3) * 0.5) @ T_a[:3, :3],
                    T_a[:3, 3] + rng.uniform(-0.3, 0.3, 3))
        g = ArmRecovery(CFG, DT)
        prev = g.step(T_a, np.zeros(6), T_d, np.zeros(6), relaxed=False)
        v_prev = np.zeros(3)
        reached = None
        for k in range(1, 2000):
            ref = g.step(prev.pose, prev.twist, T_d, np.zeros(6), relaxed=False)
            assert ref.ok
            dp = (ref.pose[:3, 3] - prev.pose[:3, 3]) / DT
            assert np.all(np.abs(dp) <= 0.25 + 1e-6), (trial, k, dp)
            assert np.all(np.abs(ref.twist[:3]) <= 0.25 + 1e-9), (trial, k)
            assert np.all(np.abs(ref.twist[:3] - v_prev) <= 1.0 * DT + 1e-9), (trial, k)
            assert _angle(prev.pose[:3, :3], ref.pose[:3, :3]) <= np.sqrt(3) * 1.0 * DT + 1e-6
            v_prev = ref.twist[:3]
            prev = ref
            if reached is None and np.array_equal(ref.pose, T_d):
                reached = k
        assert reached is not None, trial
        dist = np.abs(T_d[:3, 3] - T_a[:3, 3]).max()
        assert reached * DT >= dist / 0.25 - DT  # not faster than the velocity limit allows
        np.testing.assert_array_equal(prev.pose, T_d)


def test_no_reference_jump_after_relaxation():
    """While relaxed the reference follows the actual pose; when m returns to 1 it leaves
    from there continuously instead of jumping to the target."""
    T_d = _pose(np.eye(3), np.array([0.5, 0.0, 0.4]))
    g = ArmRecovery(CFG, DT)
    # the arm was pushed away from the target while relaxed
    p = np.array([0.5, 0.0, 0.4])
    v_push = np.array([0.0, 0.15, -0.05])
    refs = []
    for k in range(700):
        relaxed = 50 <= k < 150
        if relaxed:
            p = p + v_push * DT
            T_act, tw = _pose(pin.exp3(np.array([0.0, 0.0, 0.002 * (k - 50)])), p), np.r_[v_push,
                                                                                        0, 0, 0.5]
        else:
            T_act = refs[-1].pose if refs else T_d
            tw = refs[-1].twist if refs else np.zeros(6)
        refs.append(g.step(T_act, tw, T_d, np.zeros(6), relaxed=relaxed))
    steps = [np.linalg.norm(refs[k + 1].pose[:3, 3] - refs[k].pose[:3, 3]) for k in range(699)]
    assert max(steps) <= np.sqrt(3) * 0.25 * DT + 1e-9, max(steps)
    # non-vacuous: the actual pose at the end of the relaxation is far from the target
    assert np.linalg.norm(refs[149].pose[:3, 3] - T_d[:3, 3]) > 0.05
    assert np.array_equal(refs[-1].pose, T_d)  # recovered


def test_pinv_with_recovery_keeps_ee_speed_bounded():
    robot = panda(with_cps=False)
    q = robot.q_neutral.copy()
    T0 = robot.kinematics(q).ee_pose("arm").copy()
    T_d = T0.copy()
    T_d[:3, 3] += [0.15, -0.2, -0.1]
    speeds = {}
    for on in (True, False):
        cfg = PinvConfig(recovery=RecoveryConfig(enabled=on), relaxation=RelaxationConfig(False),
                         failsafe=FailSafeConfig(max_tick_s=1e6))
        c = PinvController(robot, cfg, bank_factory=FakeBank)
        qq = q.copy()
        vmax = 0.0
        for k in range(1000):
            kin = robot.kinematics(qq)
            out = c.step(ControlInput(k * DT, kin, {"arm": EETarget(T_d)}, [], q=qq))
            vmax = max(vmax, np.linalg.norm(kin.ee_jacobian("arm")[:3] @ out.qdot))
            qq = qq + DT * out.qdot
        err = np.linalg.norm(robot.kinematics(qq).ee_pose("arm")[:3, 3] - T_d[:3, 3])
        assert err < 1e-3, (on, err)
        speeds[on] = vmax
    assert speeds[True] <= np.sqrt(3) * 0.25 * 1.05, speeds
    assert speeds[False] > 2.0, speeds  # without recovery: K_e |e| = 10 x 0.27 m/s


def test_a_failed_generator_holds_the_actual_pose_and_is_counted_and_logged(caplog):
    """ruckig raising on a tick: the reference is the actual pose with zero twist, the
    failure is counted and logged, and the next tick plans again."""
    from types import SimpleNamespace

    from ruckig import RuckigError

    from kssf_qp.controllers.safety.references import EEReferences

    refs = EEReferences(["arm"], CFG, DT)
    T_a = _pose(np.eye(3), [0.4, 0.1, 0.5])
    kin = SimpleNamespace(ee_pose=lambda arm: T_a, ee_jacobian=lambda arm: np.zeros((6, 7)))
    target = {"arm": EETarget(_pose(np.eye(3), [0.45, 0.12, 0.55]))}
    otg = refs._otg["arm"]
    real = otg._otg

    class Failing:
        def update(self, inp, out):
            raise RuckigError("injected")

    otg._otg = Failing()
    with caplog.at_level("WARNING", logger="kssf_qp.recovery"):
        r = refs.compute(kin, target, {"arm": 0.5}, np.zeros(7))
    assert not r.ok and refs.generator_failures == 1
    np.testing.assert_array_equal(r.pose["arm"], T_a)
    np.testing.assert_array_equal(r.twist["arm"], np.zeros(6))
    assert "trajectory generator failed for arm arm" in caplog.text
    otg._otg = real
    r = refs.compute(kin, target, {"arm": 0.5}, np.zeros(7))
    assert r.ok and refs.generator_failures == 1
