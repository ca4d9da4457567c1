"""EE reference trajectories: waypoints reached, twist = derivative of the pose."""

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.sim.targets import TargetTrajectory, Waypoint, min_jerk


def _pose(rng):
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.normal(size=3))
    T[:3, 3] = rng.normal(size=3)
    return T


def test_min_jerk_endpoints_and_derivative():
    for tau in np.linspace(0.01, 0.99, 25):
        h = 1e-6
        s, ds = min_jerk(tau)
        fd = (min_jerk(tau + h)[0] - min_jerk(tau - h)[0]) / (2 * h)
        assert abs(ds - fd) < 1e-6, tau
        assert 0 < s < 1
    assert min_jerk(0.0) == (0.0, 0.0)
    assert min_jerk(1.0) == (1.0, 0.0)


@pytest.mark.parametrize("seed", range(5))
def test_twist_matches_finite_difference_of_pose(seed):
    rng = np.random.default_rng(seed)
    traj = TargetTrajectory([Waypoint(0.0, _pose(rng)), Waypoint(1.5, _pose(rng)),
                             Waypoint(2.5, _pose(rng))])
    h = 1e-6
    for t in rng.uniform(0.01, 2.49, size=10):
        if abs(t - 1.5) < 1e-3:
            continue
        a, b, c = traj(t - h), traj(t), traj(t + h)
        v_fd = (c.pose[:3, 3] - a.pose[:3, 3]) / (2 * h)
        # world angular velocity: log(R(t+h) R(t-h)^T) / 2h
        w_fd = pin.log3(c.pose[:3, :3] @ a.pose[:3, :3].T) / (2 * h)
        np.testing.assert_allclose(b.twist[:3], v_fd, atol=1e-5, err_msg=f"seed={seed} t={t}")
        np.testing.assert_allclose(b.twist[3:], w_fd, atol=1e-5, err_msg=f"seed={seed} t={t}")


def test_waypoints_reached_and_held():
    rng = np.random.default_rng(7)
    T0, T1 = _pose(rng), _pose(rng)
    traj = TargetTrajectory([Waypoint(0.0, T0), Waypoint(1.0, T1)])
    np.testing.assert_allclose(traj(0.0).pose, T0, atol=1e-12)
    np.testing.assert_allclose(traj(1.0).pose, T1, atol=1e-12)
    np.testing.assert_allclose(traj(5.0).pose, T1, atol=1e-12)
    assert np.all(traj(5.0).twist == 0)
    np.testing.assert_allclose(traj(-1.0).pose, T0, atol=1e-12)
