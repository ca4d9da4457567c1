"""Scripted keypoints (trapezoid waypoints, whole-body translation) and CSV recordings."""

import numpy as np
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.world.human.body import HumanBody
from kssf_qp.world.human.keypoint_motion import KeypointRecording, KeypointScript
from kssf_qp.world.human.skeleton import KEYPOINT_INDEX, KEYPOINT_NAMES

HR = KEYPOINT_INDEX["hand_right"]


def _script():
    body = HumanBody()
    kp0 = body.neutral_keypoints()
    goal1 = kp0[HR] + [0.5, 0.0, 0.4]
    goal2 = kp0[HR] + [0.3, -0.2, 0.3]
    return (
        kp0,
        KeypointScript(
            kp0,
            {"hand_right": [(1.0, kp0[HR]), (2.0, goal1), (3.5, goal2)]},
            translation=[(1.0, [0.0, 0.0, 0.0]), (3.0, [-0.4, 0.1, 0.0])],
        ),
        (goal1, goal2),
    )


def test_script_reaches_waypoints_at_their_times():
    kp0, m, (g1, g2) = _script()
    off = lambda t: m.positions(t)[KEYPOINT_INDEX["pelvis"]] - kp0[KEYPOINT_INDEX["pelvis"]]  # noqa: E731
    np.testing.assert_allclose(m.positions(0.5), kp0, atol=1e-14)
    np.testing.assert_allclose(m.positions(2.0)[HR] - off(2.0), g1, atol=1e-12)
    np.testing.assert_allclose(m.positions(3.5)[HR] - off(3.5), g2, atol=1e-12)
    np.testing.assert_allclose(off(3.0), [-0.4, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.positions(9.0)[HR], g2 + np.array([-0.4, 0.1, 0.0]), atol=1e-12)
    # unscripted keypoints only translate
    rest = np.arange(11) != HR
    np.testing.assert_allclose(
        (m.positions(2.3) - m.positions(2.3)[0])[rest], (kp0 - kp0[0])[rest], atol=1e-12
    )
    assert not np.allclose(m.positions(2.3)[HR] - off(2.3), kp0[HR])


@pytest.mark.parametrize("seed", range(2))
def test_script_velocities_vs_fd(seed):
    rng = np.random.default_rng(seed)
    _, m, _ = _script()
    h = 1e-6
    for t in rng.uniform(0, 4, 20):
        fd = (m.positions(t + h) - m.positions(t - h)) / (2 * h)
        np.testing.assert_allclose(m.velocities(t), fd, atol=1e-5, err_msg=f"seed={seed} t={t}")


def test_first_waypoint_after_zero_starts_from_initial_at_zero():
    kp0 = HumanBody().neutral_keypoints()
    m = KeypointScript(kp0, {"head": [(2.0, kp0[0] + [0.2, 0, 0])]}, accel_fraction=0.5)
    assert m.positions(1.0)[0, 0] == pytest.approx(kp0[0, 0] + 0.1)  # symmetric: halfway
    assert m.velocities(1.0)[0, 0] == pytest.approx(0.2)  # triangle peak = 2 d / T


def test_script_bad_inputs():
    kp0 = HumanBody().neutral_keypoints()
    with pytest.raises(ConfigError, match="valid keypoints: head, neck") as info:
        KeypointScript(kp0, {"hand_rigth": [(1.0, [0, 0, 0])]})
    assert info.value.path == "waypoints.hand_rigth"
    with pytest.raises(ConfigError, match="increasing"):
        KeypointScript(kp0, {"head": [(2.0, [0, 0, 1]), (1.0, [0, 0, 2])]})
    with pytest.raises(ConfigError, match=r"shape \(11, 3\)"):
        KeypointScript(kp0[:5])
    with pytest.raises(ConfigError, match="finite"):
        KeypointScript(np.full((11, 3), np.nan))


def test_recording_interpolates_linearly_between_samples():
    times = np.array([0.0, 1 / 30, 2 / 30])
    kp = np.zeros((3, 11, 3))
    kp[1, :, 0] = 0.3
    kp[2, :, 0] = 0.3
    rec = KeypointRecording(times, kp)
    np.testing.assert_allclose(rec.positions(1 / 60)[:, 0], 0.15)
    np.testing.assert_allclose(rec.velocities(1 / 60)[:, 0], 9.0)
    np.testing.assert_allclose(rec.velocities(1.5 / 30)[:, 0], 0.0)
    np.testing.assert_allclose(rec.positions(-1.0), kp[0])
    np.testing.assert_allclose(rec.positions(5.0), kp[2])
    # control rate 250 Hz: every sample time returns the sample exactly
    for i, t in enumerate(times):
        np.testing.assert_allclose(rec.positions(t), kp[i], atol=1e-15)


def test_csv_round_trip(tmp_path):
    _, m, _ = _script()
    rec = KeypointRecording.record(m, 4.0, rate_hz=30.0)
    assert len(rec.times) == 121 and rec.times[1] == pytest.approx(1 / 30)
    f = tmp_path / "kp.csv"
    rec.to_csv(f)
    back = KeypointRecording.from_csv(f)
    np.testing.assert_array_equal(back.times, rec.times)
    np.testing.assert_array_equal(back.keypoints, rec.keypoints)
    # interpolated to the control rate, the recording follows the script within the
    # linear-interpolation error of 30 Hz samples
    for t in np.arange(0, 4, 0.004):
        np.testing.assert_allclose(back.positions(t), m.positions(t), atol=5e-3)


def test_csv_without_time_column_and_with_placement(tmp_path):
    header = ",".join(f"{n}_{c}" for n in KEYPOINT_NAMES for c in "xyz")
    rows = [",".join(["1.0"] * 33), ",".join(["2.0"] * 33)]
    f = tmp_path / "kp.csv"
    f.write_text("\n".join([header, *rows]) + "\n")
    T = np.eye(4)
    T[:3, 3] = [10.0, 0.0, 0.0]
    rec = KeypointRecording.from_csv(f, rate_hz=10.0, T_wh=T)
    np.testing.assert_allclose(rec.times, [0.0, 0.1])
    np.testing.assert_allclose(rec.positions(0.05)[0], [11.5, 1.5, 1.5])


@pytest.mark.parametrize(
    "mutate, text",
    [
        (lambda h, r: (h.replace("head_x", "nose_x"), r), "unknown column"),
        (lambda h, r: (h.replace(",head_x", ""), [x.split(",", 1)[1] for x in r]), "missing"),
        (lambda h, r: (h, [r[0].replace("0.5", "nan", 1), r[1]]), "non-finite"),
        (lambda h, r: (h, [r[0].replace("0.5", "abc", 1), r[1]]), "not a number"),
        (lambda h, r: (h, [r[1], r[0]]), "increasing"),
        (lambda h, r: (h, [r[0]]), "at least 2 sample rows"),
        (lambda h, r: (h, [r[0] + ",1.0", r[1]]), "values, expected"),
    ],
)
def test_csv_errors_are_config_errors(tmp_path, mutate, text):
    header = "t," + ",".join(f"{n}_{c}" for n in KEYPOINT_NAMES for c in "xyz")
    rows = ["0.0," + ",".join(["0.5"] * 33), "0.1," + ",".join(["0.6"] * 33)]
    h, r = mutate(header, rows)
    f = tmp_path / "bad.csv"
    f.write_text("\n".join([h, *r]) + "\n")
    with pytest.raises(ConfigError, match=text) as info:
        KeypointRecording.from_csv(f, where="sources[0].motion.file")
    assert info.value.path == "sources[0].motion.file"


def test_csv_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such keypoint CSV"):
        KeypointRecording.from_csv(tmp_path / "nope.csv")


def test_batched_script_equals_the_per_keypoint_paths():
    """positions/velocities (all scripted keypoints in one pass, phases memoised per t) equal
    the initial pose with each keypoint's own PointWaypoints plus the translation."""
    m = _script()[1]
    rng = np.random.default_rng(41)
    for t in np.r_[rng.uniform(-1.0, 12.0, 150), 0.0]:
        p_ref = m.initial.copy()
        v_ref = np.zeros_like(p_ref)
        for k, path in m._paths.items():
            p_ref[k], v_ref[k] = path.position(t), path.velocity(t)
        if m._translation is not None:
            p_ref += m._translation.position(t)
            v_ref += m._translation.velocity(t)
        v = m.velocities(t)  # velocities first: the memo must not depend on call order
        p = m.positions(t)
        assert np.array_equal(p, p_ref) and np.array_equal(v, v_ref), f"t={t}"
        p[0] += 1.0  # callers own the returned arrays
        assert np.array_equal(m.positions(t), p_ref), f"t={t}: memo was mutated"


def _script_with_single_points():
    """A script with a one-waypoint keypoint (t <= 0: held), two multi-segment paths
    and a single-offset translation (the m == 1 branches of the kernel)."""
    kp0 = HumanBody().neutral_keypoints()
    return KeypointScript(
        kp0,
        {
            "head": [(0.0, kp0[KEYPOINT_INDEX["head"]] + [0.0, 0.0, 0.01])],
            "hand_left": [(0.5, kp0[KEYPOINT_INDEX["hand_left"]] + [0.2, 0.1, 0.3]),
                          (1.5, kp0[KEYPOINT_INDEX["hand_left"]] - [0.1, 0.0, 0.1]),
                          (1.6, kp0[KEYPOINT_INDEX["hand_left"]])],
            "elbow_right": [(-1.0, kp0[KEYPOINT_INDEX["elbow_right"]]),
                            (2.0, kp0[KEYPOINT_INDEX["elbow_right"]] + [0.0, -0.2, 0.1])],
        },
        translation=[(-0.5, [0.3, -0.2, 0.0])],
        accel_fraction=0.5,
    )  # fmt: skip


@pytest.mark.parametrize("which", ["exp", "single"])
def test_script_kernel_is_bit_identical_to_the_numpy_reference(which):
    """fill / positions / velocities (one compiled call, or its plain-Python loops) give
    exactly the vectorised numpy reference, at waypoint times, inside every phase of the
    trapezoids, before the start and after the end."""
    from kssf_qp.world.human import keypoint_motion as km

    m = _script()[1] if which == "exp" else _script_with_single_points()
    rng = np.random.default_rng(43)
    knots = np.concatenate([q.times for q in m._paths.values()])
    ts = np.r_[rng.uniform(-1.0, 4.0, 300), knots, knots + 1e-12, -3.0, 0.0, 99.0]
    out = np.empty((2, len(KEYPOINT_NAMES), 3))
    loops = np.empty_like(out)
    for t in ts:
        t = float(t)
        p_ref, v_ref = m._positions_numpy(t), m._velocities_numpy(t)
        m.fill(t, out)
        km.script_fill(t, *m._tables, m.initial, loops)  # the uncompiled loops
        for got in (out, loops, np.stack([m.positions(t), m.velocities(t)])):
            assert np.array_equal(got[0], p_ref) and np.array_equal(got[1], v_ref), f"t={t}"
            assert np.array_equal(np.signbit(got), np.signbit(np.stack([p_ref, v_ref])))
