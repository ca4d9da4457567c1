"""The generator step's arithmetic (``_recovery_kernels``) against Pinocchio and numpy,
and the played-out plan (output passed back as input) against planning every tick."""

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.config import RecoveryConfig
from kssf_qp.controllers.safety import _recovery_kernels as rk
from kssf_qp.controllers.safety.recovery import ArmRecovery


def _rotations(rng):
    """Random rotations, and rotations at angles near 0 and near pi."""
    out = [pin.exp3(rng.normal(size=3)) for _ in range(300)]
    for angle in (0.0, 1e-9, 1e-5, 1e-4, 2e-4, 1.0, 2.69, 3.0, np.pi - 1e-4,
                  np.pi - 1e-7):
        for _ in range(20):
            a = rng.normal(size=3)
            out.append(pin.exp3(angle * a / np.linalg.norm(a)))
    return out


def test_log3_and_exp3_equal_pinocchio():
    rng = np.random.default_rng(5)
    phi = np.zeros(3)
    E = np.zeros((3, 3))
    for R in _rotations(rng):
        rk.log3(R, phi, 0)
        ref = pin.log3(R)
        if np.linalg.norm(ref) < np.pi - 1e-6:  # at pi itself both signs are the logarithm
            assert np.allclose(phi, ref, rtol=0, atol=1e-9), (phi, ref)
        else:
            assert np.allclose(pin.exp3(phi), R, atol=1e-9)
        rk.exp3(ref, 0, E)
        assert np.allclose(E, pin.exp3(ref), rtol=0, atol=1e-14)


def test_log3_of_a_non_finite_rotation_is_nan():
    phi = np.zeros(3)
    R = np.eye(3)
    R[1, 2] = np.nan
    rk.log3(R, phi, 0)
    assert np.isnan(phi).all()


def test_ruckig_input_equals_the_numpy_expressions():
    rng = np.random.default_rng(6)
    lim = np.array([[0.25, 0.25, 0.25, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 4.0, 4.0, 4.0]])
    buf = np.zeros((5, 6))
    for clip in (True, False):
        for _ in range(200):
            p, R = rng.normal(size=3), pin.exp3(rng.normal(size=3))
            v, a, tw = rng.normal(size=6), rng.normal(size=6) * 3, rng.normal(size=6) * 0.3
            T_d = np.eye(4)
            T_d[:3, :3], T_d[:3, 3] = pin.exp3(rng.normal(size=3)), rng.normal(size=3)
            rk.ruckig_input(p, R, v, a, clip, T_d, tw, lim, buf)
            vc = np.clip(v, -lim[0], lim[0]) if clip else v
            ac = np.clip(a, -lim[1], lim[1]) if clip else a
            phi = pin.log3(R @ T_d[:3, :3].T)
            assert np.allclose(buf[0], [*p, *phi], rtol=0, atol=1e-10)  # 1e-11 near pi
            assert np.array_equal(buf[1], [*vc[:3], *(vc[3:] - tw[3:])])
            assert np.array_equal(buf[2], ac)
            assert np.array_equal(buf[3], [*T_d[:3, 3], 0, 0, 0])
            assert np.array_equal(buf[4], [*np.clip(tw[:3], -lim[0, :3], lim[0, :3]), 0, 0, 0])
            Rr, vr = np.zeros((3, 3)), np.zeros(6)
            rk.reference_from_output(buf[0], buf[1], T_d, tw, Rr, vr)
            assert np.allclose(Rr, pin.exp3(buf[0, 3:]) @ T_d[:3, :3], rtol=0, atol=1e-14)
            assert np.array_equal(vr, [*buf[1, :3], *(buf[1, 3:] + tw[3:])])


def test_same_target_compares_and_remembers():
    last = np.full(18, np.nan)
    T, tw = np.eye(4), np.zeros(6)
    assert not rk.same_target(T, tw, last)
    assert rk.same_target(T, tw, last)
    T2 = T.copy()
    T2[1, 3] = 1e-12
    assert not rk.same_target(T2, tw, last)
    tw2 = tw.copy()
    tw2[5] = 1e-12
    assert not rk.same_target(T2, tw2, last)
    assert rk.same_target(T2.copy(), tw2.copy(), last)


class _Replanning(ArmRecovery):
    """The generator with the played-out plan disabled: it plans again every tick."""

    def step(self, *args):
        self._planned = False
        return super().step(*args)


@pytest.mark.parametrize("moving", [False, True])
def test_playing_out_the_plan_equals_planning_every_tick(moving):
    """Relaxed for 0.4 s (the reference re-seeded from a drifting actual pose), then
    recovering: the played-out plan and a plan made anew every tick give the same reference
    (to 1e-6 m / rad) and both finish at the same tick, then follow the target; a moving
    target is planned for anew each tick on both."""
    cfg = RecoveryConfig()
    a, b = ArmRecovery(cfg, 0.004), _Replanning(cfg, 0.004)
    T_a = np.eye(4)
    T_a[:3, :3], T_a[:3, 3] = pin.exp3(np.array([0.3, -0.2, 0.5])), [0.5, 0.1, 0.4]
    T_d = np.eye(4)
    T_d[:3, 3] = [0.6, -0.1, 0.5]
    tw_d = np.zeros(6)
    finished = []
    for k in range(1000):
        if moving:
            T_d = T_d.copy()
            T_d[0, 3] += 0.0004
            tw_d = np.array([0.1, 0, 0, 0, 0, 0])
        T_k = T_a.copy()
        T_k[:3, 3] += 0.0005 * k * np.array([0.0, 1.0, 0.0])
        relaxed = k < 100
        ra = a.step(T_k, np.zeros(6), T_d, tw_d, relaxed)
        rb = b.step(T_k, np.zeros(6), T_d, tw_d, relaxed)
        assert ra.ok and rb.ok
        assert np.allclose(ra.pose, rb.pose, rtol=0, atol=1e-6), k
        assert np.allclose(ra.twist, rb.twist, rtol=0, atol=1e-6), k
        assert a.recovering == b.recovering, k
        if not a.recovering:
            finished.append(k)
            break
    if not moving:  # a target moving on replans each tick: it need not finish in 4 s
        assert finished and finished[0] > 100
        assert np.array_equal(a.step(T_a, np.zeros(6), T_d, tw_d, False).pose, T_d)
