"""Tracker model: latency, seeded noise, hold-until-timeout semantics, faults."""

import numpy as np
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.world.human.body import HumanBody
from kssf_qp.world.human.tracker import Tracker, TrackerFault, TrackerSettings


class LinearMotion:
    """Keypoints drifting at constant velocity: the capture time is readable from a frame."""

    def __init__(self):
        self.kp0 = HumanBody().neutral_keypoints()
        self.vel = np.zeros_like(self.kp0)
        self.vel[:, 0] = 1.0  # 1 m/s along x: x offset [m] == time [s]

    def positions(self, t):
        return self.kp0 + t * self.vel

    def velocities(self, t):
        return self.vel.copy()


def _captured_at(frame, motion):
    return float(np.mean(frame.keypoints[:, 0] - motion.kp0[:, 0]))


@pytest.mark.parametrize("latency", [0.0, 0.05, 0.137])
def test_latency_delays_by_the_stated_time(latency):
    m = LinearMotion()
    tr = Tracker(m, TrackerSettings(rate_hz=30.0, latency_s=latency, tracking_timeout_s=0.2))
    rng = np.random.default_rng(3)
    for t in rng.uniform(latency, 3.0, 50):
        rd = tr.read(t)
        k = int(np.floor((t - latency) * 30.0 + 1e-9))
        assert rd.latest.index == k, (t, latency)
        assert rd.latest.t_capture == pytest.approx(k / 30.0)
        assert rd.latest.t_arrival == pytest.approx(k / 30.0 + latency)
        assert _captured_at(rd.latest, m) == pytest.approx(k / 30.0, abs=1e-12)
        assert t - latency - 1 / 30 < rd.latest.t_capture <= t - latency + 1e-9
        assert rd.previous.index == k - 1 if k >= 1 else rd.previous is None
    if latency > 0:
        early = tr.read(latency * 0.5)
        assert early.latest is None and not early.valid


def test_noise_is_seeded_gaussian_and_reproducible():
    m = LinearMotion()
    s = TrackerSettings(noise_std_m=0.01, seed=5)
    a, b = Tracker(m, s), Tracker(m, s)
    other = Tracker(m, TrackerSettings(noise_std_m=0.01, seed=6))
    np.testing.assert_array_equal(a.read(1.0).latest.keypoints, b.read(1.0).latest.keypoints)
    assert not np.allclose(a.read(1.0).latest.keypoints, other.read(1.0).latest.keypoints)
    # the same frame gets the same noise whatever order it is asked in
    late_first = Tracker(m, s)
    late_first.read(2.0)
    np.testing.assert_array_equal(late_first.frame(3).keypoints, a.frame(3).keypoints)
    err = np.stack([a.frame(k).keypoints - m.positions(k / 30) for k in range(200)])
    assert abs(err.mean()) < 0.001
    assert err.std() == pytest.approx(0.01, rel=0.05)


def test_nan_window_hold_then_invalid_then_fresh():
    """NaN frames captured in [1.0, 1.5): last valid frame k=29 (t=0.9667) is held until
    0.9667 + 0.1, then invalid until frame k=45 (t=1.5) arrives."""
    m = LinearMotion()
    tr = Tracker(m, TrackerSettings(faults=(TrackerFault("nan", 1.0, 1.5),)))
    last = 29 / 30
    for t in (1.0, 1.03, last + 0.0999):
        rd = tr.read(t)
        assert rd.valid and rd.latest.index == 29, t
    for t in (last + 0.1001, 1.2, 1.4999):
        rd = tr.read(t)
        assert not rd.valid and rd.latest.index == 29, t
    rd = tr.read(1.5)
    assert rd.valid and rd.latest.index == 45 and rd.previous.index == 29


def test_single_keypoint_nan_spoils_the_frame():
    m = LinearMotion()
    tr = Tracker(m, TrackerSettings(faults=(TrackerFault("nan", 1.0, 2.0, ("elbow_left",)),)))
    assert not tr.read(1.5).valid
    assert (
        np.isnan(tr.frame(40).keypoints[5]).all() and np.isfinite(tr.frame(40).keypoints[6]).all()
    )


def test_one_dropped_frame_is_tolerated():
    m = LinearMotion()
    tr = Tracker(m, TrackerSettings(faults=(TrackerFault("nan", 1.0, 1.01),)))  # frame 30 only
    for t in np.arange(0.9, 1.2, 0.004):
        assert tr.read(t).valid, t


def test_freeze_with_latency_uses_arrival_times():
    m = LinearMotion()
    s = TrackerSettings(latency_s=0.05, faults=(TrackerFault("freeze", 2.0, 3.0),))
    tr = Tracker(m, s)
    # last frame arriving before 2.0: capture k with k/30 + 0.05 < 2.0 -> k = 58
    k_last = 58
    assert tr.read(1.999).latest.index == k_last
    arrival = k_last / 30 + 0.05
    assert tr.read(arrival + 0.099).valid
    assert not tr.read(arrival + 0.101).valid
    assert not tr.read(2.9).valid and tr.read(2.9).latest.index == k_last
    rd = tr.read(3.02)  # first frame arriving after the freeze: k = 89 at 89/30 + 0.05
    assert rd.valid and rd.latest.index == 89 and rd.latest.t_arrival >= 3.0


def test_settings_and_fault_validation():
    with pytest.raises(ConfigError, match="rate_hz: must be > 0"):
        TrackerSettings(rate_hz=0)
    with pytest.raises(ConfigError, match="latency_s: must be >= 0"):
        TrackerSettings(latency_s=-0.1)
    with pytest.raises(ConfigError, match="tracking_timeout_s"):
        TrackerSettings(tracking_timeout_s=0.0)
    with pytest.raises(ConfigError, match="seed"):
        TrackerSettings(seed=1.5)
    with pytest.raises(ConfigError, match="must be one of nan, freeze"):
        TrackerFault("drop", 0.0, 1.0)
    with pytest.raises(ConfigError, match="t_end: must be > t_start"):
        TrackerFault("nan", 1.0, 1.0)
    with pytest.raises(ConfigError, match="valid keypoints"):
        TrackerFault("nan", 0.0, 1.0, ("nose",))
    with pytest.raises(ConfigError) as info:
        TrackerSettings.from_config(
            {"faults": [{"kind": "nan", "t_start": 2, "t_end": 1}]}, "h.tracker"
        )
    assert info.value.path == "h.tracker.faults[0].t_end"
    with pytest.raises(ConfigError, match="allowed: rate_hz") as info:
        TrackerSettings.from_config({"fps": 30}, "h.tracker")
    assert info.value.path == "h.tracker.fps"
    with pytest.raises(ConfigError) as info:
        TrackerSettings.from_config({"noise_std_m": -1}, "h.tracker")
    assert info.value.path == "h.tracker.noise_std_m"
    s = TrackerSettings.from_config(
        {
            "rate_hz": 60,
            "latency_s": 0.02,
            "faults": [{"kind": "freeze", "t_start": 1, "t_end": 2}],
        },
        "h.tracker",
    )
    assert s.rate_hz == 60 and s.faults[0].kind == "freeze"


def test_running_before_start_has_frames_at_t0():
    """A tracker switched on before the run delivers valid data from the first tick."""
    m = LinearMotion()
    s = TrackerSettings(rate_hz=30.0, latency_s=0.05, noise_std_m=0.002,
                        running_before_start=True)
    rd = Tracker(m, s).read(0.0)
    assert rd.valid and rd.latest.index < 0 and rd.previous.index == rd.latest.index - 1
    assert rd.latest.t_arrival <= 0.0
    cold = Tracker(m, TrackerSettings(rate_hz=30.0, latency_s=0.05)).read(0.0)
    assert cold.latest is None and not cold.valid


def test_read_memo_equals_a_fresh_tracker():
    """read() reuses the frame search while (newest index, oldest index) is unchanged:
    readings equal a fresh tracker's, forward, with faults and jumping back in time."""
    body = HumanBody()
    kp0 = body.neutral_keypoints()

    class Sway:
        def positions(self, t):
            return kp0 + np.array([0.1 * np.sin(t), 0.05 * t, 0.0])

        def velocities(self, t):
            return np.tile([0.1 * np.cos(t), 0.05, 0.0], (len(kp0), 1))

    m = Sway()
    s = TrackerSettings(rate_hz=30.0, latency_s=0.05, noise_std_m=0.01, seed=5,
                        tracking_timeout_s=0.05, history_s=0.3,
                        faults=(TrackerFault("nan", 0.5, 0.7, ("neck",)),
                                TrackerFault("freeze", 1.0, 1.2)))  # fmt: skip
    tr = Tracker(m, s)
    rng = np.random.default_rng(8)
    for t in np.r_[np.arange(0.0, 1.6, 0.004), rng.uniform(-0.2, 1.6, 60)]:
        got, ref = tr.read(float(t)), Tracker(m, s).read(float(t))
        assert got.t == ref.t and got.valid == ref.valid and type(got.valid) is bool
        for a, b in ((got.latest, ref.latest), (got.previous, ref.previous)):
            assert (a is None) == (b is None), f"t={t}"
            if a is not None:
                assert a.index == b.index, f"t={t}"
                assert np.array_equal(a.keypoints, b.keypoints, equal_nan=True), f"t={t}"
