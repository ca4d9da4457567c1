"""Rigid motions: exact twists vs finite differences of the poses, timing, config."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kssf_qp.errors import ConfigError
from kssf_qp.world.motion import (
    ConstantTwist,
    LinearTrapezoid,
    Static,
    Waypoints,
    motion_from_config,
)

from .helpers import fd_twist, is_rotation, random_pose, rotvec


def _check_twist(motion, times, tol=1e-6, msg=""):
    for t in times:
        s = motion.sample(t)
        assert is_rotation(s.T_wl[:3, :3]), msg
        v_fd, w_fd = fd_twist(lambda tt: motion.sample(tt).T_wl, float(t))
        np.testing.assert_allclose(s.v_o, v_fd, atol=tol, err_msg=f"{msg} t={t} v_o")
        np.testing.assert_allclose(s.omega, w_fd, atol=tol, err_msg=f"{msg} t={t} omega")


@pytest.mark.parametrize("seed", range(3))
def test_constant_twist_vs_fd(seed):
    rng = np.random.default_rng(seed)
    m = ConstantTwist(random_pose(rng), rng.normal(size=3), rng.normal(size=3), t0=0.3)
    _check_twist(m, rng.uniform(-1, 3, 10), msg=f"seed={seed}")
    np.testing.assert_allclose(m.sample(0.3).T_wl, m.T0, atol=1e-14)


@pytest.mark.parametrize("seed", range(3))
def test_linear_trapezoid_vs_fd_and_goal(seed):
    rng = np.random.default_rng(seed)
    T0 = random_pose(rng)
    goal = T0[:3, 3] + rng.uniform(-0.8, 0.8, 3)
    m = LinearTrapezoid(T0, v_max=0.6, a_max=1.5, t_start=0.5, p_goal=goal)
    msg = f"seed={seed} goal={goal}"
    _check_twist(m, rng.uniform(0.0, m.t_end + 0.5, 15), tol=2e-5, msg=msg)
    np.testing.assert_allclose(m.sample(0.0).T_wl, T0, atol=1e-14)
    np.testing.assert_allclose(m.sample(m.t_end).T_wl[:3, 3], goal, atol=1e-12, err_msg=msg)
    np.testing.assert_allclose(m.sample(m.t_end + 3).T_wl[:3, 3], goal, atol=1e-12)
    speeds = [np.linalg.norm(m.sample(t).v_o) for t in np.linspace(0, m.t_end + 1, 500)]
    assert max(speeds) <= 0.6 + 1e-12, msg
    # orientation constant, omega zero
    for t in np.linspace(0, m.t_end, 7):
        np.testing.assert_array_equal(m.sample(t).T_wl[:3, :3], T0[:3, :3])
        np.testing.assert_array_equal(m.sample(t).omega, 0.0)


def test_linear_trapezoid_direction_distance_equals_goal_form():
    T0 = np.eye(4)
    a = LinearTrapezoid(T0, 0.5, 1.0, p_goal=[0.0, 0.3, 0.4])
    b = LinearTrapezoid(T0, 0.5, 1.0, direction=[0.0, 3.0, 4.0], distance=0.5)
    for t in np.linspace(0, 2, 9):
        np.testing.assert_allclose(a.sample(t).T_wl, b.sample(t).T_wl, atol=1e-14)
        np.testing.assert_allclose(a.sample(t).v_o, b.sample(t).v_o, atol=1e-14)


def test_experiment2_style_approach_has_trapezoidal_speed():
    # virtual forearm: 0.6 m towards the robot, v_max 0.5 m/s, a_max 1 m/s^2 (trapezoid)
    m = LinearTrapezoid(np.eye(4), 0.5, 1.0, t_start=1.0, direction=[-1, 0, 0], distance=0.6)
    assert m.profile.t_flat > 0
    assert m.sample(1.0 + m.profile.t_acc + 0.5 * m.profile.t_flat).v_o == pytest.approx(
        [-0.5, 0.0, 0.0]
    )
    assert np.linalg.norm(m.sample(0.9).v_o) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_waypoints_pass_through_poses_and_twist_vs_fd(seed):
    rng = np.random.default_rng(seed)
    poses = [random_pose(rng)]
    for _ in range(3):  # rotations < pi between waypoints
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(rng.uniform(-1, 1, 3)).as_matrix() @ poses[-1][:3, :3]
        T[:3, 3] = poses[-1][:3, 3] + rng.uniform(-0.5, 0.5, 3)
        poses.append(T)
    times = np.cumsum(rng.uniform(0.5, 1.5, 4))
    m = Waypoints(poses, times, accel_fraction=0.3)
    for T, t in zip(poses, times, strict=True):
        np.testing.assert_allclose(m.sample(t).T_wl, T, atol=1e-12, err_msg=f"seed={seed} t={t}")
        assert np.linalg.norm(m.sample(t).v_o) < 1e-12  # rest at every waypoint
    np.testing.assert_allclose(m.sample(times[0] - 1).T_wl, poses[0], atol=1e-14)
    np.testing.assert_allclose(m.sample(times[-1] + 1).T_wl, poses[-1], atol=1e-14)
    _check_twist(m, rng.uniform(times[0], times[-1], 15), tol=2e-5, msg=f"seed={seed}")


def test_waypoints_rotation_about_fixed_axis():
    R1 = Rotation.from_rotvec([0, 0, 1.2]).as_matrix()
    T1 = np.eye(4)
    T1[:3, :3] = R1
    m = Waypoints([np.eye(4), T1], [0.0, 1.0])
    angle = rotvec(m.sample(0.5).T_wl[:3, :3])
    np.testing.assert_allclose(angle, [0, 0, 0.6], atol=1e-12)


def test_waypoints_reject_half_turn():
    T1 = np.eye(4)
    T1[:3, :3] = Rotation.from_rotvec([0, 0, np.pi]).as_matrix()
    with pytest.raises(ConfigError, match="insert an intermediate waypoint"):
        Waypoints([np.eye(4), T1], [0.0, 1.0])


def test_static_is_static():
    T = random_pose(np.random.default_rng(0))
    s = Static(T).sample(12.0)
    np.testing.assert_array_equal(s.T_wl, T)
    assert not s.v_o.any() and not s.omega.any()
    with pytest.raises(ValueError):
        s.T_wl[0, 0] = 2.0  # read-only


@pytest.mark.parametrize(
    "bad, where",
    [
        (np.zeros((4, 4)), "T_wl"),
        (np.eye(3), "T_wl"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "T_wl"),
        (np.full((4, 4), np.nan), "T_wl"),
    ],
)
def test_static_rejects_bad_pose(bad, where):
    with pytest.raises(ConfigError) as info:
        Static(bad)
    assert info.value.path == where


def test_linear_trapezoid_needs_exactly_one_goal_form():
    with pytest.raises(ConfigError, match=r"give a goal \(p_goal\), or both"):
        LinearTrapezoid(np.eye(4), 1.0, 1.0)
    with pytest.raises(ConfigError, match="not both"):
        LinearTrapezoid(np.eye(4), 1.0, 1.0, p_goal=[1, 0, 0], direction=[1, 0, 0], distance=1)
    with pytest.raises(ConfigError, match="non-zero"):
        LinearTrapezoid(np.eye(4), 1.0, 1.0, direction=[0, 0, 0], distance=1)


# ---- config ------------------------------------------------------------------------


def test_pose_config_uses_urdf_rpy():
    m = motion_from_config(
        {"type": "static", "pose": {"position": [1, 2, 3], "rpy": [0.1, -0.2, 0.3]}}, "m"
    )
    expected = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_matrix()  # Rz(y) Ry(p) Rx(r)
    np.testing.assert_allclose(m.sample(0).T_wl[:3, :3], expected, atol=1e-12)
    np.testing.assert_allclose(m.sample(0).T_wl[:3, 3], [1, 2, 3])


def test_config_builds_each_kind_like_the_constructor():
    lt = motion_from_config(
        {"type": "linear_trapezoid", "pose": {"position": [1, 0, 0]}, "goal": [0, 0, 0],
         "v_max": 0.5, "a_max": 1.0, "t_start": 0.2}, "m")  # fmt: skip
    T0 = np.eye(4)
    T0[0, 3] = 1.0
    ref = LinearTrapezoid(T0, 0.5, 1.0, 0.2, p_goal=[0, 0, 0])
    for t in (0.0, 0.7, 1.5, 5.0):
        np.testing.assert_allclose(lt.sample(t).T_wl, ref.sample(t).T_wl)
    ct = motion_from_config({"type": "constant_twist", "v": [1, 0, 0], "omega": [0, 0, 1]}, "m")
    np.testing.assert_allclose(ct.sample(2.0).T_wl[:3, 3], [2, 0, 0])
    wp = motion_from_config(
        {"type": "waypoints", "poses": [{}, {"position": [0, 1, 0]}], "times": [0, 2]}, "m"
    )
    np.testing.assert_allclose(wp.sample(2.0).T_wl[:3, 3], [0, 1, 0])


@pytest.mark.parametrize(
    "cfg, path, text",
    [
        ({"type": "teleport"}, "src.motion.type", "static, constant_twist"),
        ({"type": "static", "speed": 1}, "src.motion.speed", "allowed: type, pose"),
        ({"type": "static", "pose": {"xyz": [0, 0, 0]}}, "src.motion.pose.xyz", "position, rpy"),
        ({"type": "static", "pose": {"position": [0, 0]}},
         "src.motion.pose.position", "shape (3,)"),
        ({"type": "linear_trapezoid", "goal": [1, 0, 0], "v_max": -1, "a_max": 1},
         "src.motion.v_max", "must be > 0"),
        ({"type": "linear_trapezoid", "goal": [1, 0, 0], "a_max": 1},
         "src.motion.v_max", "missing"),
        ({"type": "waypoints", "poses": [{}], "times": [0, 1]}, "src.motion.poses", "2 poses"),
        ({"type": "waypoints", "poses": [{}, {}], "times": [1, 0]},
         "src.motion.times", "increasing"),
        ({"type": "constant_twist", "v": [0, 0, "x"]}, "src.motion.v", "numeric"),
        ("static", "src.motion", "mapping"),
    ],
)  # fmt: skip
def test_config_errors_name_the_key_path(cfg, path, text):
    with pytest.raises(ConfigError) as info:
        motion_from_config(cfg, "src.motion")
    assert info.value.path == path, str(info.value)
    assert text in str(info.value)
