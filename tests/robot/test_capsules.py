"""Capsule cover of the moving collision geometry: containment, coverage, pairs, kinematics."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from kssf_qp.robot import RobotModel
from kssf_qp.robot.capsules import segment_distances
from kssf_qp.robot.link_meshes import geometry_mesh

from .conftest import BAXTER_YAML


def _surface_samples(geom, rng, n=4000) -> np.ndarray:
    """Random points on the surface of a primitive (its own frame); empty for meshes."""
    if isinstance(geom, coal.Cylinder):
        r, hl = float(geom.radius), float(geom.halfLength)
        th = rng.uniform(0, 2 * np.pi, n)
        z = np.where(rng.random(n) < 0.5, rng.uniform(-hl, hl, n), rng.choice([-hl, hl], n))
        rho = np.where(np.abs(z) == hl, r * np.sqrt(rng.random(n)), r)
        # rims exactly (the extreme points), then sides and caps
        rim = np.c_[r * np.cos(th), r * np.sin(th), rng.choice([-hl, hl], n)]
        return np.r_[np.c_[rho * np.cos(th), rho * np.sin(th), z], rim]
    if isinstance(geom, coal.Sphere):
        u = rng.normal(size=(n, 3))
        return float(geom.radius) * u / np.linalg.norm(u, axis=1, keepdims=True)
    if isinstance(geom, coal.Capsule):
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        c = np.c_[np.zeros((n, 2)), rng.uniform(-1, 1, n) * float(geom.halfLength)]
        return c + float(geom.radius) * u
    return np.zeros((0, 3))


def _moving_geometry(robot):
    caps = robot.capsules
    joints = set(int(j) for j in caps.joint_id)
    return [go for go in robot.collision_model.geometryObjects if go.parentJoint in joints]


def test_every_collision_point_lies_in_a_capsule_of_its_joint(robot):
    """Each vertex of each moving collision geometry (and random points on primitive
    surfaces, rims included) is within the radius of one of its joint's capsules."""
    caps = robot.capsules
    rng = np.random.default_rng(0)
    checked = 0
    for go in _moving_geometry(robot):
        V, _ = geometry_mesh(go.geometry)
        P = np.r_[V, _surface_samples(go.geometry, rng)]
        M = go.placement.homogeneous
        P = P @ M[:3, :3].T + M[:3, 3]
        idx = np.nonzero(caps.joint_id == go.parentJoint)[0]
        excess = np.min([segment_distances(P, caps.p0_l[c], caps.p1_l[c]) - caps.radius[c]
                         for c in idx], axis=0)  # fmt: skip
        worst = int(np.argmax(excess))
        assert excess[worst] <= 0.0, (
            f"{robot.name} {go.name}: point {P[worst].tolist()} is {excess[worst]:.3g} m outside "
            f"capsules {[caps.names[c] for c in idx]}"
        )
        checked += len(P)
    assert checked > 1000


def test_coverage_moving_links_only_hand_included(robot):
    caps = robot.capsules
    covered = {ln for links in caps.links for ln in links}
    model = robot.pin_model
    for go in robot.collision_model.geometryObjects:
        link = model.frames[go.parentFrame].name
        if go.parentJoint == 0:
            assert link not in covered, f"{link} is fixed to the world but has a capsule"
        else:
            assert link in covered, f"moving link {link} has no capsule"
    hand = "panda_hand" if robot.name == "panda" else "left_gripper_base_link"
    assert hand in covered
    assert caps.C == len(caps.names) == len(caps.radius) == len(caps.p0_l) == len(caps.arm)
    assert np.all(caps.radius > 0) and not caps.radius.flags.writeable
    arm_joints = {int(j) for a in robot.arms for j in a.joint_idx}
    for c in range(caps.C):  # every capsule hangs on an arm joint of its arm
        jid = int(caps.joint_id[c])
        assert model.joints[jid].idx_q in arm_joints
        assert model.frames[int(caps.frame_id[c])].parentJoint == jid


def test_fit_is_tight_on_a_cylinder_link(baxter):
    """Baxter's upper shoulder is one cylinder (r = 0.06, 0.272 long): the capsule's radius
    is within 5 mm of it and the capsule no longer than the cylinder."""
    caps = baxter.capsules
    c = caps.names.index("left_upper_shoulder")
    cyl = next(go.geometry for go in baxter.collision_model.geometryObjects
               if go.name == "left_upper_shoulder_0")  # fmt: skip
    r, length = float(cyl.radius), 2.0 * float(cyl.halfLength)
    assert r <= caps.radius[c] <= r + 0.005
    assert np.linalg.norm(caps.p1_l[c] - caps.p0_l[c]) <= length + 1e-9
    assert 16 <= caps.C <= 24  # two per joint only where it halves the volume


def test_arm_pairs_are_different_arms_and_follow_exclusions():
    robot = RobotModel.from_yaml(
        BAXTER_YAML,
        {"self_collision": {"exclude_pairs": [["left_wrist", "right_gripper_base_link"]]}},
        build_fields=False,
    )
    caps = robot.capsules
    a, b = caps.pairs[:, 0], caps.pairs[:, 1]
    assert np.all(a < b)
    assert all(caps.arm[i] != caps.arm[j] for i, j in caps.pairs)
    lw, rw = caps.names.index("left_wrist"), caps.names.index("right_wrist")
    assert not any((i, j) == (lw, rw) for i, j in caps.pairs.tolist())
    assert ("left_wrist", "right_wrist", "robot yaml") in caps.excluded
    n_left = sum(1 for x in caps.arm if x == "left")
    n_right = caps.C - n_left
    assert len(caps.pairs) + len(caps.excluded) == n_left * n_right


def test_single_arm_has_no_pairs(panda):
    assert panda.capsules.pairs.shape == (0, 2)


def test_kinematics_capsule_arrays_match_pinocchio(robot):
    caps = robot.capsules
    model = robot.pin_model
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = robot.random_q(rng)
        kin = robot.kinematics(q, rng.uniform(-1, 1, robot.n))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for c in range(caps.C):
            j = int(caps.joint_id[c])
            M = data.oMi[j]
            np.testing.assert_allclose(kin.capsule_endpoints[c, 0], M.act(caps.p0_l[c]),
                                       atol=1e-12)  # fmt: skip
            np.testing.assert_allclose(kin.capsule_endpoints[c, 1], M.act(caps.p1_l[c]),
                                       atol=1e-12)  # fmt: skip
            np.testing.assert_allclose(kin.capsule_origins[c], M.translation, atol=1e-12)
            J = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(kin.capsule_jacobians[c], J, atol=1e-12)


def test_cylinder_rim_margin_covers_an_oblique_axis():
    """A cylinder next to a box tilts the capsule axis off the cylinder's: rim points
    between the samples must still be inside (the sampling margin is what covers them)."""
    from kssf_qp.robot import capsules as C

    rng = np.random.default_rng(5)
    R = pin.rpy.rpyToMatrix(0.4, 0.9, 0.0)
    cyl = pin.GeometryObject("cyl", 1, pin.SE3(R, np.zeros(3)), coal.Cylinder(0.06, 0.1))
    box = pin.GeometryObject("box", 1, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])),
                             coal.Box(0.02, 0.02, 0.2))  # fmt: skip
    pieces = [C._piece(cyl, "a"), C._piece(box, "b")]
    _, p0, p1, r = C._fit_pieces(pieces)
    th = rng.uniform(0, 2 * np.pi, 200000)
    rim = np.c_[0.06 * np.cos(th), 0.06 * np.sin(th), rng.choice([-0.05, 0.05], len(th))] @ R.T
    excess = segment_distances(rim, p0, p1) - r
    assert excess.max() <= 0.0, f"rim point {rim[np.argmax(excess)]} outside by {excess.max()}"
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    assert abs(u @ (R @ [0, 0, 1.0])) < 0.99  # the axis is oblique to the cylinder's
