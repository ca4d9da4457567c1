"""Evasion hot path vs a per-pair loop (eqs. 3-4, 11) and the static closed form (eq. 7)."""

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.config import EvasionConfig
from kssf_qp.controllers.evasion import Evasion

from .fakes import FakeBank, PointField, baxter, box_points, box_source


def _link_field(name):
    return PointField(box_points((0.08, 0.08, 0.25), n=3), 2.0)


def _setup(seed, kinetic=True, sf_sources="all", self_kinetic=True):
    rng = np.random.default_rng(seed)
    robot = baxter(_link_field)
    q = robot.q_neutral + rng.uniform(-0.3, 0.3, robot.n)
    qdot = rng.uniform(-0.5, 0.5, robot.n)
    kin = robot.kinematics(q, qdot)
    sources = []
    for i in range(3):
        T = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform([0.3, -0.6, 0.0], [1.0, 0.6, 0.6]))
        sources.append(box_source(f"s{i}", T.homogeneous, kind="human" if i == 1 else "obstacle",
                                  v_o=rng.normal(size=3) * 0.3, omega=rng.normal(size=3) * 0.5,
                                  kinetic=kinetic))
    cfg = EvasionConfig(k_v=0.7, self_kinetic=self_kinetic, sf_sources=sf_sources)
    return robot, kin, sources, Evasion(robot, cfg, bank_factory=FakeBank), cfg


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
            val, grad = f.value_grad(r[None], v[None])
            d = R @ grad[0] / (val[0] * np.linalg.norm(grad[0]))
            dp0[c] += d
            if kind == "human" or not human_only:
                dp0_sf[c] += d
    qdot0 = cfg.k_v * sum(kin.cp_jacobians[c].T @ dp0[c] for c in range(P))
    sf = {a.name: sum(np.linalg.norm(dp0_sf[c]) for c in a.control_point_idx) for a in robot.arms}
    return dp0, qdot0, sf


@pytest.mark.parametrize("use_numba", [True, False])
def test_matches_per_pair_loop(use_numba):
    for seed in range(4):
        for kinetic, sfs in ((True, "all"), (False, "human")):
            robot, kin, sources, ev, cfg = _setup(seed, kinetic, sfs, self_kinetic=kinetic)
            res = ev.compute(kin, sources, use_numba=use_numba)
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
