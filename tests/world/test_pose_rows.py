"""The per-tick pose rows of the rigid motions: numba kernel vs numpy reference, closed forms
against scipy rotations, rows never rewritten, fast state construction and t checks."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kssf_qp.errors import ConfigError
from kssf_qp.field import SafetyField
from kssf_qp.world import BoxSource, ConstantTwist, LinearTrapezoid, SourceState, Waypoints
from kssf_qp.world._pose_rows import _fill_row_loops, fill_row, fill_row_numpy
from kssf_qp.world.source import state_factory

from .helpers import random_pose


@pytest.mark.parametrize("seed", range(4))
def test_fill_row_kernel_matches_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    S = 3
    P = rng.normal(size=(S, 5, 4, 4))
    for _ in range(20):
        seg = int(rng.integers(S))
        th, c, k_w = rng.normal(size=3) * [3.0, 2.0, 1.5]
        B = np.full((4, 6, 4), np.nan)
        ref = np.full((4, 6, 4), np.nan)
        fill_row(P, seg, th, c, k_w, B, 2)
        fill_row_numpy(P, seg, th, c, k_w, ref, 2)
        msg = f"seed={seed} seg={seg} th={th} c={c} k_w={k_w}"
        np.testing.assert_allclose(B[2], ref[2], rtol=1e-14, atol=1e-14, err_msg=msg)
        assert np.isnan(B[[0, 1, 3]]).all(), msg  # only row 2 written
        loops = np.full((4, 6, 4), np.nan)
        _fill_row_loops(P, seg, th, c, k_w, loops, 2)  # the kernel's source, uncompiled
        np.testing.assert_allclose(loops[2], ref[2], rtol=1e-14, atol=1e-14, err_msg=msg)


@pytest.mark.parametrize("seed", range(3))
def test_constant_twist_is_the_closed_form(seed):
    """R(t) = exp([omega]x dt) R0 (scipy), p = p0 + v dt, also far from t0 (|omega dt| >> pi)."""
    rng = np.random.default_rng(seed)
    T0, v, w = random_pose(rng), rng.normal(size=3), rng.normal(size=3)
    m = ConstantTwist(T0, v, w, t0=0.7)
    for t in np.r_[rng.uniform(-5, 5, 20), 0.7, 1e3]:
        dt = t - 0.7
        s = m.sample(float(t))
        R = Rotation.from_rotvec(w * dt).as_matrix() @ T0[:3, :3]
        msg = f"seed={seed} t={t}"
        np.testing.assert_allclose(s.T_wl[:3, :3], R, atol=1e-12 * max(1.0, abs(dt)), err_msg=msg)
        np.testing.assert_allclose(s.T_wl[:3, 3], T0[:3, 3] + v * dt, atol=1e-12, err_msg=msg)
        np.testing.assert_array_equal(s.T_wl[3], [0.0, 0.0, 0.0, 1.0])
        np.testing.assert_array_equal(s.v_o, v)
        np.testing.assert_array_equal(s.omega, w)


def test_zero_omega_constant_twist_keeps_the_rotation_exactly():
    T0 = random_pose(np.random.default_rng(3))
    m = ConstantTwist(T0, [0.1, -0.2, 0.3], [0.0, 0.0, 0.0])
    for t in (0.0, 0.4, 17.0):
        np.testing.assert_array_equal(m.sample(t).T_wl[:3, :3], T0[:3, :3])


def test_waypoint_segment_is_the_closed_form():
    rng = np.random.default_rng(7)
    T0 = random_pose(rng)
    T1 = np.eye(4)
    phi = np.array([0.3, -1.1, 0.6])
    T1[:3, :3] = T0[:3, :3] @ Rotation.from_rotvec(phi).as_matrix()
    T1[:3, 3] = T0[:3, 3] + [0.2, 0.1, -0.4]
    m = Waypoints([T0, T1], [1.0, 3.0], accel_fraction=0.25)
    for t in rng.uniform(1.0, 3.0, 20):
        ph = m._timeline.phase(float(t))
        s = m.sample(float(t))
        R = T0[:3, :3] @ Rotation.from_rotvec(ph.s * phi).as_matrix()
        np.testing.assert_allclose(s.T_wl[:3, :3], R, atol=1e-13, err_msg=f"t={t}")
        np.testing.assert_allclose(s.omega, ph.s_dot * T0[:3, :3] @ phi, atol=1e-13)


@pytest.mark.parametrize("motion_kind", ["constant_twist", "linear_trapezoid", "waypoints"])
def test_rows_handed_out_are_never_rewritten(motion_kind):
    """More samples than one block holds: every sample kept stays what it was, read-only."""
    rng = np.random.default_rng(11)
    T0 = random_pose(rng)
    if motion_kind == "constant_twist":
        m = ConstantTwist(T0, [0.1, 0.0, 0.2], [0.3, -0.2, 0.5])
    elif motion_kind == "linear_trapezoid":
        m = LinearTrapezoid(T0, 0.5, 1.0, direction=[1, 0, 0], distance=100.0)
    else:
        m = Waypoints([T0, random_pose(rng), T0], [0.0, 500.0, 1000.0])
    ts = 0.01 + 0.004 * np.arange(300)
    kept = [m.sample(float(t)) for t in ts]
    copies = [tuple(np.array(a) for a in s) for s in kept]
    for t in ts[::-1]:
        m.sample(float(t) + 1.0)
    for t, s, c in zip(ts, kept, copies, strict=True):
        for a, b in zip(s, c, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"{motion_kind} t={t}")
            with pytest.raises(ValueError):
                a[...] = 0.0


def test_state_factory_builds_the_dataclass():
    f = SafetyField.box([0.1, 0.2, 0.3], 1.0)
    T, v, w = np.eye(4), np.zeros(3), np.ones(3)
    make = state_factory("b", "obstacle", f, True)
    a = make(T, v, w)
    b = SourceState("b", "obstacle", f, T, v, w, True)
    assert dataclasses.fields(a) == dataclasses.fields(b)
    for fld in dataclasses.fields(b):
        assert getattr(a, fld.name) is getattr(b, fld.name), fld.name
    assert make(T, v, w, False).valid is False
    assert make(T, v, w).valid is True  # the template is not changed by an invalid state
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.valid = False  # type: ignore[misc]
    assert dataclasses.replace(a, valid=False).valid is False


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "1.0", None, True])
def test_rigid_state_rejects_bad_instants(bad):
    box = BoxSource("b", "obstacle", [0.1, 0.1, 0.1],
                    ConstantTwist(np.eye(4), [0.1, 0, 0], [0, 0, 1.0]), 2.0)  # fmt: skip
    with pytest.raises(ConfigError) as info:
        box.state(bad)
    assert info.value.path == "t"


def test_rigid_state_takes_any_real_instant():
    box = BoxSource("b", "obstacle", [0.1, 0.1, 0.1],
                    ConstantTwist(np.eye(4), [0.1, 0, 0], [0, 0, 1.0]), 2.0)  # fmt: skip
    ref = box.motion.sample(2.0).T_wl
    for t in (2, np.float64(2.0), np.int64(2), 2.0):
        np.testing.assert_array_equal(box.state(t).T_wl, ref, err_msg=repr(t))
