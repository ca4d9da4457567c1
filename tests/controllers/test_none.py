"""The ``none`` CLIK baseline converges to a reachable pose and matches J^+ v."""

import numpy as np
import pinocchio as pin

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.config import FailSafeConfig, NoneConfig
from kssf_qp.controllers.none import NoneController
from kssf_qp.controllers.pose_error import pose_error

from .fakes import panda


def test_none_converges_to_reachable_pose():
    robot = panda(with_cps=False)
    rng = np.random.default_rng(1)
    q_goal = robot.q_neutral + rng.uniform(-0.3, 0.3, 7)
    T_goal = robot.kinematics(q_goal).ee_pose("arm").copy()
    cfg = NoneConfig(period_s=0.004, failsafe=FailSafeConfig(max_tick_s=1e6))
    ctrl = NoneController(robot, cfg)
    q = robot.q_neutral.copy()
    ctrl.reset(q)
    for k in range(1500):
        kin = robot.kinematics(q)
        out = ctrl.step(ControlInput(t=k * 0.004, kin=kin, targets={"arm": EETarget(T_goal)},
                                     sources=[]))
        assert not out.stopped, out.reason
        q = q + 0.004 * out.qdot
    err = pose_error(T_goal, robot.kinematics(q).ee_pose("arm"))
    assert err.position_m < 1e-6 and err.angle_rad < 1e-6, (q_goal, err)


def test_none_is_pinv_of_clik_velocity():
    robot = panda(with_cps=False)
    q = robot.q_neutral + 0.1
    kin = robot.kinematics(q)
    T_d = kin.ee_pose("arm") @ pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.05])),
                                      np.array([0.02, 0.01, -0.03])).homogeneous
    tw = np.array([0.01, 0.0, 0.02, 0.0, 0.1, 0.0])
    ctrl = NoneController(robot, NoneConfig(ee_gain=(3.0,) * 6))
    ctrl.reset(q)
    out = ctrl.step(ControlInput(t=0.0, kin=kin, targets={"arm": EETarget(T_d, tw)}, sources=[]))
    J = kin.ee_jacobian("arm")
    e = pose_error(T_d, kin.ee_pose("arm")).error
    expect = np.linalg.lstsq(J, tw + 3.0 * e, rcond=None)[0]
    np.testing.assert_allclose(out.qdot, expect, atol=1e-9)
    np.testing.assert_allclose(J @ out.qdot, tw + 3.0 * e, atol=1e-9)
