"""Robot files for any URDF: paths relative to the robot file, package:// meshes through
``package_dirs``, continuous joints, and the one-line errors naming the file and key."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import trimesh
import yaml

from kssf_qp import data
from kssf_qp.errors import ConfigError
from kssf_qp.robot import RobotModel
from kssf_qp.robot.urdf import CONTINUOUS_LIMIT

_INERTIAL = ('<inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="0.01" '
             'iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')


def _urdf(mesh1: str, mesh2: str, j1_type: str = "continuous") -> str:
    """A 2-joint arm: j1 (``j1_type``, about z) carries l1 with ``mesh1``, j2 (revolute
    about y) carries l2 with ``mesh2``, and a fixed tool frame."""
    link = ('<link name="{n}">' + _INERTIAL + '<visual><geometry><mesh filename="{m}"/>'
            '</geometry></visual><collision><geometry><mesh filename="{m}"/></geometry>'
            '</collision></link>')
    limit = '<limit effort="1" velocity="2"/>' if j1_type == "continuous" else (
        '<limit effort="1" velocity="2" lower="-1" upper="1"/>')
    return f"""<robot name="two">
 <link name="base"/>
 {link.format(n="l1", m=mesh1)}
 {link.format(n="l2", m=mesh2)}
 <link name="tool"/>
 <joint name="j1" type="{j1_type}"><parent link="base"/><child link="l1"/>
  <axis xyz="0 0 1"/>{limit}</joint>
 <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
  <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
  <limit effort="1" velocity="2" lower="-2" upper="2"/></joint>
 <joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool"/>
  <origin xyz="0 0 0.3"/></joint>
</robot>"""


_ROBOT = """name: two
urdf: {urdf}
{extra}controlled_joints: [j1, j2]
arms:
  arm: {{joints: [j1, j2], ee_frame: tool}}
"""


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """robots/two.yaml -> robots/urdf/two.urdf; l1's mesh through package://mypkg (a
    package in robots/pkgs), l2's mesh next to the URDF. The cwd is elsewhere."""
    robots = tmp_path / "robots"
    (robots / "urdf" / "meshes").mkdir(parents=True)
    (robots / "pkgs" / "mypkg" / "meshes").mkdir(parents=True)
    box = trimesh.creation.box(extents=(0.05, 0.05, 0.3))
    box.export(robots / "pkgs" / "mypkg" / "meshes" / "l1.stl")
    box.export(robots / "urdf" / "meshes" / "l2.stl")
    (robots / "urdf" / "two.urdf").write_text(
        _urdf("package://mypkg/meshes/l1.stl", "meshes/l2.stl"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    return robots


def _write_robot(robots, urdf="urdf/two.urdf", extra="package_dirs: [pkgs]\n", name="two"):
    f = robots / f"{name}.yaml"
    f.write_text(_ROBOT.format(urdf=urdf, extra=extra))
    return f


def test_relative_urdf_and_meshes_resolve_against_the_robot_file(tree):
    robot = RobotModel.from_yaml(_write_robot(tree), build_fields=False)
    assert robot.urdf_path == tree / "urdf" / "two.urdf"
    assert str((tree / "pkgs").resolve()) in robot.package_dirs
    assert [s.name for s in robot.link_sources] == ["l1", "l2"]
    for m in robot.link_meshes:   # each link's 12-triangle box, 0.3 m long
        assert len(m.faces) == 12
        assert np.ptp(m.vertices[:, 2]) == pytest.approx(0.3)


def test_package_uri_urdf(tree):
    (tree / "pkgs" / "mypkg" / "urdf").mkdir()
    text = (tree / "urdf" / "two.urdf").read_text().replace(
        "meshes/l2.stl", "package://mypkg/meshes/l1.stl")
    (tree / "pkgs" / "mypkg" / "urdf" / "two.urdf").write_text(text)
    robot = RobotModel.from_yaml(_write_robot(tree, urdf="package://mypkg/urdf/two.urdf"),
                                 build_fields=False)
    assert robot.urdf_path == (tree / "pkgs" / "mypkg" / "urdf" / "two.urdf").resolve()


def test_package_mesh_without_package_dirs_names_the_key(tree):
    f = _write_robot(tree, extra="")
    with pytest.raises(ConfigError) as ei:
        RobotModel.from_yaml(f, build_fields=False)
    msg = str(ei.value)
    assert msg.startswith(f"{f}: package_dirs: mesh package://mypkg/meshes/l1.stl of two.urdf"
                          " not found")
    assert "\n" not in msg


def test_missing_package_dir_names_its_index(tree):
    f = _write_robot(tree, extra="package_dirs: [pkgs, nowhere]\n")
    with pytest.raises(ConfigError, match=r"two.yaml: package_dirs\[1\]: no such folder"):
        RobotModel.from_yaml(f, build_fields=False)


def test_missing_urdf_names_the_robot_file_and_key(tree):
    f = _write_robot(tree, urdf="urdf/missing.urdf")
    with pytest.raises(ConfigError) as ei:
        RobotModel.from_yaml(f, build_fields=False)
    assert str(ei.value) == (f"{f}: urdf: no such file: {tree / 'urdf' / 'missing.urdf'} "
                             "(relative paths are relative to the robot file's folder)")
    g = _write_robot(tree, urdf="nope/x.urdf", name="three")
    with pytest.raises(ConfigError, match=r"three.yaml: urdf: no such file"):
        RobotModel.from_yaml(g, build_fields=False)


def test_example_robot_data_path_without_package_uri_gets_a_hint(tree):
    f = _write_robot(tree, urdf="panda_description/urdf/panda.urdf", extra="")
    with pytest.raises(ConfigError, match=r"urdf: no such file: .* write urdf: "
                       r"package://example-robot-data/robots/panda_description/urdf/panda"):
        RobotModel.from_yaml(f, build_fields=False)


def test_package_uri_in_no_package_dir(tree):
    f = _write_robot(tree, urdf="package://otherpkg/urdf/two.urdf")
    with pytest.raises(ConfigError, match=r"two.yaml: urdf: package://otherpkg/urdf/two.urdf "
                       r"not found: no folder otherpkg/"):
        RobotModel.from_yaml(f, build_fields=False)


def test_continuous_joint_is_one_angle_with_two_turn_limits(tree):
    robot = RobotModel.from_yaml(_write_robot(tree), build_fields=False)
    assert robot.continuous_joints == ("j1",)
    assert robot.n == 2 and robot.pin_model.nq == robot.pin_model.nv == 2
    assert robot.q_min[0] == -CONTINUOUS_LIMIT and robot.q_max[0] == CONTINUOUS_LIMIT
    assert robot.qdot_max[0] == 2.0
    f = _write_robot(tree, extra="package_dirs: [pkgs]\nlimits: {q_min: {j1: -1.0}}\n",
                     name="lim")
    assert RobotModel.from_yaml(f, build_fields=False).q_min[0] == -1.0


def test_continuous_joints_move_the_arm_as_pinocchio_unbounded_joints(tmp_path):
    """Kinova (example-robot-data; joints 1, 4, 6 continuous): our one-angle model gives the
    same end-effector pose as Pinocchio's own (cos, sin) model, also beyond +-pi."""
    joints = [f"j2s6s200_joint_{i}" for i in range(1, 7)]
    p = tmp_path / "kinova.yaml"
    p.write_text(yaml.safe_dump({
        "name": "kinova",
        "urdf": "package://example-robot-data/robots/kinova_description/robots/kinova.urdf",
        "controlled_joints": joints,
        "arms": {"arm": {"joints": joints, "ee_frame": "j2s6s200_end_effector"}},
    }))
    robot = RobotModel.from_yaml(p, build_fields=False)
    assert robot.continuous_joints == tuple(joints[i] for i in (0, 3, 5))
    full = pin.buildModelFromUrdf(str(robot.urdf_path))
    assert full.nq == 9 and full.nv == 6
    fd = full.createData()
    fid = full.getFrameId("j2s6s200_end_effector")
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.random_q(rng)
        q_full = []
        for i, jn in enumerate(joints):
            jm = full.joints[full.getJointId(jn)]
            q_full += [math.cos(q[i]), math.sin(q[i])] if jm.nq == 2 else [q[i]]
        pin.framesForwardKinematics(full, fd, np.array(q_full))
        T = robot.kinematics(q).ee_pose("arm")
        np.testing.assert_allclose(T, fd.oMf[fid].homogeneous, atol=1e-12)


def test_a_joint_of_more_than_one_dof_is_rejected_with_the_reason(tree):
    text = (tree / "urdf" / "two.urdf").read_text().replace(
        'type="continuous"', 'type="planar"')
    (tree / "urdf" / "two.urdf").write_text(text)
    f = _write_robot(tree)
    with pytest.raises(ConfigError) as ei:
        RobotModel.from_yaml(f, build_fields=False)
    assert str(ei.value).startswith(
        f"{f}: controlled_joints[0]: joint 'j1' (JointModelPlanar) has nq=4, nv=3; only "
        "1-dof joints (revolute, continuous, prismatic) can be controlled")


def test_from_name_finds_the_shipped_robots():
    assert {"baxter", "panda", "xarm7"} <= set(data.robot_names())
    robot = RobotModel.from_name("xarm7", build_fields=False)
    assert robot.n == 7 and [a.name for a in robot.arms] == ["arm"]
    assert robot.config.source == str(data.ROBOTS_DIR / "xarm7.yaml")
    with pytest.raises(ConfigError, match=r"^name: unknown robot 'nope'; shipped robots: "
                       r"baxter, .*panda.*xarm7"):
        RobotModel.from_name("nope")
