"""Kinematics per tick vs central finite differences taken with pin.integrate."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import KssfError, StateError

H = 1e-6
ATOL = 2e-7


def _step(robot, q, dq, h):
    return pin.integrate(robot.pin_model, q, h * dq)


def _rot_fd(Rp, Rm, h):
    """World angular velocity from R(+h), R(-h): log3(Rp Rm^T) / 2h."""
    return pin.log3(Rp @ Rm.T) / (2 * h)


def _states(robot, seed, k=3):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        q = robot.random_q(rng)
        qdot = rng.uniform(-robot.qdot_max, robot.qdot_max)
        yield q, qdot


def test_cp_jacobians_match_finite_differences(robot):
    n = robot.n
    for q, _ in _states(robot, 1):
        kin = robot.kinematics(q)
        J_fd = np.zeros_like(kin.cp_jacobians)
        for k in range(n):
            e = np.zeros(n)
            e[k] = 1.0
            pp = robot.kinematics(_step(robot, q, e, H)).cp_positions
            pm = robot.kinematics(_step(robot, q, e, -H)).cp_positions
            J_fd[:, :, k] = (pp - pm) / (2 * H)
        err = np.abs(kin.cp_jacobians - J_fd).max()
        assert err < ATOL, f"q={q.tolist()}: max |J_cp - FD| = {err:g}"


def test_cp_velocities_are_position_rates(robot):
    for q, qdot in _states(robot, 2):
        kin = robot.kinematics(q, qdot)
        pp = robot.kinematics(_step(robot, q, qdot, H)).cp_positions
        pm = robot.kinematics(_step(robot, q, qdot, -H)).cp_positions
        v_fd = (pp - pm) / (2 * H)
        err = np.abs(kin.cp_velocities - v_fd).max()
        assert err < 1e-6, f"q={q.tolist()} qdot={qdot.tolist()}: {err:g}"
        np.testing.assert_allclose(kin.cp_velocities, kin.cp_jacobians @ qdot, atol=1e-12)


def test_ee_jacobian_6d_matches_finite_differences(robot):
    n = robot.n
    for q, _ in _states(robot, 3):
        kin = robot.kinematics(q)
        for arm in robot.arms:
            J = kin.ee_jacobian(arm.name)
            assert J.shape == (6, n)
            J_fd = np.zeros((6, n))
            for k in range(n):
                e = np.zeros(n)
                e[k] = 1.0
                Tp = robot.kinematics(_step(robot, q, e, H)).ee_pose(arm.name)
                Tm = robot.kinematics(_step(robot, q, e, -H)).ee_pose(arm.name)
                J_fd[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
                J_fd[3:, k] = _rot_fd(Tp[:3, :3], Tm[:3, :3], H)
            err = np.abs(J - J_fd).max()
            assert err < ATOL, f"arm {arm.name} q={q.tolist()}: max |J_ee - FD| = {err:g}"
            # joints of other arms do not move this EE
            others = np.setdiff1d(np.arange(n), arm.joint_idx)
            assert np.all(J[:, others] == 0.0)


def test_ee_pose_and_jacobian_agree_with_pinocchio_frames(robot):
    model = robot.pin_model
    data = model.createData()
    for q, _ in _states(robot, 4, k=2):
        kin = robot.kinematics(q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for arm in robot.arms:
            fid = model.getFrameId(arm.ee_frame)
            np.testing.assert_allclose(kin.ee_pose(arm.name), data.oMf[fid].homogeneous, atol=1e-12)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(kin.ee_jacobian(arm.name), J, atol=1e-12)


def test_link_twists_match_finite_differences_of_link_poses(robot):
    for q, qdot in _states(robot, 5):
        kin = robot.kinematics(q, qdot)
        Tp = robot.kinematics(_step(robot, q, qdot, H)).link_poses
        Tm = robot.kinematics(_step(robot, q, qdot, -H)).link_poses
        v_fd = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * H)
        w_fd = np.array([_rot_fd(a[:3, :3], b[:3, :3], H) for a, b in zip(Tp, Tm, strict=True)])
        ev = np.abs(kin.link_v_o - v_fd).max()
        ew = np.abs(kin.link_omega - w_fd).max()
        assert ev < 1e-6 and ew < 1e-6, f"q={q.tolist()} qdot={qdot.tolist()}: {ev:g} {ew:g}"


def test_link_poses_are_the_link_frames(robot):
    model = robot.pin_model
    data = model.createData()
    q = robot.random_q(np.random.default_rng(6))
    pin.framesForwardKinematics(model, data, q)
    kin = robot.kinematics(q)
    for i, s in enumerate(robot.link_sources):
        np.testing.assert_allclose(
            kin.link_poses[i], data.oMf[model.getFrameId(s.frame_name)].homogeneous, atol=1e-12
        )


def test_outputs_are_read_only(baxter):
    kin = baxter.kinematics(baxter.q_neutral, np.ones(baxter.n))
    arrays = [
        kin.cp_positions,
        kin.cp_jacobians,
        kin.cp_velocities,
        kin.link_poses,
        kin.link_v_o,
        kin.link_omega,
        kin.ee_pose("left"),
        kin.ee_jacobian("right"),
        kin.q,
        kin.qdot,
        kin.ee_poses,
        kin.ee_jacobians,
    ]
    for a in arrays:
        with pytest.raises(ValueError):
            a[...] = 0.0
    for a in (baxter.q_min, baxter.q_max, baxter.qdot_max, baxter.q_neutral):
        with pytest.raises(ValueError):
            a[0] = 1.0


def test_state_is_a_snapshot(baxter):
    """A Kinematics keeps its values when the robot computes another state."""
    rng = np.random.default_rng(7)
    q1, q2 = baxter.random_q(rng), baxter.random_q(rng)
    k1 = baxter.kinematics(q1)
    p1 = k1.cp_positions.copy()
    T1 = k1.ee_pose("left").copy()
    baxter.kinematics(q2)
    np.testing.assert_array_equal(k1.cp_positions, p1)
    np.testing.assert_array_equal(baxter.kinematics(q1).ee_pose("left"), T1)


@pytest.mark.parametrize(
    "q, qdot, match",
    [
        (np.zeros(13), None, "shape"),
        (np.zeros(14), np.zeros(3), "shape"),
        (np.r_[np.nan, np.zeros(13)], None, "non-finite"),
        (np.zeros(14), np.r_[np.inf, np.zeros(13)], "non-finite"),
    ],
)
def test_bad_states_are_rejected(baxter, q, qdot, match):
    with pytest.raises(StateError, match=match):
        baxter.kinematics(q, qdot)


def test_unknown_arm_is_rejected(baxter):
    kin = baxter.kinematics(baxter.q_neutral)
    with pytest.raises(KssfError, match="arms: left, right"):
        kin.ee_pose("middle")


def _all_outputs(kin, robot):
    out = [kin.cp_positions, kin.cp_jacobians, kin.cp_velocities, kin.link_poses,
           kin.link_v_o, kin.link_omega, kin.q, kin.qdot, kin.ee_poses,
           kin.ee_jacobians, kin.capsule_endpoints, kin.capsule_origins,
           kin.capsule_jacobians]  # fmt: skip
    for arm in robot.arms:
        out += [kin.ee_pose(arm.name), kin.ee_jacobian(arm.name), kin.ee_velocity(arm.name)]
    return out


def test_fast_paths_agree_with_the_numpy_reference(robot):
    """numba kernel + bulk oMi view == numpy formulas + joint-by-joint reads."""
    from kssf_qp.robot.kinematics import KinematicsPlan

    fast = KinematicsPlan(robot)
    slow = KinematicsPlan(robot, use_numba=False, bulk_read=False)
    assert fast._oMi is not None, "bulk view of data.oMi was not set up"
    assert fast._J is not None, "the kept view of data.J was not set up"
    for q, qdot in _states(robot, 8, k=4):
        kf, ks = fast.compute(q, qdot), slow.compute(q, qdot)
        for i, (a, b) in enumerate(zip(_all_outputs(kf, robot), _all_outputs(ks, robot),
                                       strict=True)):  # fmt: skip
            err = np.abs(a - b).max()
            assert err < 1e-12, f"output {i}, q={q.tolist()} qdot={qdot.tolist()}: {err:g}"


def test_snapshot_survives_later_states_with_bulk_reads(baxter):
    """Arrays of one state do not alias Pinocchio's buffers (which the next state reuses)."""
    rng = np.random.default_rng(9)
    q1, q2 = baxter.random_q(rng), baxter.random_q(rng)
    qd = rng.uniform(-baxter.qdot_max, baxter.qdot_max)
    k1 = baxter.kinematics(q1, qd)
    ref = [a.copy() for a in _all_outputs(k1, baxter)]
    baxter.kinematics(q2, -qd)
    for i, (a, b) in enumerate(zip(_all_outputs(k1, baxter), ref, strict=True)):
        np.testing.assert_array_equal(a, b, err_msg=f"output {i} changed")
    qin = q1.copy()
    k3 = baxter.kinematics(qin)
    qin[0] += 1.0
    assert k3.q[0] == q1[0] and not np.shares_memory(k3.q, qin)


def test_output_shapes_and_dtypes(robot):
    n, P, L, A = robot.n, len(robot.control_points), len(robot.link_sources), len(robot.arms)
    C = robot.capsules.C
    kin = robot.kinematics(robot.q_neutral, np.ones(n))
    shapes = {
        "q": (n,), "qdot": (n,), "cp_positions": (P, 3), "cp_jacobians": (P, 3, n),
        "cp_velocities": (P, 3), "link_poses": (L, 4, 4), "link_v_o": (L, 3),
        "link_omega": (L, 3), "ee_poses": (A, 4, 4), "ee_jacobians": (A, 6, n),
        "capsule_endpoints": (C, 2, 3), "capsule_origins": (C, 3),
        "capsule_jacobians": (C, 6, n),
    }  # fmt: skip
    for name, shape in shapes.items():
        a = getattr(kin, name)
        assert type(a) is np.ndarray and a.dtype == np.float64, name
        assert a.shape == shape and a.flags.c_contiguous and not a.flags.writeable, name
    assert kin.ee_velocity(robot.arms[0].name).shape == (6,)


def test_stacked_ee_arrays_follow_robot_arms(robot):
    rng = np.random.default_rng(10)
    q, qdot = robot.random_q(rng), rng.uniform(-robot.qdot_max, robot.qdot_max)
    kin = robot.kinematics(q, qdot)
    for i, arm in enumerate(robot.arms):
        np.testing.assert_array_equal(kin.ee_poses[i], kin.ee_pose(arm.name))
        np.testing.assert_array_equal(kin.ee_jacobians[i], kin.ee_jacobian(arm.name))
        np.testing.assert_array_equal(kin.ee_pose(arm), kin.ee_pose(arm.name))  # Arm objects
        np.testing.assert_array_equal(kin.ee_velocity(arm), kin.ee_jacobians[i] @ qdot)
    np.testing.assert_array_equal(kin.q, q)
    np.testing.assert_array_equal(kin.qdot, qdot)
    np.testing.assert_array_equal(robot.kinematics(q).qdot, np.zeros(robot.n))


@pytest.mark.parametrize("use_numba", [True, False])
def test_a_rejected_state_leaves_the_plan_usable(baxter, use_numba):
    """Both paths reject non-finite states; the next state is computed from scratch."""
    from kssf_qp.robot.kinematics import KinematicsPlan

    plan = KinematicsPlan(baxter, use_numba=use_numba)
    ref = KinematicsPlan(baxter, use_numba=False, bulk_read=False)
    rng = np.random.default_rng(11)
    q, qdot = baxter.random_q(rng), rng.uniform(-baxter.qdot_max, baxter.qdot_max)
    for bad_q, bad_qdot in ((np.r_[q[:-1], np.nan], qdot), (q, np.r_[-np.inf, qdot[1:]])):
        with pytest.raises(StateError, match="non-finite"):
            plan.compute(bad_q, bad_qdot)
        for a, b in zip(_all_outputs(plan.compute(q, qdot), baxter),
                        _all_outputs(ref.compute(q, qdot), baxter), strict=True):  # fmt: skip
            np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12)


def test_any_array_like_state_is_accepted(panda):
    """Lists, integer arrays and strided views give the same state as float64 arrays."""
    rng = np.random.default_rng(12)
    q = np.round(panda.random_q(rng))
    qdot = np.round(rng.uniform(-panda.qdot_max, panda.qdot_max))
    ref = _all_outputs(panda.kinematics(q, qdot), panda)
    q2, qd2 = np.zeros(2 * panda.n), np.zeros(2 * panda.n)
    q2[::2], qd2[::2] = q, qdot
    for args in ((q.tolist(), qdot.tolist()), (q.astype(int), qdot.astype(int)),
                 (q2[::2], qd2[::2])):  # fmt: skip
        for i, (a, b) in enumerate(zip(_all_outputs(panda.kinematics(*args), panda), ref,
                                       strict=True)):  # fmt: skip
            np.testing.assert_array_equal(a, b, err_msg=f"output {i}, {type(args[0])}")


def _pinocchio_sections(robot, q, qdot) -> dict[str, np.ndarray]:
    """Every section of a state's buffer (``_kinematics_layout.OUT``) computed directly
    with Pinocchio's frame and joint API (frame placements, LOCAL_WORLD_ALIGNED frame and
    joint Jacobians, frame velocities), independent of the plan's tables and formulas."""
    model = robot.pin_model
    data = model.createData()
    pin.forwardKinematics(model, data, q, qdot)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def frame(name):
        fid = model.getFrameId(name)
        return (data.oMf[fid], pin.getFrameJacobian(model, data, fid, lwa),
                pin.getFrameVelocity(model, data, fid, lwa))

    cp_p, cp_J, cp_v = [], [], []
    for cp in robot.control_points:  # a point rigid with the frame: v_p = v_f + w x (p - o_f)
        M, J, V = frame(cp.frame_name)
        p = M.act(np.asarray(cp.offset_l, dtype=float))
        cp_p.append(p)
        cp_J.append(J[:3] - pin.skew(p - M.translation) @ J[3:])
        cp_v.append(V.linear + np.cross(V.angular, p - M.translation))
    ls = [frame(s.frame_name) for s in robot.link_sources]
    ee = [frame(a.ee_frame) for a in robot.arms]
    caps = robot.capsules
    oMc = [data.oMi[int(j)] for j in caps.joint_id]
    n = robot.n
    return {
        "q": q, "qdot": qdot,
        "cp_p": np.reshape(cp_p, (-1, 3)), "cp_J": np.reshape(cp_J, (-1, 3, n)),
        "cp_v": np.reshape(cp_v, (-1, 3)),
        "ls_T": np.reshape([M.homogeneous for M, _, _ in ls], (-1, 4, 4)),
        "ls_v": np.reshape([V.linear for _, _, V in ls], (-1, 3)),
        "ls_w": np.reshape([V.angular for _, _, V in ls], (-1, 3)),
        "ee_T": np.reshape([M.homogeneous for M, _, _ in ee], (-1, 4, 4)),
        "ee_J": np.reshape([J for _, J, _ in ee], (-1, 6, n)),
        "cap_E": np.reshape([[M.act(a), M.act(b)] for M, a, b in zip(oMc, caps.p0_l, caps.p1_l,
                                                                     strict=True)], (-1, 2, 3)),
        "cap_o": np.reshape([M.translation for M in oMc], (-1, 3)),
        "cap_J": np.reshape([pin.getJointJacobian(model, data, int(j), lwa)
                             for j in caps.joint_id], (-1, 6, n)),
    }  # fmt: skip


def test_every_buffer_section_matches_pinocchio_on_both_paths(robot):
    """The kernel's buffer and the numpy path's, section by section (by the names of the
    layout table), against Pinocchio's own frame and joint API."""
    from kssf_qp import _jit
    from kssf_qp.robot import _kinematics_layout as KL
    from kssf_qp.robot.kinematics import KinematicsPlan

    plans = {"numpy": KinematicsPlan(robot, use_numba=False)}
    if _jit.enabled():
        plans["kernel"] = KinematicsPlan(robot)
        assert plans["kernel"]._kernel is not None
    names = [name for name, _ in KL.OUT]
    assert set(names) == set(plans["numpy"].layout.names)
    for q, qdot in _states(robot, 12, k=4):
        ref = _pinocchio_sections(robot, q, qdot)
        bufs = {path: plan.compute(q, qdot)._buf for path, plan in plans.items()}
        for name in names:
            for path, buf in bufs.items():
                assert buf[name].shape == ref[name].shape, (path, name)
                err = np.abs(buf[name] - ref[name]).max(initial=0.0)
                assert err < 1e-12, f"{path} {name}: {err:g} (q={q.tolist()})"
            if len(bufs) == 2:
                err = np.abs(bufs["kernel"][name] - bufs["numpy"][name]).max(initial=0.0)
                assert err < 1e-12, f"kernel vs numpy {name}: {err:g}"


@pytest.mark.skipif(not __import__("kssf_qp._jit", fromlist=["enabled"]).enabled(),
                    reason="no compiled kernel with KSSF_QP_NO_NUMBA=1")
def test_read_only_or_absent_velocities_use_the_same_compiled_kernel(panda):
    """numba types read-only arrays apart, so ``kinematics(robot.q_neutral)`` (read-only)
    on a loop's first tick and writable states later would compile the kernel a second
    time inside the loop: every combination runs the one specialization, with the same
    results."""
    from kssf_qp.robot import kinematics as K

    q_ro = panda.q_neutral
    assert not q_ro.flags.writeable
    q = np.array(q_ro)
    qd = np.linspace(-0.3, 0.3, panda.n)
    qd_ro = qd.copy()
    qd_ro.setflags(write=False)
    ref = panda.kinematics(q, qd)
    first = len(K._derive_kernel.overloads)
    for args in [(q_ro,), (q,), (q_ro, qd), (q, qd_ro), (q_ro, qd_ro), (q, np.zeros(panda.n))]:
        kin = panda.kinematics(*args)
        if len(args) == 2 and args[1] is not None and np.any(args[1]):
            np.testing.assert_array_equal(kin.cp_velocities, ref.cp_velocities)
        np.testing.assert_array_equal(kin.cp_positions, ref.cp_positions)
    assert len(K._derive_kernel.overloads) == first
