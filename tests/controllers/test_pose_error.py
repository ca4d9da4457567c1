"""Pose error: quaternion conversion vs pinocchio, error Jacobian vs finite differences."""

import numpy as np
import pinocchio as pin

from kssf_qp.controllers.pose_error import orientation_error, pose_error, rotation_to_quaternion

from .fakes import panda


def test_quaternion_matches_pinocchio_at_all_angles():
    rng = np.random.default_rng(2)
    for k in range(300):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.pi * (1 - 1e-9) if k < 20 else rng.uniform(0, np.pi)
        R = pin.exp3(axis * angle)
        q = rotation_to_quaternion(R)
        qp = pin.Quaternion(R).coeffs()  # x, y, z, w
        ref = np.array([qp[3], qp[0], qp[1], qp[2]])
        if ref[0] < 0:
            ref = -ref
        assert min(np.abs(q - ref).max(), np.abs(q + ref).max()) < 1e-9, (axis, angle)
        np.testing.assert_allclose(np.linalg.norm(q[1:]), np.sin(angle / 2), atol=1e-9)


def test_pose_error_angle_and_sign():
    rng = np.random.default_rng(3)
    for _ in range(50):
        Td = pin.SE3.Random().homogeneous
        w = rng.normal(size=3) * 0.7
        T = Td.copy()
        T[:3, :3] = pin.exp3(-w) @ Td[:3, :3]  # R_d R^T = exp(w)
        err = pose_error(Td, T)
        np.testing.assert_allclose(err.angle_rad, np.linalg.norm(w), atol=1e-9)
        # small-angle: e_o ~ w / 2, and always along w
        np.testing.assert_allclose(err.error[3:], np.sin(np.linalg.norm(w) / 2) * w
                                   / np.linalg.norm(w), atol=1e-9, err_msg=str(w))


def test_error_derivative_matches_jacobian_at_target():
    """d e / dt = -diag(I, I/2) J qdot at e = 0 (central finite differences)."""
    robot = panda(with_cps=False)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = robot.q_neutral + rng.uniform(-0.4, 0.4, 7)
        kin = robot.kinematics(q)
        Td = kin.ee_pose("arm").copy()
        J = kin.ee_jacobian("arm")
        dq = rng.normal(size=7)
        h = 1e-6
        ep = pose_error(Td, robot.kinematics(q + h * dq).ee_pose("arm")).error
        em = pose_error(Td, robot.kinematics(q - h * dq).ee_pose("arm")).error
        fd = (ep - em) / (2 * h)
        expect = -np.concatenate([J[:3] @ dq, 0.5 * J[3:] @ dq])
        np.testing.assert_allclose(fd, expect, atol=1e-6, err_msg=str(q))


def test_orientation_error_zero_at_target():
    R = pin.exp3(np.array([0.3, -1.0, 2.0]))
    np.testing.assert_allclose(orientation_error(R, R), 0.0, atol=1e-15)
