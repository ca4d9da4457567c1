"""The frozen robot's escape speed of a point: the joint-box maximum of its velocity along a
direction, against finite differences of the point's motion and a linear program."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from kssf_qp.robot import RobotModel
from kssf_qp.sweep.frozen import FrozenRobot


@pytest.fixture(scope="module", params=["panda", "baxter"])
def frozen(request):
    robot = RobotModel.from_name(request.param)
    rng = np.random.default_rng(7)
    q0 = pin.randomConfiguration(robot.pin_model)
    return robot, q0, FrozenRobot(robot, q0), rng


def _point_motion(robot, q, joint, p_local, qdot, eps=1e-6):
    """Finite-difference velocity of a point rigid with ``joint`` (central difference)."""
    model, data = robot.pin_model, robot.pin_model.createData()

    def at(x):
        pin.forwardKinematics(model, data, x)
        return data.oMi[joint].act(p_local)

    return (at(pin.integrate(model, q, eps * qdot)) - at(pin.integrate(model, q, -eps * qdot))
            ) / (2 * eps)


def test_escape_speed_is_the_joint_box_maximum(frozen):
    robot, q0, fr, rng = frozen
    model, data = robot.pin_model, robot.pin_model.createData()
    pin.forwardKinematics(model, data, q0)
    qmax = np.asarray(robot.qdot_max, dtype=float)
    for link in fr.links:
        j = fr._joint_of[link]
        point = fr.surface_point(link, rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        e = fr.escape_speed(link, point, 2.5 * u)  # any length: the line's direction
        p_local = data.oMi[j].actInv(point)
        # the point's speed along u per joint, from finite differences of its motion
        c = np.array([u @ _point_motion(robot, q0, j, p_local, np.eye(robot.n)[k])
                      for k in range(robot.n)])
        lp = linprog(-c, bounds=list(zip(-qmax, qmax, strict=True)), method="highs")
        assert lp.status == 0
        assert e == pytest.approx(-lp.fun, rel=1e-6, abs=1e-9), link
        # the maximiser moves the point that fast along u (not only on paper)
        qd = np.sign(c) * qmax
        assert u @ _point_motion(robot, q0, j, p_local, qd) == pytest.approx(e, rel=1e-6)
        assert fr.escape_speed(link, point, -u) == pytest.approx(e)  # either way along it


def test_escape_speed_of_a_base_side_point_is_small():
    """Panda link 1 turns only about its own vertical axis: a point on it moves along z at
    no speed, and sideways at most joint 1's speed times its distance from the axis."""
    robot = RobotModel.from_name("panda")
    fr = FrozenRobot(robot, robot.q_neutral)
    link = fr.links[0]
    p = np.array([0.05, 0.0, 0.25])
    assert fr.escape_speed(link, p, [0, 0, 1]) == pytest.approx(0.0, abs=1e-12)
    assert fr.escape_speed(link, p, [0, 1, 0]) == pytest.approx(0.05 * robot.qdot_max[0])
