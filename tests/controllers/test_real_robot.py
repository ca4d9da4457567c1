"""The controllers on the real robot layer (robots/baxter.yaml) and the real FieldBank:
hqp == eq. 13 with limits far away; SF and m consistent with the evasion result."""


import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.factory import build_controller
from kssf_qp.controllers.limits import Box
from kssf_qp.controllers.pose_error import pose_error


def _box(name, p, v, kind="human"):
    from kssf_qp.field import SafetyField
    from kssf_qp.world import SourceState

    T = np.eye(4)
    T[:3, 3] = p
    return SourceState(name, kind, SafetyField.box(np.array([0.2, 0.3, 0.4]), 2.75), T,
                       np.asarray(v, float), np.zeros(3), True)


@pytest.mark.parametrize("delta", [None, "fractional"])
def test_hqp_equals_eq13_on_real_baxter(baxter, delta):
    robot = baxter
    rng = np.random.default_rng(5)
    q = robot.q_neutral + rng.uniform(-0.2, 0.2, robot.n)
    qdot = rng.uniform(-0.2, 0.2, robot.n)
    kin = robot.kinematics(q, qdot)
    sources = [_box("h", (0.9, 0.1, 0.3), (-0.2, 0, 0)), _box("o", (0.6, -0.5, 0.0), (0, 0, 0),
                                                              "obstacle")]
    targets = {a: EETarget(kin.ee_pose(a) @ pin.SE3(pin.exp3(rng.normal(size=3) * 0.05),
                                                    rng.normal(size=3) * 0.02).homogeneous)
               for a in ("left", "right")}
    common = {"evasion": {"k_v": 0.05}, "recovery": {"enabled": False},
              "failsafe": {"max_tick_s": 1e6}}
    probe = build_controller("pinv", robot, {**common, "relaxation": {"enabled": False}})
    sf = probe.step(ControlInput(0.0, kin, targets, sources)).sf
    assert min(sf.values()) > 0
    relax = {"enabled": False}
    if delta:
        relax = {"enabled": True, "delta": float(sf["left"]) / 1.1, "eps": 0.5}  # m_left = 0.4
    pc = build_controller("pinv", robot, {**common, "relaxation": relax})
    hc = build_controller("hqp", robot, {**common, "relaxation": relax, "regularization": 0.0,
                                         "eps_abs": 1e-10,
                                         "levels": [[{"type": "ee_pose"}],
                                                    [{"type": "repulsion_joint"}]]})
    far = np.full(robot.n, 1e4)
    hc.bounds = lambda q_: Box(-far, far)  # limits far away
    inp = ControlInput(0.0, kin, targets, sources)
    op, oh = pc.step(inp), hc.step(inp)
    assert not op.stopped and not oh.stopped, (op.reason, oh.reason)
    if delta:
        assert op.m["left"] == pytest.approx(0.4)
    np.testing.assert_allclose(oh.qdot, op.qdot, atol=1e-6)
    # and pinv is eq. 13 written out
    ev = pc.evasion.compute(kin, sources)
    J = np.vstack([kin.ee_jacobian(a) for a in ("left", "right")])
    v = np.concatenate([10.0 * pose_error(targets[a].pose, kin.ee_pose(a)).error
                        for a in ("left", "right")])
    M = np.diag(np.repeat([op.m["left"], op.m["right"]], 6))
    Jp = np.linalg.pinv(J)
    np.testing.assert_allclose(op.qdot, Jp @ M @ v + (np.eye(robot.n) - Jp @ M @ J) @ ev.qdot0,
                               atol=1e-9)
    # SF is the sum of |dp0| over each arm's control points
    for arm in robot.arms:
        np.testing.assert_allclose(op.sf[arm.name],
                                   np.linalg.norm(op.dp0[arm.control_point_idx], axis=1).sum(),
                                   rtol=1e-12)
