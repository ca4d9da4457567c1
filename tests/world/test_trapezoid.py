"""Trapezoidal profile: exact arrival, limits respected, continuity, derivatives by FD."""

import numpy as np
import pytest

from kssf_qp.errors import ConfigError, KssfError
from kssf_qp.world.trapezoid import TrapezoidProfile, check_times, waypoint_phase


def _boundaries(p):
    return [p.t_acc, p.t_acc + p.t_flat, p.duration]


@pytest.mark.parametrize("seed", range(5))
def test_from_limits_reaches_goal_within_limits(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        d, v, a = rng.uniform(0.01, 2.0), rng.uniform(0.05, 2.0), rng.uniform(0.1, 5.0)
        p = TrapezoidProfile.from_limits(d, v, a)
        msg = f"seed={seed} d={d} v_max={v} a_max={a}"
        assert p.position(p.duration) == pytest.approx(d, abs=1e-12), msg
        assert p.position(p.duration + 1.0) == d, msg
        assert p.position(-0.5) == 0.0 and p.velocity(-0.5) == 0.0, msg
        tau = np.linspace(-0.1, p.duration + 0.1, 2001)
        vel = p.velocity(tau)
        assert np.all(vel <= v * (1 + 1e-12)) and np.all(vel >= 0), msg
        assert np.all(np.abs(p.acceleration(tau)) <= a * (1 + 1e-12)), msg
        # time-optimal closed form of the duration
        T_expected = d / v + v / a if d >= v * v / a else 2 * np.sqrt(d / a)
        assert p.duration == pytest.approx(T_expected, rel=1e-12), msg


@pytest.mark.parametrize("seed", range(3))
def test_velocity_is_derivative_of_position_and_integrates_back(seed):
    rng = np.random.default_rng(seed)
    d, v, a = rng.uniform(0.1, 1.0), rng.uniform(0.1, 1.0), rng.uniform(0.5, 3.0)
    p = TrapezoidProfile.from_limits(d, v, a)
    h = 1e-6
    tau = rng.uniform(0.0, p.duration, 200)
    fd = (p.position(tau + h) - p.position(tau - h)) / (2 * h)
    np.testing.assert_allclose(p.velocity(tau), fd, atol=1e-6, err_msg=f"seed={seed}")
    # acceleration vs FD of velocity away from the phase switches
    far = np.min(np.abs(tau[:, None] - np.array([0.0, *_boundaries(p)])[None]), axis=1) > 1e-4
    fda = (p.velocity(tau + h) - p.velocity(tau - h)) / (2 * h)
    np.testing.assert_allclose(p.acceleration(tau)[far], fda[far], atol=1e-5)
    # independent numerics: trapezoid-rule integral of velocity equals position
    grid = np.linspace(0.0, p.duration, 200001)
    integral = np.concatenate(
        [[0.0], np.cumsum(np.diff(grid) * 0.5 * (p.velocity(grid)[1:] + p.velocity(grid)[:-1]))]
    )
    np.testing.assert_allclose(integral, p.position(grid), atol=1e-9)


def test_continuity_at_phase_switches():
    for p in (
        TrapezoidProfile.from_limits(1.0, 0.5, 1.0),
        TrapezoidProfile.from_limits(0.1, 1.0, 1.0),
    ):
        for tb in [0.0, *_boundaries(p)]:
            e = 1e-9
            assert abs(p.position(tb + e) - p.position(tb - e)) < 1e-8, (p, tb)
            assert abs(p.velocity(tb + e) - p.velocity(tb - e)) < 1e-8, (p, tb)


def test_triangular_case_peak_velocity():
    p = TrapezoidProfile.from_limits(0.1, 1.0, 2.0)  # v_max^2/a_max = 0.5 > 0.1: triangle
    assert p.t_flat == 0.0
    assert p.v_peak == pytest.approx(np.sqrt(0.1 * 2.0))
    assert p.velocity(p.t_acc) == pytest.approx(p.v_peak)
    assert p.v_peak < 1.0


def test_zero_distance_is_at_rest():
    p = TrapezoidProfile.from_limits(0.0, 1.0, 1.0)
    assert p.duration == 0.0 and p.position(1.0) == 0.0 and p.velocity(0.0) == 0.0


@pytest.mark.parametrize("f", [0.1, 0.25, 0.5])
def test_from_duration_arrives_exactly_on_time(f):
    p = TrapezoidProfile.from_duration(0.7, 2.0, f)
    assert p.duration == pytest.approx(2.0)
    assert p.position(2.0) == pytest.approx(0.7, abs=1e-12)
    assert p.position(1.0) == pytest.approx(0.35, abs=1e-12)  # symmetric profile
    assert p.t_acc == pytest.approx(f * 2.0)
    assert p.v_peak == pytest.approx(0.7 / (2.0 * (1 - f)))
    assert p.velocity(2.0 - 1e-12) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "call, where",
    [
        (lambda: TrapezoidProfile.from_limits(1.0, 0.0, 1.0), "v_max"),
        (lambda: TrapezoidProfile.from_limits(1.0, -1.0, 1.0), "v_max"),
        (lambda: TrapezoidProfile.from_limits(1.0, 1.0, 0.0), "a_max"),
        (lambda: TrapezoidProfile.from_limits(-1.0, 1.0, 1.0), "distance"),
        (lambda: TrapezoidProfile.from_limits(float("nan"), 1.0, 1.0), "distance"),
        (lambda: TrapezoidProfile.from_duration(1.0, 0.0), "duration"),
        (lambda: TrapezoidProfile.from_duration(1.0, 1.0, 0.6), "accel_fraction"),
        (lambda: check_times([0.0, 1.0, 1.0]), "times"),
        (lambda: check_times([]), "times"),
    ],
)
def test_bad_inputs_raise_config_errors(call, where):
    with pytest.raises(ConfigError) as info:
        call()
    assert info.value.path == where
    assert isinstance(info.value, KssfError)


def test_v_max_message_says_what_is_allowed():
    with pytest.raises(ConfigError, match=r"v_max: must be > 0, got -2"):
        TrapezoidProfile.from_limits(1.0, -2.0, 1.0)


def test_waypoint_phase_holds_and_is_continuous():
    times = check_times([1.0, 2.0, 4.0])
    assert waypoint_phase(times, 0.0) == (0, 0.0, 0.0)
    assert waypoint_phase(times, 5.0) == (1, 1.0, 0.0)
    ph = waypoint_phase(times, 1.5)
    assert ph.index == 0 and ph.s == pytest.approx(0.5)
    before, after = waypoint_phase(times, 2.0 - 1e-9), waypoint_phase(times, 2.0 + 1e-9)
    assert before.s == pytest.approx(1.0, abs=1e-8) and after.s == pytest.approx(0.0, abs=1e-8)
    assert abs(before.s_dot) < 1e-6 and abs(after.s_dot) < 1e-6


def test_timeline_phase_is_waypoint_phase_bit_for_bit():
    from kssf_qp.world.trapezoid import WaypointTimeline

    rng = np.random.default_rng(31)
    for m in (1, 2, 5):
        times = np.cumsum(rng.uniform(0.1, 2.0, size=m)) - 0.5
        af = float(rng.uniform(0.05, 0.5))
        tl = WaypointTimeline(times, af)
        for t in np.r_[rng.uniform(times[0] - 1, times[-1] + 1, 200), times]:
            got, ref = tl.phase(float(t)), waypoint_phase(times, float(t), af)
            assert got == ref, f"times={times.tolist()} af={af} t={t}: {got} != {ref}"


@pytest.mark.parametrize("limits", [(0.9, 0.5, 1.0), (0.1, 0.5, 1.0), (0.0, 0.5, 1.0)])
def test_scalar_path_equals_the_vectorised_path_bit_for_bit(limits):
    """``scalars`` (the per-tick path) == ``position``/``velocity`` on arrays, exactly."""
    prof = TrapezoidProfile.from_limits(*limits)
    taus = np.r_[np.linspace(-0.2, prof.duration + 0.2, 997), prof.t_acc, prof.duration]
    s_vec, v_vec = prof.position(taus), prof.velocity(taus)
    for tau, s, v in zip(taus, s_vec, v_vec, strict=True):
        assert prof.scalars(float(tau)) == (s, v), f"limits={limits} tau={tau}"
