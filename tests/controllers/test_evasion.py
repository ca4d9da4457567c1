"""Evasion hot path vs a per-pair loop (eqs. 3-4, 11) and the static closed form (eq. 7);
the fused numba kernel vs the numpy reference on the real FieldBank."""

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.config import EvasionConfig
from kssf_qp.controllers.safety.evasion import Evasion, _kern
from kssf_qp.field import SafetyField

from .fakes import FakeBank, PointField, SourceState, baxter, box_points, box_source

NUMBA = _kern is not None


def _link_field(name):
    return PointField(box_points((0.08, 0.08, 0.25), n=3), 2.0)


def _real_link_field(name):
    return SafetyField.box((0.08, 0.08, 0.25), 2.0)


def _real_box_source(name, T_wl, size=(0.2, 0.2, 0.2), gamma=3.0, kind="obstacle",
                     v_o=(0, 0, 0), omega=(0, 0, 0), kinetic=True):
    return SourceState(name, kind, SafetyField.box(size, gamma), np.asarray(T_wl, float),
                       np.asarray(v_o, float), np.asarray(omega, float), kinetic)


def _setup(seed, kinetic=True, sf_sources="all", self_kinetic=True, real=False, speed=1.0,
           csf_floor=1e-6):
    """Baxter with link sources and 3 boxes (one human). ``real``: ``SafetyField`` boxes and
    the default ``FieldBank`` (numba kernel when available) instead of the independent
    point-cloud fields of ``fakes``; ``speed`` scales the joint and source velocities."""
    rng = np.random.default_rng(seed)
    robot = baxter(_real_link_field if real else _link_field)
    q = robot.q_neutral + rng.uniform(-0.3, 0.3, robot.n)
    qdot = rng.uniform(-0.5, 0.5, robot.n) * speed
    kin = robot.kinematics(q, qdot)
    make = _real_box_source if real else box_source
    sources = []
    for i in range(3):
        T = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform([0.3, -0.6, 0.0], [1.0, 0.6, 0.6]))
        sources.append(make(f"s{i}", T.homogeneous, kind="human" if i == 1 else "obstacle",
                            v_o=rng.normal(size=3) * 0.3 * speed,
                            omega=rng.normal(size=3) * 0.5 * speed, kinetic=kinetic))
    cfg = EvasionConfig(k_v=0.7, self_kinetic=self_kinetic, sf_sources=sf_sources,
                        csf_floor=csf_floor)
    ev = Evasion(robot, cfg) if real else Evasion(robot, cfg, bank_factory=FakeBank)
    return robot, kin, sources, ev, cfg


def _value_grad(f, r, v):
    """(value (1,), grad (1, 3)) of a fakes.PointField or a SafetyField."""
    if hasattr(f, "value_grad"):
        return f.value_grad(r, v)
    return np.atleast_1d(f.value(r, v)), np.atleast_2d(f.gradient(r, v))


def _naive(robot, kin, sources, cfg, human_only=False):
    P = len(robot.control_points)
    dp0 = np.zeros((P, 3))
    dp0_sf = np.zeros((P, 3))
    states = []
    for i, ls in enumerate(robot.link_sources):
        states.append((ls.field, kin.link_poses[i], kin.link_v_o[i], kin.link_omega[i],
                       cfg.self_kinetic, "self", ls.arm))
    for s in sources:
        states.append((s.field, s.T_wl, s.v_o, s.omega, s.kinetic, s.kind, None))
    for c, cp in enumerate(robot.control_points):
        for j, (f, T, vo, om, kinetic, kind, _arm) in enumerate(states):
            if kind == "self" and j not in robot.self_collision[cp.arm]:
                continue
            R, p = T[:3, :3], T[:3, 3]
            rw, vw = kin.cp_positions[c], kin.cp_velocities[c]
            r = R.T @ (rw - p)
            v = R.T @ (vw - vo - np.cross(om, rw - p)) if kinetic else np.zeros(3)
            # eq. 2 admissibility: |v| <= gamma / (|r - m1| + R)
            v_max = f.gamma / (np.linalg.norm(r - f.m1) + f.bounding_radius)
            if np.linalg.norm(v) > v_max:
                v = v * (v_max / np.linalg.norm(v))
            val, grad = _value_grad(f, r[None], v[None])
            d = R @ grad[0] / (val[0] * np.linalg.norm(grad[0]))
            dp0[c] += d
            if kind == "human" or not human_only:
                dp0_sf[c] += d
    qdot0 = cfg.k_v * sum(kin.cp_jacobians[c].T @ dp0[c] for c in range(P))
    sf = {a.name: sum(np.linalg.norm(dp0_sf[c]) for c in a.control_point_idx) for a in robot.arms}
    return dp0, qdot0, sf


@pytest.mark.parametrize("real", [True, False])
@pytest.mark.parametrize("use_numba", [True, False])
def test_matches_per_pair_loop(use_numba, real):
    """``real``: SafetyField + FieldBank (the fused numba kernel when ``use_numba``);
    otherwise the point-cloud fakes, whose bank has no compiled row: the numpy path."""
    for seed in range(4):
        for kinetic, sfs in ((True, "all"), (False, "human")):
            robot, kin, sources, ev, cfg = _setup(seed, kinetic, sfs, self_kinetic=kinetic,
                                                  real=real)
            res = ev.compute(kin, sources, use_numba=use_numba)
            fused = ev._layout.params is not None
            assert fused == (real and NUMBA), "the fused kernel needs a FieldBank on numba"
            dp0, qdot0, sf = _naive(robot, kin, sources, cfg, human_only=(sfs == "human"))
            np.testing.assert_allclose(res.dp0, dp0, rtol=1e-10, atol=1e-12, err_msg=str(seed))
            np.testing.assert_allclose(res.qdot0, qdot0, rtol=1e-10, atol=1e-12)
            for a in sf:
                np.testing.assert_allclose(res.sf[a], sf[a], rtol=1e-10)
            assert res.finite and res.n_floored == 0
            if not kinetic:
                assert res.n_saturated == 0
            # 7 cps x 7 links x 2 arms + 14 cps x 3 sources
            assert res.dp0_pairs.shape == (98 + 42, 3)


def test_fast_relative_motion_is_saturated_to_eq2_and_field_stays_positive():
    """A control point rushing at a source: v is scaled to gamma / (|r - m1| + R)."""
    robot, kin, _, _, _ = _setup(0)
    robot.self_collision = {"left": [], "right": []}
    T = np.eye(4)
    T[:3, 3] = kin.cp_positions[3] + [0.15, 0.0, 0.0]
    src = box_source("fast", T, size=(0.2, 0.2, 0.2), gamma=2.0, v_o=(-40.0, 0, 0),
                     kinetic=True)
    ev = Evasion(robot, EvasionConfig(k_v=1.0), bank_factory=FakeBank)
    res = ev.compute(kin, [src])
    assert res.n_saturated > 0
    assert np.all(res.csf > 0), res.csf.min()
    assert res.n_floored == 0 and res.finite
    # without saturation the same pair has a negative field (eq. 2 violated)
    f = src.field
    r = kin.cp_positions[3] - T[:3, 3]
    val, _ = f.value_grad(r[None], (kin.cp_velocities[3] - src.v_o)[None])
    assert val[0] < 0


def test_static_field_closed_form():
    """Static point-cloud field: dp0 = unit(r_w - c_w) / (gamma (|r_w - c_w|^2 + var))."""
    rng = np.random.default_rng(7)
    robot, kin, _, _, _ = _setup(1)
    robot.self_collision = {"left": [], "right": []}
    pts = box_points((0.3, 0.2, 0.1))
    var = np.mean(np.sum((pts - pts.mean(0)) ** 2, axis=1))
    T = pin.SE3(pin.exp3(rng.normal(size=3)), np.array([0.8, 0.1, 0.3])).homogeneous
    src = box_source("b", T, size=(0.3, 0.2, 0.1), gamma=2.5, v_o=(1, 2, 3), kinetic=False)
    ev = Evasion(robot, EvasionConfig(k_v=1.0), bank_factory=FakeBank)
    res = ev.compute(kin, [src])
    c_w = T[:3, :3] @ pts.mean(0) + T[:3, 3]
    d = kin.cp_positions - c_w
    dist = np.linalg.norm(d, axis=1)
    expect = d / dist[:, None] / (2.5 * (dist**2 + var))[:, None]
    np.testing.assert_allclose(res.dp0, expect, rtol=1e-10)


def test_layout_cached_and_rebuilt_on_new_sources():
    _robot, kin, sources, ev, _ = _setup(0)
    ev.compute(kin, sources)
    lay = ev._layout
    ev.compute(kin, sources)
    assert ev._layout is lay
    ev.compute(kin, sources[:2])
    assert ev._layout is not lay and ev._layout.cp.shape[0] == 98 + 28


def test_no_sources_gives_zero():
    robot = baxter(None)
    kin = robot.kinematics(robot.q_neutral)
    res = Evasion(robot, EvasionConfig(), bank_factory=FakeBank).compute(kin, [])
    assert np.all(res.dp0 == 0) and np.all(res.qdot0 == 0) and res.sf == {"left": 0, "right": 0}


def _compare(a, b, msg=""):
    for name in ("dp0", "qdot0", "dp0_pairs", "csf"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-13,
                                   err_msg=f"{name} {msg}")
    assert a.sf.keys() == b.sf.keys()
    for arm in a.sf:
        assert a.sf[arm] == pytest.approx(b.sf[arm], rel=1e-12), msg
    assert (a.finite, a.n_floored, a.n_saturated) == (b.finite, b.n_floored, b.n_saturated), msg


@pytest.mark.skipif(not NUMBA, reason="numba not available")
@pytest.mark.parametrize("sfs", ["all", "human"])
def test_fused_kernel_matches_numpy_with_saturation_and_floor(sfs):
    """Fast motions (eq. 2 scaling active) and a high floor (eq. 11 floor active)."""
    n_sat = n_fl = 0
    for seed in range(6):
        for speed, floor in ((1.0, 1e-6), (40.0, 1e-6), (40.0, 1.0)):
            _, kin, sources, ev, _ = _setup(seed, sf_sources=sfs, real=True, speed=speed,
                                            csf_floor=floor)
            a = ev.compute(kin, sources)
            assert ev._layout.params is not None
            b = ev.compute(kin, sources, use_numba=False)
            _compare(a, b, f"seed {seed} speed {speed} floor {floor}")
            assert a.finite
            n_sat += a.n_saturated
            n_fl += a.n_floored
    assert n_sat > 0 and n_fl > 0  # both branches were exercised


class _Kin:
    """A kinematics record with some arrays replaced."""

    def __init__(self, kin, **arrays):
        for name in ("cp_positions", "cp_velocities", "cp_jacobians", "link_poses",
                     "link_v_o", "link_omega"):
            setattr(self, name, arrays.get(name, getattr(kin, name)))


@pytest.mark.parametrize("use_numba", [True, False])
def test_non_finite_input_is_reported_not_raised(use_numba):
    _, kin, sources, ev, _ = _setup(0, real=True)
    K = ev.compute(kin, sources).csf.shape[0]
    bad_v = np.array(kin.cp_velocities)
    bad_v[3, 1] = np.nan
    bad_T = [s.T_wl.copy() for s in sources]
    bad_T[2][0, 3] = np.inf
    cases = [(_Kin(kin, cp_velocities=bad_v), sources),
             (kin, [s if i != 2 else SourceState(s.name, s.kind, s.field, bad_T[2], s.v_o,
                                                 s.omega, s.kinetic)
                    for i, s in enumerate(sources)])]
    for k, srcs in cases:
        res = ev.compute(k, srcs, use_numba=use_numba)
        assert not res.finite and res.n_floored == 0 and res.n_saturated == 0
        assert np.all(res.dp0 == 0) and np.all(res.qdot0 == 0)
        assert res.dp0_pairs.shape == (K, 3) and res.csf.shape == (K,)
        assert set(res.sf.values()) == {0.0}
    # non-finite Jacobians: the pair input is fine, qdot0 is not
    bad_J = np.array(kin.cp_jacobians)
    bad_J[0, 0, 0] = np.inf
    res = ev.compute(_Kin(kin, cp_jacobians=bad_J), sources, use_numba=use_numba)
    assert not res.finite and np.isfinite(res.dp0).all()


@pytest.mark.parametrize("use_numba", [True, False])
def test_results_are_not_overwritten_by_later_calls(use_numba):
    robot, kin, sources, ev, _ = _setup(1, real=True)
    a = ev.compute(kin, sources, use_numba=use_numba)
    saved = {n: np.array(getattr(a, n)) for n in ("dp0", "qdot0", "dp0_pairs", "csf")}
    sf = dict(a.sf)
    kin2 = robot.kinematics(robot.q_neutral, np.full(robot.n, 0.2))
    b = ev.compute(kin2, sources, use_numba=use_numba)
    assert not np.allclose(b.dp0, saved["dp0"])
    for n, arr in saved.items():
        np.testing.assert_array_equal(getattr(a, n), arr, err_msg=n)
    assert a.sf == sf
    # a caller writing into a result does not change the next one
    b.dp0[:] = 1e9
    b.sf["left"] = -1.0
    c = ev.compute(kin2, sources, use_numba=use_numba)
    assert np.all(c.dp0 < 1e9) and c.sf["left"] >= 0


def test_zero_result_is_fresh():
    robot = baxter(None)
    kin = robot.kinematics(robot.q_neutral)
    ev = Evasion(robot, EvasionConfig(), bank_factory=FakeBank)
    a = ev.compute(kin, [])
    a.dp0[:] = 1.0
    a.qdot0[:] = 1.0
    a.sf["left"] = 1.0
    b = ev.compute(kin, [])
    assert np.all(b.dp0 == 0) and np.all(b.qdot0 == 0) and b.sf == {"left": 0, "right": 0}
    assert b.dp0.shape == (14, 3) and b.qdot0.shape == (robot.n,)
    assert b.dp0_pairs.shape == (0, 3) and b.csf.shape == (0,) and b.finite
