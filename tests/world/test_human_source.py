"""HumanSource: eight box sources, ground truth vs tracked states, FD velocities, dropouts."""

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kssf_qp.errors import ConfigError
from kssf_qp.world import Source
from kssf_qp.world.human import (
    PART_NAMES,
    HumanBody,
    HumanSource,
    KeypointScript,
    TrackerFault,
    TrackerSettings,
)
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX

from .helpers import fd_twist


class RigidSway:
    """The neutral body turned by yaw(t) = A sin(w t) about z and translated by p(t):
    every box then moves rigidly, so its true twist is known in closed form."""

    A, W = 0.5, 1.3

    def __init__(self):
        self.kp0 = HumanBody().neutral_keypoints()

    def yaw(self, t):
        return self.A * np.sin(self.W * t), self.A * self.W * np.cos(self.W * t)

    def p(self, t):
        return np.array([0.3 * np.sin(0.9 * t), 0.2 * t, 0.05 * t * t])

    def pdot(self, t):
        return np.array([0.27 * np.cos(0.9 * t), 0.2, 0.1 * t])

    def positions(self, t):
        R = Rotation.from_rotvec([0, 0, self.yaw(t)[0]]).as_matrix()
        return self.kp0 @ R.T + self.p(t)

    def velocities(self, t):
        th, thd = self.yaw(t)
        R = Rotation.from_rotvec([0, 0, th]).as_matrix()
        return np.cross([0, 0, thd], self.kp0 @ R.T) + self.pdot(t)

    def true_twist(self, origin0, t):
        """Twist of a box whose origin in the neutral pose is origin0."""
        th, thd = self.yaw(t)
        R = Rotation.from_rotvec([0, 0, th]).as_matrix()
        return np.cross([0, 0, thd], R @ origin0) + self.pdot(t), np.array([0, 0, thd])


def test_parts_are_sources_with_names_kinds_and_box_geometry():
    h = HumanSource(KeypointScript(HumanBody().neutral_keypoints()), gamma=2.0, name="op")
    assert [s.name for s in h.sources] == [f"op.{p}" for p in PART_NAMES]
    assert "op.forearm_right" in h.part_names
    for s in h.sources:
        assert isinstance(s, Source) and s.kind == "human"
        kind, size = s.geometry()
        assert kind == "box" and np.allclose(size, h.body.size(s.part))
        st = s.state(0.5)
        assert st.kind == "human" and st.name == s.name and st.kinetic is False
        np.testing.assert_allclose(np.ptp(st.field.vertices, axis=0), size)
    boxes = h.true_boxes(0.5)
    assert [b.name for b in boxes] == list(h.part_names) and len(boxes) == 8
    np.testing.assert_allclose(h.sources[3].true_pose(0.5), boxes[3].T_wl)


def test_ideal_tracking_gives_the_true_twists():
    m = RigidSway()
    h = HumanSource(m, gamma=2.0, tracker=None)
    origins0 = [b.T_wl[:3, 3] for b in HumanSource(m, 2.0, tracker=None).true_boxes(0.0)]
    for t in (0.3, 1.1, 2.7):
        states, boxes = h.states(t), h.true_boxes(t)
        for i, (st, b) in enumerate(zip(states, boxes, strict=True)):
            assert st.valid
            np.testing.assert_allclose(st.T_wl, b.T_wl, atol=1e-14)
            v, w = m.true_twist(origins0[i], t)
            np.testing.assert_allclose(st.v_o, v, atol=1e-9, err_msg=f"{b.name} t={t}")
            np.testing.assert_allclose(st.omega, w, atol=1e-6, err_msg=f"{b.name} t={t}")
            v_fd, w_fd = fd_twist(lambda tt, i=i: h.true_boxes(tt)[i].T_wl, t)
            np.testing.assert_allclose(st.v_o, v_fd, atol=1e-6)
            np.testing.assert_allclose(st.omega, w_fd, atol=1e-6)


def test_tracked_pose_is_the_truth_at_capture_time_with_latency():
    m = RigidSway()
    h = HumanSource(m, 2.0, tracker=TrackerSettings(rate_hz=30.0, latency_s=0.06))
    for t in (0.5, 1.234, 2.0):
        k = int(np.floor((t - 0.06) * 30 + 1e-9))
        for st, b in zip(h.states(t), h.true_boxes(k / 30), strict=True):
            np.testing.assert_allclose(st.T_wl, b.T_wl, atol=1e-12, err_msg=f"t={t}")


def test_fd_velocities_converge_to_the_true_velocity_without_noise():
    """Backward differences of consecutive tracked frames: error O(dt) against the truth
    at the newest capture time, O(dt^2) against the truth at the two captures' midpoint."""
    m = RigidSway()
    origins0 = [b.T_wl[:3, 3] for b in HumanSource(m, 2.0, tracker=None).true_boxes(0.0)]
    err_now, err_mid = [], []
    rates = [30.0, 60.0, 120.0, 240.0]
    for rate in rates:
        h = HumanSource(m, 2.0, tracker=TrackerSettings(rate_hz=rate))
        e1 = e2 = 0.0
        for t in np.linspace(0.5, 3.0, 11):
            rd = h.tracker.read(t)
            tk, tj = rd.latest.t_capture, rd.previous.t_capture
            for i, st in enumerate(h.states(t)):
                v_now, w_now = m.true_twist(origins0[i], tk)
                v_mid, w_mid = m.true_twist(origins0[i], 0.5 * (tk + tj))
                e1 = max(e1, np.linalg.norm(st.v_o - v_now), np.linalg.norm(st.omega - w_now))
                e2 = max(e2, np.linalg.norm(st.v_o - v_mid), np.linalg.norm(st.omega - w_mid))
        err_now.append(e1)
        err_mid.append(e2)
    msg = f"rates={rates} err_now={err_now} err_mid={err_mid}"
    for a, b in itertools.pairwise(err_now):
        assert 1.6 < a / b < 2.5, msg  # first order
    for a, b in itertools.pairwise(err_mid):
        assert 3.0 < a / b < 5.0, msg  # second order (central in time)
    assert err_now[-1] < 5e-3 and err_mid[-1] < 1e-4, msg


def test_dropout_marks_every_part_invalid_after_the_timeout_and_recovers():
    m = RigidSway()
    s = TrackerSettings(faults=(TrackerFault("nan", 1.0, 1.5, ("wrist_left",)),))
    h = HumanSource(m, 2.0, tracker=s)
    assert all(st.valid for st in h.states(1.05))  # held (last frame 0.9667 s)
    held = h.states(1.05)[0].T_wl
    for t in (1.07, 1.3, 1.49):
        sts = h.states(t)
        assert not any(st.valid for st in sts), t
        for st in sts:
            assert np.all(np.isfinite(st.T_wl)) and np.all(np.isfinite(st.v_o))
        np.testing.assert_array_equal(sts[0].T_wl, held)  # last valid pose is held
    assert all(st.valid for st in h.states(1.5))


def test_before_the_first_frame_the_initial_pose_is_reported_invalid():
    m = RigidSway()
    h = HumanSource(m, 2.0, tracker=TrackerSettings(latency_s=0.1))
    sts = h.states(0.05)
    assert not any(st.valid for st in sts)
    for st, b in zip(sts, h.true_boxes(0.0), strict=True):
        np.testing.assert_allclose(st.T_wl, b.T_wl)
        assert not st.v_o.any()


def test_noise_makes_velocity_estimates_noisy_but_seeded():
    m = RigidSway()
    a = HumanSource(m, 2.0, tracker=TrackerSettings(noise_std_m=0.01, seed=3))
    b = HumanSource(m, 2.0, tracker=TrackerSettings(noise_std_m=0.01, seed=3))
    sa, sb = a.states(1.0), b.states(1.0)
    np.testing.assert_array_equal(sa[1].v_o, sb[1].v_o)
    ideal = HumanSource(m, 2.0, tracker=TrackerSettings()).states(1.0)
    # 1 cm noise differenced over 1/30 s: order 0.01 * sqrt(2) * 30 ~ 0.4 m/s
    assert np.linalg.norm(sa[1].v_o - ideal[1].v_o) > 0.05


# ---- config ------------------------------------------------------------------------

FULL = {
    "type": "human",
    "name": "operator",
    "body": {"stature_m": 1.8, "sizes": {"forearm_right": [0.09, 0.09, 0.27]}},
    "placement": {"position": [1.2, 0.0, 0.0], "rpy": [0.0, 0.0, np.pi]},
    "motion": {
        "type": "script",
        "keypoints": {
            "hand_right": [{"t": 1.0, "position": [0.6, -0.2, 1.3]}],
            "wrist_right": [{"t": 1.0, "position": [0.45, -0.2, 1.25]}],
        },
        "translation": [{"t": 2.0, "offset": [-0.3, 0.0, 0.0]}],
        "accel_fraction": 0.3,
    },
    "tracker": {"rate_hz": 30, "latency_s": 0.03, "noise_std_m": 0.0, "seed": 2},
    "kinetic": True,
}


def test_from_config_full_example():
    h = HumanSource.from_config(FULL, "sources[2]", gamma=2.75)
    assert h.name == "operator" and h.kinetic and h.tracker.settings.latency_s == 0.03
    assert h.body.size("forearm_right")[2] == 0.27
    # placement: the person stands at x = 1.2 facing -x; after the script the right hand
    # is 0.6 m in front of them (towards -x) and the body moved 0.3 m towards -x
    hand = h.motion.positions(5.0)[KEYPOINT_INDEX["hand_right"]]
    np.testing.assert_allclose(hand, [1.2 - 0.6 - 0.3, 0.2, 1.3], atol=1e-12)
    assert HumanSource.from_config({}, "s", 1.0).tracker is not None
    assert HumanSource.from_config({"tracker": None}, "s", 1.0).tracker is None


def test_from_config_csv_motion(tmp_path):
    from kssf_qp.world.human import KeypointRecording

    rec = KeypointRecording.record(RigidSway(), 1.0)
    rec.to_csv(tmp_path / "walk.csv")
    h = HumanSource.from_config(
        {"motion": {"type": "csv", "file": "walk.csv"}}, "s", 1.0, base_dir=tmp_path
    )
    np.testing.assert_allclose(h.motion.positions(0.5), rec.positions(0.5))


@pytest.mark.parametrize(
    "patch, path, text",
    [
        ({"motion": {"type": "script",
                     "keypoints": {"hand_rigth": [{"t": 1, "position": [0, 0, 0]}]}}},
         "sources[2].motion.keypoints.hand_rigth", "valid keypoints: head"),
        ({"motion": {"type": "script", "keypoints": {"head": [{"t": 1, "pos": [0, 0, 0]}]}}},
         "sources[2].motion.keypoints.head[0].pos", "allowed: t, position"),
        ({"motion": {"type": "dance"}}, "sources[2].motion.type", "static, script, csv"),
        ({"motion": {"type": "csv", "file": "none.csv"}}, "sources[2].motion.file", "no such"),
        ({"body": {"sizes": {"forearm_right": [0.1, 0.1, -0.2]}}},
         "sources[2].body.sizes.forearm_right", "> 0"),
        ({"tracker": {"rate_hz": -30}}, "sources[2].tracker.rate_hz", "> 0"),
        ({"placement": {"position": [0, 0]}}, "sources[2].placement.position", "shape"),
        ({"colour": "red"}, "sources[2].colour", "allowed: type, name, body"),
        ({"kinetic": "no"}, "sources[2].kinetic", "true or false"),
        ({"motion": {"type": "script", "accel_fraction": 0.9}}, "sources[2].motion.accel_fraction",
         "(0, 0.5]"),
    ],
)  # fmt: skip
def test_from_config_errors_name_the_key_path(patch, path, text, tmp_path):
    with pytest.raises(ConfigError) as info:
        HumanSource.from_config(FULL | patch, "sources[2]", gamma=2.75, base_dir=tmp_path)
    assert info.value.path == path, str(info.value)
    assert text in str(info.value)


def test_keypoints_for_viz():
    m = RigidSway()
    h = HumanSource(m, 2.0, tracker=TrackerSettings(latency_s=0.1))
    assert h.tracked_keypoints(0.05) is None
    np.testing.assert_allclose(h.tracked_keypoints(1.0), m.positions(27 / 30))
    np.testing.assert_allclose(h.true_keypoints(1.0), m.positions(1.0))


def test_tracked_states_memo_matches_a_fresh_evaluation():
    """States reused while the tracker reading is unchanged equal a from-scratch evaluation
    at every tick (forward ticks, a dropout, jumps back in time)."""
    m = RigidSway()
    s = TrackerSettings(noise_std_m=0.005, seed=4,
                        faults=(TrackerFault("nan", 0.6, 0.75, ("elbow_right",)),))  # fmt: skip
    h = HumanSource(m, 2.0, tracker=s)
    rng = np.random.default_rng(61)
    ts = np.r_[np.arange(0.0, 1.2, 0.004), rng.uniform(0.0, 1.2, 40)]
    for t in ts:
        got = h.states(float(t))
        fresh = HumanSource(m, 2.0, tracker=s).states(float(t))
        for a, b in zip(got, fresh, strict=True):
            assert a.valid == b.valid, f"{a.name} t={t}"
            for x, y in ((a.T_wl, b.T_wl), (a.v_o, b.v_o), (a.omega, b.omega)):
                np.testing.assert_array_equal(x, y, err_msg=f"{a.name} t={t}")


@pytest.mark.parametrize("tracked", [True, False])
def test_states_and_true_poses_are_read_only_and_never_change(tracked):
    """The state arrays (views of per-frame / per-instant arrays) and the true poses are
    read-only, and what was handed out at one tick is unchanged after many later ticks."""
    m = RigidSway()
    s = TrackerSettings(noise_std_m=0.005, seed=2) if tracked else None
    h = HumanSource(m, 2.0, tracker=s)
    ts = np.arange(0.0, 1.0, 0.004)
    kept = [(h.states(float(t)), [p.true_pose(float(t)) for p in h.sources]) for t in ts]
    copies = [([(np.array(x.T_wl), np.array(x.v_o), np.array(x.omega)) for x in st],
               [np.array(T) for T in tp]) for st, tp in kept]  # fmt: skip
    for t in ts[::-1]:
        h.states(float(t) + 0.5)
        h.true_boxes(float(t) + 0.5)
    for t, (st, tp), (cst, ctp) in zip(ts, kept, copies, strict=True):
        for x, c in zip(st, cst, strict=True):
            for a, b in zip((x.T_wl, x.v_o, x.omega), c, strict=True):
                np.testing.assert_array_equal(a, b, err_msg=f"{x.name} t={t}")
                with pytest.raises(ValueError):
                    a[...] = 0.0
        for a, b in zip(tp, ctp, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"true pose t={t}")
            with pytest.raises(ValueError):
                a[...] = 0.0


@pytest.mark.parametrize("tracked", [True, False])
def test_ground_truth_blocks_match_a_fresh_evaluation(tracked):
    """The per-instant ground truth (block rows, memo shared by states, true_states and
    true_pose) equals box_poses / box_angular_velocities of the true keypoints, across
    block boundaries, repeated instants and either call order."""
    from kssf_qp.world.human import human_source as hs

    m = RigidSway()
    s = TrackerSettings(noise_std_m=0.005, seed=2) if tracked else None
    h = HumanSource(m, 2.0, tracker=s)
    body = h.body
    ts = np.r_[np.arange(0.0, 0.4, 0.004), 0.2, 0.2, 0.1]
    for j, t in enumerate(ts):
        t = float(t)
        if j % 3 == 0:
            poses = [p.true_pose(t) for p in h.sources]
            states = h.true_states(t)
        else:
            states = h.true_states(t)
            poses = [p.true_pose(t) for p in h.sources]
        kp, kv = m.positions(t), m.velocities(t)
        ref = body.box_poses(kp)
        w = body.box_angular_velocities(kp, kv)
        for i, (st, T) in enumerate(zip(states, poses, strict=True)):
            assert st.T_wl is T or np.array_equal(st.T_wl, T)
            np.testing.assert_array_equal(T, ref.T[i], err_msg=f"t={t}")
            np.testing.assert_array_equal(st.omega, w[i], err_msg=f"t={t}")
            np.testing.assert_array_equal(st.v_o, 0.5 * (kv[hs._PROX[i]] + kv[hs._DIST[i]]))
            assert st.valid == bool(ref.ok[i])
            assert h.true_boxes(t)[i].T_wl is T
