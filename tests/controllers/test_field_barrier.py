"""The field barrier's rows (``limits/field_barrier.py``): compiled == numpy reference,
``dh/dt`` of the rows against finite differences of ``h`` along a joint motion and the
source's own motion, the static barrier's sphere guarantee, and the row selection."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.limits import ConstraintTick
from kssf_qp.controllers.limits.field_barrier import FieldBarrierLimit
from kssf_qp.field import SafetyField
from kssf_qp.world import SourceState


def _source(T, v_o, omega, kind="human", size=(0.08, 0.08, 0.3), gamma=2.75):
    f = SafetyField.box(np.array(size), gamma)
    return SourceState("box", kind, f, T, np.asarray(v_o, float), np.asarray(omega, float),
                       kinetic=False)


def _pose(rng, center):
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.standard_normal(3))
    T[:3, 3] = center
    return T


def _moved(T, v_o, omega, dt):
    """The pose after moving dt with the constant twist (origin velocity v_o, omega)."""
    T2 = np.eye(4)
    T2[:3, :3] = pin.exp3(omega * dt) @ T[:3, :3]
    T2[:3, 3] = T[:3, 3] + v_o * dt
    return T2


@pytest.mark.skipif(not __import__("kssf_qp._jit", fromlist=["enabled"]).enabled(),
                    reason="compiled rows disabled (KSSF_QP_NO_NUMBA=1)")
def test_rows_compiled_equal_numpy(panda):
    rng = np.random.default_rng(41)
    lim = FieldBarrierLimit(panda, 0.25, 5.0, 0.6)
    for trial in range(20):
        q = panda.q_neutral + 0.3 * rng.standard_normal(panda.n)
        kin = panda.kinematics(q, np.zeros(panda.n))
        srcs = [_source(_pose(rng, kin.cp_positions[rng.integers(panda.n)]
                              + 0.3 * rng.standard_normal(3)),
                        rng.standard_normal(3), rng.standard_normal(3)) for _ in range(3)]
        tick = ConstraintTick(kin, q, srcs, 0.004)
        lim.use_numba = True
        a = lim.compute_qp_inequalities(tick)
        lim.use_numba = False
        b = lim.compute_qp_inequalities(tick)
        assert a.m == b.m and a.m > 0, f"trial {trial}"
        assert np.allclose(a.G, b.G, atol=1e-12) and np.allclose(a.h, b.h, atol=1e-12)
        assert np.array_equal(a.slack_weight, b.slack_weight)


def test_dh_dt_matches_finite_differences(panda):
    """-G qdot + (h_row - alpha h) is dh/dt along (qdot, the source's twist)."""
    rng = np.random.default_rng(42)
    alpha, eps = 5.0, 1e-6
    lim = FieldBarrierLimit(panda, 0.2, alpha, 5.0)
    worst = 0.0
    for trial in range(15):
        q = panda.q_neutral + 0.3 * rng.standard_normal(panda.n)
        qdot = rng.standard_normal(panda.n)
        kin = panda.kinematics(q, np.zeros(panda.n))
        T = _pose(rng, kin.cp_positions[3] + 0.4 * rng.standard_normal(3))
        v_o, om = 0.5 * rng.standard_normal(3), rng.standard_normal(3)
        src = _source(T, v_o, om)
        c = lim.compute_qp_inequalities(ConstraintTick(kin, q, [src], 0.004))
        P = kin.cp_positions.shape[0]
        assert c.m == P  # every control point within reach
        h0 = lim.barrier_values(ConstraintTick(kin, q, [src], 0.004))[:, 0]
        hs = []
        for sgn in (1.0, -1.0):
            qe = q + sgn * eps * qdot  # revolute joints: q is a vector space here
            ke = panda.kinematics(qe, np.zeros(panda.n))
            se = _source(_moved(T, v_o, om, sgn * eps), v_o, om)
            hs.append(lim.barrier_values(ConstraintTick(ke, qe, [se], 0.004))[:, 0])
        fd = (hs[0] - hs[1]) / (2 * eps)
        pred = -c.G @ qdot + (c.h - alpha * h0)
        err = np.abs(fd - pred).max() / max(1.0, np.abs(fd).max())
        worst = max(worst, err)
        assert err < 1e-5, f"trial {trial}: fd {fd} vs rows {pred}"
    assert worst < 1e-5


def test_static_barrier_is_a_sphere_about_the_centroid(panda):
    """h >= 0 exactly when the control point is radius_m from the source's centroid."""
    rng = np.random.default_rng(43)
    rho = 0.2
    lim = FieldBarrierLimit(panda, rho, 5.0, 5.0)
    q = panda.q_neutral
    kin = panda.kinematics(q, np.zeros(panda.n))
    for _ in range(20):
        T = _pose(rng, kin.cp_positions[2] + 0.3 * rng.standard_normal(3))
        src = _source(T, np.zeros(3), np.zeros(3))
        h = lim.barrier_values(ConstraintTick(kin, q, [src], 0.004))[:, 0]
        c_w = T[:3, 3] + T[:3, :3] @ src.field.m1
        dist = np.linalg.norm(kin.cp_positions - c_w, axis=1)
        assert np.array_equal(h >= 0, dist >= rho)
        assert np.allclose(h, src.field.gamma * (dist ** 2 - rho ** 2), atol=1e-12)


def test_rows_only_near_and_for_chosen_kinds(panda):
    q = panda.q_neutral
    kin = panda.kinematics(q, np.zeros(panda.n))
    far = np.eye(4)
    far[:3, 3] = (5.0, 0.0, 0.0)
    near = np.eye(4)
    near[:3, 3] = kin.cp_positions[4] + np.array([0.1, 0.0, 0.0])
    lim = FieldBarrierLimit(panda, 0.25, 5.0, 0.1, sources=("human",))
    srcs = [_source(far, np.zeros(3), np.zeros(3)),
            _source(near, np.zeros(3), np.zeros(3), kind="obstacle"),
            _source(near, np.array([-1.0, 0, 0]), np.zeros(3))]
    c = lim.compute_qp_inequalities(ConstraintTick(kin, q, srcs, 0.004))
    d = np.linalg.norm(kin.cp_positions - near[:3, 3], axis=1)
    assert c.m == int((d < 0.35).sum()) > 0  # only the near human source
    # a row qdot = 0 violates (h < 0) carries the slack weight, the others are hard
    assert np.array_equal(c.slack_weight > 0, c.h < 0)
    invalid = SourceState("box", "human", srcs[2].field, near, np.zeros(3), np.zeros(3),
                          False, valid=False)
    assert lim.compute_qp_inequalities(ConstraintTick(kin, q, [invalid], 0.004)).m == 0
