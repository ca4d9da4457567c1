"""Human box frames follow the keypoints: z along the bone, origin at the midpoint, no flips."""

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kssf_qp.errors import ConfigError
from kssf_qp.world.human.body import PART_NAMES, PARTS, HumanBody, shortest_arc, shortest_arcs
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX, KEYPOINT_NAMES, keypoint_index

from .helpers import is_rotation, random_pose, rotvec


def _perturbed_skeleton(rng, body, T=None):
    """Neutral skeleton with every limb swung in a random direction (bone lengths kept)."""
    kp = body.neutral_keypoints()
    for side in ("left", "right"):
        chain = [f"shoulder_{side}", f"elbow_{side}", f"wrist_{side}", f"hand_{side}"]
        new = [kp[KEYPOINT_INDEX[chain[0]]]]
        for a, b in itertools.pairwise(chain):
            length = np.linalg.norm(kp[KEYPOINT_INDEX[b]] - kp[KEYPOINT_INDEX[a]])
            d = rng.normal(size=3)
            new.append(new[-1] + length * d / np.linalg.norm(d))
        for name, p in zip(chain, new, strict=True):
            kp[KEYPOINT_INDEX[name]] = p
    if T is not None:
        kp = kp @ T[:3, :3].T + T[:3, 3]
    return kp


def test_default_sizes_are_the_documented_ratios():
    b = HumanBody()
    H = 1.75
    assert b.size("forearm_right")[2] == pytest.approx(0.146 * H)
    assert b.size("upper_arm_left")[2] == pytest.approx(0.186 * H)
    assert b.size("hand_left")[2] == pytest.approx(0.108 * H)
    assert b.size("torso")[2] == pytest.approx((0.818 - 0.530) * H)
    assert b.size("head")[2] == pytest.approx((1 - 0.818) * H)
    assert b.size("torso")[1] == pytest.approx(0.259 * H - 0.10)
    assert HumanBody(stature_m=1.6).size("forearm_left")[2] == pytest.approx(0.146 * 1.6)
    assert len(PART_NAMES) == 8


def test_neutral_skeleton_bone_lengths_equal_box_lengths():
    b = HumanBody(sizes={"forearm_right": [0.07, 0.07, 0.3]})
    kp = b.neutral_keypoints()
    for part in PARTS:
        bone = kp[KEYPOINT_INDEX[part.distal]] - kp[KEYPOINT_INDEX[part.proximal]]
        assert np.linalg.norm(bone) == pytest.approx(b.size(part.name)[2]), part.name
    assert kp[KEYPOINT_INDEX["head"], 2] == pytest.approx(1.75)  # vertex at stature
    ls, rs = kp[KEYPOINT_INDEX["shoulder_left"]], kp[KEYPOINT_INDEX["shoulder_right"]]
    assert np.linalg.norm(ls - rs) == pytest.approx(b.size("torso")[1])


@pytest.mark.parametrize("seed", range(4))
def test_box_frames_follow_keypoints(seed):
    rng = np.random.default_rng(seed)
    body = HumanBody()
    kp = _perturbed_skeleton(rng, body, random_pose(rng, 2.0))
    bp = body.box_poses(kp)
    assert bp.ok.all()
    for i, part in enumerate(PARTS):
        a, b = kp[KEYPOINT_INDEX[part.proximal]], kp[KEYPOINT_INDEX[part.distal]]
        T = bp.T[i]
        msg = f"seed={seed} part={part.name}"
        assert is_rotation(T[:3, :3]), msg
        np.testing.assert_allclose(T[:3, 3], 0.5 * (a + b), atol=1e-12, err_msg=msg)
        np.testing.assert_allclose(
            T[:3, 2], (b - a) / np.linalg.norm(b - a), atol=1e-12, err_msg=msg
        )
        # box length along the bone equals the bone length (limbs swung rigidly)
        assert np.linalg.norm(b - a) == pytest.approx(body.size(part.name)[2]), msg


def test_neutral_frames_are_the_documented_orientations():
    body = HumanBody()
    bp = body.box_poses(body.neutral_keypoints())
    i = PART_NAMES.index
    np.testing.assert_allclose(bp.T[i("torso"), :3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(bp.T[i("head"), :3, :3], np.eye(3), atol=1e-12)
    arm = np.diag([1.0, -1.0, -1.0])  # x forward, y right, z down
    for name in ("upper_arm_left", "forearm_right", "hand_left"):
        np.testing.assert_allclose(bp.T[i(name), :3, :3], arm, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_frames_move_rigidly_with_the_whole_body(seed):
    rng = np.random.default_rng(seed)
    body = HumanBody()
    kp = _perturbed_skeleton(rng, body)
    G = random_pose(rng, 1.0)
    T1 = body.box_poses(kp).T
    T2 = body.box_poses(kp @ G[:3, :3].T + G[:3, 3]).T
    np.testing.assert_allclose(T2, G[None] @ T1, atol=1e-10, err_msg=f"seed={seed}")


def test_forearm_frame_does_not_flip_when_reaching_forward_and_sideways():
    """Swing the right forearm from hanging, to forward, to the side, to slightly up:
    consecutive box rotations change by at most twice the bone's own rotation step (the
    shortest-arc rule adds a twist about the bone of at most (1 - cos theta) times the step,
    theta the angle from the neutral direction); a flip would be a jump of order pi."""
    body = HumanBody()
    kp0 = body.neutral_keypoints()
    el = kp0[KEYPOINT_INDEX["elbow_right"]]
    L = body.size("forearm_right")[2]
    dirs = []
    for th in np.linspace(0, np.pi / 2, 60):  # down -> forward
        dirs.append([np.sin(th), 0.0, -np.cos(th)])
    for ph in np.linspace(0, np.pi / 2, 60):  # forward -> right side
        dirs.append([np.cos(ph), -np.sin(ph), 0.0])
    for th in np.linspace(0, 0.4 * np.pi, 40):  # right side -> upwards (not straight up)
        dirs.append([0.0, -np.cos(th), np.sin(th)])
    prev = None
    i = PART_NAMES.index("forearm_right")
    for d in np.array(dirs):
        kp = kp0.copy()
        kp[KEYPOINT_INDEX["wrist_right"]] = el + L * d
        kp[KEYPOINT_INDEX["hand_right"]] = el + (L + 0.1) * d
        R = body.box_poses(kp).T[i, :3, :3]
        if prev is not None:
            step = np.linalg.norm(rotvec(R @ prev[0].T))
            bone_step = np.arccos(np.clip(d @ prev[1], -1, 1))
            assert step <= 2.0 * bone_step + 1e-9, (d, step, bone_step)
        prev = (R, d)


def test_shortest_arc_maps_a_to_b():
    rng = np.random.default_rng(7)
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        R = shortest_arc(a, b)
        assert is_rotation(R, 1e-9), (a, b)
        np.testing.assert_allclose(R @ a, b, atol=1e-12, err_msg=f"a={a} b={b}")
        angle = np.linalg.norm(Rotation.from_matrix(R).as_rotvec())
        assert angle == pytest.approx(np.arccos(np.clip(a @ b, -1, 1)), abs=1e-7)
    a = rng.normal(size=(20, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.normal(size=(20, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    b[3] = -a[3]  # antiparallel row takes the fallback
    batch = shortest_arcs(a, b)
    for i in range(20):
        np.testing.assert_allclose(batch[i], shortest_arc(a[i], b[i]), atol=1e-12)
    z = np.array([0.0, 0.0, 1.0])
    R = shortest_arc(z, -z)
    assert is_rotation(R) and np.allclose(R @ z, -z)


def test_degenerate_and_nonfinite_keypoints_are_flagged_not_propagated():
    body = HumanBody()
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["wrist_left"]] = kp[KEYPOINT_INDEX["elbow_left"]]
    bp = body.box_poses(kp)
    assert not bp.ok[PART_NAMES.index("forearm_left")]
    assert bp.ok[PART_NAMES.index("forearm_right")]
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["neck"]] = np.nan
    bp = body.box_poses(kp)
    assert not bp.ok.any() and np.all(np.isfinite(bp.T))


def test_bad_body_inputs():
    with pytest.raises(ConfigError, match="valid parts: head, torso"):
        HumanBody(sizes={"forarm_right": [0.1, 0.1, 0.2]})
    with pytest.raises(ConfigError, match="every entry must be > 0") as info:
        HumanBody(sizes={"head": [0.2, 0.0, 0.3]})
    assert info.value.path == "sizes.head"
    with pytest.raises(ConfigError, match="stature_m: must be > 0"):
        HumanBody(stature_m=-1.7)
    with pytest.raises(ConfigError) as info:
        HumanBody.from_config({"sizes": {"hand_left": [1, 1]}}, "sources[2].body")
    assert info.value.path == "sources[2].body.sizes.hand_left"
    with pytest.raises(ConfigError, match="allowed: stature_m, sizes"):
        HumanBody.from_config({"height": 1.8}, "b")
    with pytest.raises(ConfigError, match="shape"):
        body = HumanBody()
        body.box_poses(np.zeros((10, 3)))


def test_unknown_keypoint_lists_valid_names():
    with pytest.raises(ConfigError) as info:
        keypoint_index("left_hand", "x.keypoints.left_hand")
    assert info.value.path == "x.keypoints.left_hand"
    assert ", ".join(KEYPOINT_NAMES) in str(info.value)


def test_box_kernel_agrees_with_the_numpy_reference():
    """box_poses / box_poses_batch (numba) == box_poses_numpy, also on degenerate frames."""
    body = HumanBody()
    rng = np.random.default_rng(21)
    frames = [_perturbed_skeleton(rng, body, random_pose(rng)) for _ in range(6)]
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["wrist_left"]] = kp[KEYPOINT_INDEX["elbow_left"]]  # zero bone
    frames.append(kp)
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["hand_right"], 2] = np.nan  # one non-finite coordinate
    frames.append(kp)
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["head"]] = 2 * kp[KEYPOINT_INDEX["neck"]] - kp[KEYPOINT_INDEX["head"]]
    frames.append(kp)  # head straight down: the c = -1 branch of the shortest arc
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["shoulder_left"]] = kp[KEYPOINT_INDEX["neck"]]
    kp[KEYPOINT_INDEX["shoulder_right"]] = kp[KEYPOINT_INDEX["neck"]]
    frames.append(kp)  # shoulders on the spine: torso undefined
    batch = body.box_poses_batch(np.stack(frames))
    for f, kp in enumerate(frames):
        ref = body.box_poses_numpy(kp)
        one = body.box_poses(kp)
        for got in (one, type(one)(batch.T[f], batch.ok[f])):
            np.testing.assert_array_equal(got.ok, ref.ok, err_msg=f"frame {f}")
            err = np.abs(got.T - ref.T).max()
            assert err < 1e-13, f"frame {f}: max |T - T_ref| = {err:g}, kp={kp.tolist()}"


def test_box_angular_velocities_match_central_differences():
    """omega of each box vs log(R(kp + h kv) R(kp - h kv)^T) / 2h, random limbs and poses."""
    from kssf_qp.world.rotation import log_so3

    body = HumanBody()
    rng = np.random.default_rng(71)
    h = 1e-6
    for trial in range(8):
        kp = _perturbed_skeleton(rng, body, random_pose(rng))
        kv = rng.normal(0.0, 0.8, kp.shape)
        w = body.box_angular_velocities(kp, kv)
        Tp, Tm = body.box_poses(kp + h * kv).T, body.box_poses(kp - h * kv).T
        w_fd = np.array([log_so3(Tp[i, :3, :3] @ Tm[i, :3, :3].T) / (2 * h) for i in range(8)])
        err = np.abs(w - w_fd).max()
        assert err < 1e-6, f"trial {trial}: max |omega - FD| = {err:g}, kp={kp.tolist()}"
    # a rigid rotation of the whole skeleton: every box spins at that rate
    kp = _perturbed_skeleton(rng, body)
    w0 = np.array([0.3, -1.1, 0.7])
    kv = np.cross(w0, kp - kp.mean(axis=0))
    np.testing.assert_allclose(body.box_angular_velocities(kp, kv), np.tile(w0, (8, 1)), atol=1e-12)
    # degenerate parts report zero, never NaN
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["wrist_left"]] = kp[KEYPOINT_INDEX["elbow_left"]]
    w = body.box_angular_velocities(kp, rng.normal(size=kp.shape))
    assert np.all(np.isfinite(w)) and not w[PART_NAMES.index("forearm_left")].any()
    kp[KEYPOINT_INDEX["neck"]] = np.nan
    assert not body.box_angular_velocities(kp, np.ones_like(kp)).any()
    with pytest.raises(ConfigError, match="velocities"):
        body.box_angular_velocities(body.neutral_keypoints(), np.zeros((3, 3)))


def _rate_frames(rng, body):
    """Random limbs and poses, the head straight down (antiparallel arc) and degenerate
    frames (zero bone, NaN keypoint, shoulders on the spine), each with random velocities."""
    frames = [_perturbed_skeleton(rng, body, random_pose(rng)) for _ in range(8)]
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["head"]] = 2 * kp[KEYPOINT_INDEX["neck"]] - kp[KEYPOINT_INDEX["head"]]
    frames.append(kp)
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["wrist_left"]] = kp[KEYPOINT_INDEX["elbow_left"]]
    frames.append(kp)
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["hand_right"], 2] = np.nan
    frames.append(kp)
    kp = body.neutral_keypoints()
    kp[KEYPOINT_INDEX["shoulder_left"]] = kp[KEYPOINT_INDEX["neck"]]
    kp[KEYPOINT_INDEX["shoulder_right"]] = kp[KEYPOINT_INDEX["neck"]]
    frames.append(kp)
    return [(kp, rng.normal(0.0, 0.8, kp.shape)) for kp in frames]


def test_fill_box_rows_equals_box_poses_and_rates_and_the_references():
    """fill_box_rows writes into one block row what box_poses, box_angular_velocities and
    the bones' mean keypoint velocities give; the compiled kernel, its plain-Python loops
    and the numpy references agree to round-off (exactly on ok, V and degenerate parts)."""
    from kssf_qp.world.human import _body_kernels as bk
    from kssf_qp.world.human import body as hb

    body = HumanBody()
    rng = np.random.default_rng(23)
    R = 3
    for f, (kp, kv) in enumerate(_rate_frames(rng, body)):
        kpv = np.stack([kp, kv])
        Tb, Vb, okb = np.zeros((R, 8, 4, 4)), np.zeros((R, 2, 8, 3)), np.zeros((R, 8), bool)
        body.fill_box_rows(kpv, Tb, Vb, okb, 1, True)
        assert not Tb[[0, 2]].any() and not Vb[[0, 2]].any() and not okb[[0, 2]].any()
        ref = body.box_poses_numpy(kp)
        w_ref = bk.box_rates_py(kp, kv, hb._PROX, hb._DIST, hb._D0, hb._R0, hb._TORSO)
        v_ref = 0.5 * (kv[hb._PROX] + kv[hb._DIST])
        T, V, W, ok = np.empty((8, 4, 4)), np.empty((8, 3)), np.empty((8, 3)), np.empty(8, bool)
        bk.frame_rows_loops(kp, kv, hb._IDX, hb._GEO, T, V, W, ok, True, np.empty((9, 3, 3)))
        one = body.box_poses(kp)
        cases = (
            (Tb[1], Vb[1, 0], Vb[1, 1], okb[1]),  # the block row
            (T, V, W, ok),  # the uncompiled loops
            (one.T, v_ref, body.box_angular_velocities(kp, kv), one.ok),  # the public API
        )
        for T_, V_, W_, ok_ in cases:
            np.testing.assert_array_equal(ok_, ref.ok, err_msg=f"frame {f}")
            np.testing.assert_array_equal(V_, v_ref, err_msg=f"frame {f}")
            np.testing.assert_allclose(T_, ref.T, rtol=0, atol=1e-13, err_msg=f"frame {f}")
            np.testing.assert_allclose(W_, w_ref, rtol=1e-12, atol=1e-12, err_msg=f"frame {f}")
            np.testing.assert_array_equal(T_[~ref.ok], ref.T[~ref.ok], err_msg=f"frame {f}")
            assert not W_[~ref.ok].any(), f"frame {f}"
        Tb2 = np.zeros_like(Tb)
        body.fill_box_rows(kpv, Tb2, Vb, okb, 0, False)  # poses only: same poses
        np.testing.assert_array_equal(Tb2[0], Tb[1], err_msg=f"frame {f}")
