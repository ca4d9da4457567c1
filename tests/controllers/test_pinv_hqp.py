"""pinv (eq. 13) and hqp: the equivalence check, strict priority, m = 0, limits, backends."""

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.config import (
    EvasionConfig,
    HqpConfig,
    PinvConfig,
    RecoveryConfig,
    RelaxationConfig,
    TaskSpec,
)
from kssf_qp.controllers.hqp import HqpController
from kssf_qp.controllers.pinv import PinvController
from kssf_qp.controllers.pose_error import pose_error

from .fakes import (
    FakeBank,
    PointField,
    baxter,
    box_points,
    box_source,
    no_constraints,
    panda,
)

NO_RECOVERY = RecoveryConfig(enabled=False)
EV = EvasionConfig(k_v=0.3)


def _link_field(name):
    return PointField(box_points((0.08, 0.08, 0.25), n=3), 2.0)


def _scene(seed, far_limits=True):
    rng = np.random.default_rng(seed)
    robot = baxter(_link_field)
    if far_limits:
        robot.q_min = robot.q_min - 1e3
        robot.q_max = robot.q_max + 1e3
        robot.qdot_max = np.full(robot.n, 1e4)
    q = robot.q_neutral + rng.uniform(-0.3, 0.3, robot.n)
    qdot = rng.uniform(-0.3, 0.3, robot.n)
    kin = robot.kinematics(q, qdot)
    T = pin.SE3(pin.exp3(rng.normal(size=3)), np.array([0.7, 0.0, 0.3])).homogeneous
    src = box_source("box", T, kind="human", v_o=rng.normal(size=3) * 0.2)
    targets = {}
    for a in ("left", "right"):
        Td = kin.ee_pose(a) @ pin.SE3(pin.exp3(rng.normal(size=3) * 0.1),
                                      rng.normal(size=3) * 0.03).homogeneous
        targets[a] = EETarget(Td, rng.normal(size=6) * 0.05)
    return robot, kin, q, [src], targets


def _eq13(robot, kin, targets, qdot0, m, gain):
    J = np.vstack([kin.ee_jacobian(a) for a in ("left", "right")])
    v = np.concatenate([targets[a].twist + gain * pose_error(targets[a].pose,
                                                             kin.ee_pose(a)).error
                        for a in ("left", "right")])
    M = np.diag(np.repeat([m["left"], m["right"]], 6))
    Jp = np.linalg.pinv(J)
    return Jp @ M @ v + (np.eye(robot.n) - Jp @ M @ J) @ qdot0


@pytest.mark.parametrize("mode", ["m1", "fractional", "m0"])
def test_hqp_equals_eq13_with_limits_far(mode):
    for seed in range(3):
        robot, kin, q, sources, targets = _scene(seed)
        relax = RelaxationConfig(enabled=False)
        if mode != "m1":
            probe = PinvController(robot, PinvConfig(evasion=EV, recovery=NO_RECOVERY,
                                                     relaxation=relax), bank_factory=FakeBank)
            sf = probe.step(ControlInput(0.0, kin, targets, sources, q=q)).sf
            # Delta so that m_left = 0.3 (fractional) or 0 (m0); m_right follows from SF
            eps = 0.5
            if mode == "fractional":
                delta = sf["left"] / (1 + eps - 0.3 * 2 * eps)
            else:
                delta = 0.5 * min(sf.values()) / (1 + eps)
            relax = RelaxationConfig(True, delta, eps)
        pc = PinvController(robot, PinvConfig(evasion=EV, recovery=NO_RECOVERY, relaxation=relax),
                            bank_factory=FakeBank)
        hc = HqpController(robot, HqpConfig(constraints=no_constraints(),
            evasion=EV, recovery=NO_RECOVERY, relaxation=relax, eps_abs=1e-11, regularization=0.0,
            levels=((TaskSpec("ee_pose"),), (TaskSpec("repulsion_joint"),))),
            bank_factory=FakeBank)
        inp = ControlInput(0.0, kin, targets, sources, q=q)
        op, oh = pc.step(inp), hc.step(inp)
        assert not op.stopped and not oh.stopped, (op.reason, oh.reason)
        assert op.m == oh.m
        if mode == "fractional":
            assert op.m["left"] == pytest.approx(0.3)
        if mode == "m0":
            assert op.m == {"left": 0.0, "right": 0.0}
        qdot0 = pc.evasion.compute(kin, sources).qdot0
        expect = _eq13(robot, kin, targets, qdot0, op.m, 10.0)
        np.testing.assert_allclose(op.qdot, expect, atol=1e-9, err_msg=f"seed {seed}")
        np.testing.assert_allclose(oh.qdot, op.qdot, atol=1e-6, err_msg=f"seed {seed}")
        if mode == "m0":
            np.testing.assert_allclose(oh.qdot, qdot0, atol=1e-6)


def _panda_priority(levels, seed, backend="proxsuite"):
    rng = np.random.default_rng(seed)
    robot = panda()
    q = np.clip(robot.q_neutral + rng.uniform(-0.8, 0.8, 7), robot.q_min + 0.02,
                robot.q_max - 0.02)
    kin = robot.kinematics(q)
    # a far target makes the EE task infeasible under the velocity bounds
    Td = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-0.8, 0.8, 3)).homogeneous
    src = box_source("b", pin.SE3(np.eye(3), np.array([0.4, 0.2, 0.5])).homogeneous, gamma=3.0)
    cfg = HqpConfig(constraints=no_constraints(), levels=levels, recovery=NO_RECOVERY,
                    relaxation=RelaxationConfig(False),
                    evasion=EvasionConfig(k_v=0.3), eps_abs=1e-10, backend=backend)
    c = HqpController(robot, cfg, bank_factory=FakeBank)
    out = c.step(ControlInput(0.0, kin, {"arm": EETarget(Td)}, [src], q=q))
    assert not out.stopped, out.reason
    return out, c, kin


def _baxter_priority(levels, seed):
    rng = np.random.default_rng(seed)
    robot = baxter(None)
    q = np.clip(robot.q_neutral + rng.uniform(-0.8, 0.8, 14), robot.q_min + 0.02,
                robot.q_max - 0.02)
    kin = robot.kinematics(q)
    # far targets: the EE tasks are infeasible under the velocity bounds
    targets = {a: EETarget(pin.SE3(pin.exp3(rng.normal(size=3)),
                                   rng.uniform(-1.5, 1.5, 3)).homogeneous)
               for a in ("left", "right")}
    cfg = HqpConfig(constraints=no_constraints(), levels=levels, recovery=NO_RECOVERY,
                    relaxation=RelaxationConfig(False),
                    eps_abs=1e-10, max_iter=5000)
    c = HqpController(robot, cfg, bank_factory=FakeBank)
    out = c.step(ControlInput(0.0, kin, targets, [], q=q))
    assert not out.stopped, (seed, out.reason)
    return out, c, kin, q


def test_strict_priority_lower_levels_do_not_change_higher_residuals():
    """Levels [EE left], [EE right], [posture]: adding a lower level leaves every higher
    level's task values (unique at the optimum) unchanged, with the bounds active."""
    left = (TaskSpec("ee_pose", arms=("left",)),)
    right = (TaskSpec("ee_pose", arms=("right",)),)
    post = (TaskSpec("posture", gain=5.0),)
    changed = active = 0
    for seed in range(8):
        o1, c1, kin, q = _baxter_priority((left,), seed)
        o2, _, _, _ = _baxter_priority((left, right), seed)
        o3, _, _, _ = _baxter_priority((left, right, post), seed)
        JL, JR = kin.ee_jacobian("left"), kin.ee_jacobian("right")
        np.testing.assert_allclose(JL @ o2.qdot, JL @ o1.qdot, atol=1e-6, err_msg=f"seed {seed}")
        np.testing.assert_allclose(JL @ o3.qdot, JL @ o1.qdot, atol=1e-6, err_msg=f"seed {seed}")
        np.testing.assert_allclose(JR @ o3.qdot, JR @ o2.qdot, atol=1e-6, err_msg=f"seed {seed}")
        changed += int(np.linalg.norm(o3.qdot - o2.qdot) > 1e-3)
        changed += int(np.linalg.norm(o2.qdot - o1.qdot) > 1e-3)
        box = c1.bounds(q)
        active += int(np.any(np.isclose(o1.qdot, box.lower) | np.isclose(o1.qdot, box.upper)))
    assert changed >= 8 and active >= 4, (changed, active)  # the check is not vacuous


def test_qpsolvers_osqp_agrees_with_proxsuite():
    ee = (TaskSpec("ee_pose"),)
    rep = (TaskSpec("repulsion_joint"), TaskSpec("posture", weight=0.1))
    for seed in range(3):
        a, _, _ = _panda_priority((ee, rep), seed)
        b, _, _ = _panda_priority((ee, rep), seed, backend="qpsolvers-osqp")
        np.testing.assert_allclose(b.qdot, a.qdot, atol=2e-4, err_msg=f"seed {seed}")


def test_bounds_hold_and_m0_only_evades_under_limits():
    """m = 0 (eq. 13: J qdot = J qdot0, the EE task dropped): with the evasive velocity
    qdot0 far outside the box, the command stays in the box and its EE motion is the
    box-limited one closest to J qdot0 (checked against scipy's bounded least squares);
    with qdot0 inside the box, the command is eq. 13's qdot0 up to the posture term."""
    from scipy.optimize import lsq_linear

    robot, kin, q, sources, targets = _scene(5, far_limits=False)
    relax = RelaxationConfig(True, 1e-6, 0.5)  # m = 0 everywhere
    for k_v, active in ((50.0, True), (1e-4, False)):
        hc = HqpController(robot, HqpConfig(constraints=no_constraints(),
                                            evasion=EvasionConfig(k_v=k_v), recovery=NO_RECOVERY,
                                            relaxation=relax), bank_factory=FakeBank)
        out = hc.step(ControlInput(0.0, kin, targets, sources, q=q))
        assert not out.stopped, out.reason
        assert out.m == {"left": 0.0, "right": 0.0}
        box = hc.bounds(q)
        assert np.all(out.qdot >= box.lower) and np.all(out.qdot <= box.upper)
        qdot0 = hc.evasion.compute(kin, sources).qdot0
        J = np.vstack([kin.ee_jacobian(a) for a in ("left", "right")])
        in_box = np.all((qdot0 >= box.lower) & (qdot0 <= box.upper))
        assert in_box != active, (k_v, qdot0)  # each case is what it claims
        if active:
            ref = lsq_linear(J, J @ qdot0, bounds=(box.lower, box.upper), tol=1e-12,
                             lsmr_tol="auto", max_iter=10_000)
            got = np.sum((J @ out.qdot - J @ qdot0) ** 2)
            assert got <= 2 * ref.cost * (1 + 1e-7) + 1e-9, (got, 2 * ref.cost)
            v, v0 = J @ out.qdot, J @ qdot0  # it does evade: the EE moves the evasion's way
            assert v @ v0 > 0.5 * np.linalg.norm(v) * np.linalg.norm(v0), (v, v0)
        else:
            posture = robot.q_neutral - q  # gain 1, weight 0.01 on the level below
            Jp = np.linalg.pinv(J)
            t = (qdot0 + 0.01 * posture) / 1.01
            expect = qdot0 + (np.eye(robot.n) - Jp @ J) @ (t - qdot0)
            np.testing.assert_allclose(out.qdot, expect, atol=1e-6)
