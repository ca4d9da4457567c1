"""Robot models: reduction, limits, centres of mass vs the URDF XML, self-collision sets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.robot import RobotModel

from .conftest import BAXTER_YAML, PANDA_YAML, urdf_inertials, urdf_joint_limits

BAXTER_JOINTS = [
    f"{s}_{j}" for s in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
]


def test_baxter_is_reduced_to_the_14_arm_joints(baxter):
    assert baxter.n == 14
    assert list(baxter.joint_names) == BAXTER_JOINTS
    assert [a.name for a in baxter.arms] == ["left", "right"]
    np.testing.assert_array_equal(baxter.arms[0].joint_idx, np.arange(7))
    np.testing.assert_array_equal(baxter.arms[1].joint_idx, np.arange(7, 14))
    assert len(baxter.control_points) == 14 and len(baxter.link_sources) == 14


def test_panda_locked_fingers_sit_at_their_yaml_value(panda):
    """The reduced model's finger frame is where the full model puts it with fingers at 0.02."""
    full = panda.full_model
    fd = full.createData()
    q_full = pin.neutral(full)
    q_full[: panda.n] = panda.q_neutral  # the seven arm joints come first in the URDF
    for name in ("panda_finger_joint1", "panda_finger_joint2"):
        q_full[full.joints[full.getJointId(name)].idx_q] = 0.02
    pin.framesForwardKinematics(full, fd, q_full)
    rd = panda.pin_model.createData()
    pin.framesForwardKinematics(panda.pin_model, rd, panda.q_neutral)
    for frame in ("panda_leftfinger", "panda_rightfinger"):
        a = fd.oMf[full.getFrameId(frame)].homogeneous
        b = rd.oMf[panda.pin_model.getFrameId(frame)].homogeneous
        np.testing.assert_allclose(a, b, atol=1e-12)
    # and they are open: 2 x 0.02 m apart
    d = (
        rd.oMf[panda.pin_model.getFrameId("panda_leftfinger")].translation
        - rd.oMf[panda.pin_model.getFrameId("panda_rightfinger")].translation
    )
    assert abs(np.linalg.norm(d) - 0.04) < 1e-9


def test_limits_come_from_the_urdf(robot):
    lim = urdf_joint_limits(robot.urdf_path)
    for i, jn in enumerate(robot.joint_names):
        lo, hi, vel = lim[jn]
        assert robot.q_min[i] == pytest.approx(lo)
        assert robot.q_max[i] == pytest.approx(hi)
        assert robot.qdot_max[i] == pytest.approx(vel)
    assert np.all(robot.q_min <= robot.q_neutral) and np.all(robot.q_neutral <= robot.q_max)


def test_limit_overrides_apply():
    r = RobotModel.from_yaml(
        PANDA_YAML,
        {"limits": {"q_min": {"panda_joint2": -1.0}, "qdot_max": {"panda_joint7": 0.5}}},
        build_fields=False,
    )
    assert r.q_min[1] == -1.0 and r.qdot_max[6] == 0.5
    lim = urdf_joint_limits(r.urdf_path)
    assert r.q_max[1] == pytest.approx(lim["panda_joint2"][1])  # untouched


def test_control_points_are_urdf_link_coms(robot):
    """Default control points: each moving link's <inertial> origin (parsed from the XML)."""
    inertials = urdf_inertials(robot.urdf_path)
    model = robot.pin_model
    data = model.createData()
    rng = np.random.default_rng(11)
    q = robot.random_q(rng)
    pin.framesForwardKinematics(model, data, q)
    kin = robot.kinematics(q)
    for i, cp in enumerate(robot.control_points):
        mass, com = inertials[cp.frame_name]
        assert mass > 0
        np.testing.assert_allclose(cp.offset_l, com, atol=1e-9, err_msg=cp.name)
        expected = data.oMf[model.getFrameId(cp.frame_name)].act(com)
        np.testing.assert_allclose(kin.cp_positions[i], expected, atol=1e-9, err_msg=f"q={q}")


def test_joint_com_option_includes_rigidly_attached_links():
    """``com: joint`` on Panda link7 = mass-weighted COM of link7, link8, hand and fingers."""
    r = RobotModel.from_yaml(PANDA_YAML, {"control_points": {"com": "joint"}}, build_fields=False)
    inertials = urdf_inertials(r.urdf_path)
    model = r.pin_model
    data = model.createData()
    pin.framesForwardKinematics(model, data, r.q_neutral)
    names = ["panda_link7", "panda_link8", "panda_hand", "panda_leftfinger", "panda_rightfinger"]
    m_tot, moment = 0.0, np.zeros(3)
    for nm in names:
        m, c = inertials[nm]
        moment += m * data.oMf[model.getFrameId(nm)].act(c)
        m_tot += m
    kin = r.kinematics(r.q_neutral)
    np.testing.assert_allclose(kin.cp_positions[-1], moment / m_tot, atol=1e-9)


def test_custom_control_points():
    r = RobotModel.from_yaml(
        PANDA_YAML,
        {
            "control_points": {
                "points": [
                    {"link": "panda_link4"},
                    {"name": "tip", "frame": "panda_hand_tcp", "offset": [0.0, 0.0, 0.01]},
                ]
            }
        },
        build_fields=False,
    )
    assert [c.name for c in r.control_points] == ["panda_link4_com", "tip"]
    kin = r.kinematics(r.q_neutral)
    T = kin.ee_pose("arm")
    np.testing.assert_allclose(kin.cp_positions[1], T[:3, :3] @ [0, 0, 0.01] + T[:3, 3], atol=1e-12)
    np.testing.assert_array_equal(r.arms[0].control_point_idx, [0, 1])


def test_extra_control_points_add_to_the_defaults(panda):
    """``extra`` keeps the default COM points and adds the listed ones (the hand here); the
    evasion then sees them like any other point."""
    r = RobotModel.from_yaml(
        PANDA_YAML,
        {"control_points": {"extra": [
            {"name": "hand", "frame": "panda_hand_tcp", "offset": [0.0, 0.0, -0.05]},
            {"link": "panda_link5", "name": "link5_again"}]}},
        build_fields=False,
    )
    names = [c.name for c in r.control_points]
    assert names == [c.name for c in panda.control_points] + ["hand", "link5_again"]
    kin = r.kinematics(r.q_neutral)
    T = kin.ee_pose("arm")
    np.testing.assert_allclose(kin.cp_positions[-2], T[:3, :3] @ [0, 0, -0.05] + T[:3, 3],
                               atol=1e-12)
    i5 = names.index("panda_link5_com")
    np.testing.assert_allclose(kin.cp_positions[-1], kin.cp_positions[i5], atol=1e-12)
    np.testing.assert_array_equal(r.arms[0].control_point_idx, np.arange(len(names)))
    with pytest.raises(ConfigError, match="duplicate"):
        RobotModel.from_yaml(PANDA_YAML, {"control_points": {"extra": [
            {"link": "panda_link5"}]}}, build_fields=False)


def test_self_collision_sets(baxter, panda):
    left = [i for i, s in enumerate(baxter.link_sources) if s.arm == "left"]
    right = [i for i, s in enumerate(baxter.link_sources) if s.arm == "right"]
    assert baxter.self_collision == {"left": right, "right": left}
    assert panda.self_collision == {"arm": []}


def test_self_collision_by_link_names():
    r = RobotModel.from_yaml(
        BAXTER_YAML,
        {
            "self_collision": {
                "acting": {"left": ["right_wrist", "right_lower_forearm"], "right": []}
            }
        },
        build_fields=False,
    )
    names = [s.name for s in r.link_sources]
    assert r.self_collision["left"] == sorted(
        [names.index("right_wrist"), names.index("right_lower_forearm")]
    )
    assert r.self_collision["right"] == []


def test_link_sources_cover_the_moving_links_and_merge_the_hand(panda, baxter):
    assert [s.name for s in panda.link_sources] == [f"panda_link{i}" for i in range(1, 8)]
    assert panda.link_sources[-1].geometry_names[0] == "panda_link7_0"
    assert any(g.startswith("panda_hand") for g in panda.link_sources[-1].geometry_names)
    wrist = baxter.link_sources[6]
    assert wrist.name == "left_wrist"
    assert any(g.startswith("left_gripper_base_link") for g in wrist.geometry_names)
