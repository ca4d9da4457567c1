"""Capsule-box and capsule-capsule signed distances: numba == numpy, against coal and
brute force, penetration included; the batched pair call and its broad phase."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.robot import _distance_kernels as dk


def coal_capsule(a0, a1, r):
    """coal.Capsule and its pose for the segment [a0, a1] (coal's capsule is along z)."""
    L = float(np.linalg.norm(a1 - a0))
    z = (a1 - a0) / L if L > 0 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    R = np.c_[x, np.cross(z, x), z]
    return coal.Capsule(float(r), L), pin.SE3(R, 0.5 * (a0 + a1))


def coal_distance(g1, M1, g2, M2) -> float:
    return float(coal.distance(g1, M1, g2, M2, coal.DistanceRequest(), coal.DistanceResult()))


def coal_capsule_box(a0, a1, r, T, h) -> float:
    cap, M = coal_capsule(a0, a1, r)
    return coal_distance(cap, M, coal.Box(*(2.0 * h)), pin.SE3(T[:3, :3], T[:3, 3]))


def _random_case(rng):
    h = rng.uniform(0.02, 0.3, 3)
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.normal(size=3) * 2.0)
    T[:3, 3] = rng.normal(size=3) * 0.2
    a0 = rng.normal(size=3) * 0.3
    a1 = a0 + rng.normal(size=3) * rng.choice([0.0, 0.01, 0.3])
    return a0, a1, rng.uniform(0.01, 0.1), T, h


def _kernel_capsule_box(a0, a1, r, T, h):
    out = np.empty(10)
    d = dk.capsule_box(np.array([[a0, a1]]), 0, r, T[None], 0, h[None], out, 0, np.empty(24))
    assert d == out[0]
    return out


def _check_witnesses(d, w_r, w_o, n, a0, a1, r, msg):
    """w_robot = w_other + d n, |n| = 1, w_robot on the capsule surface."""
    np.testing.assert_allclose(np.linalg.norm(n), 1.0, atol=1e-12, err_msg=msg)
    np.testing.assert_allclose(w_r, w_o + d * n, atol=1e-12, err_msg=msg)
    seg = np.linalg.norm(np.cross(w_r + r * n - a0, a1 - a0)) if np.any(a1 != a0) else 0.0
    assert seg <= 1e-9 * max(1.0, np.linalg.norm(a1 - a0)) or np.all(a1 == a0), msg


def test_capsule_box_numba_numpy_coal_and_brute_force():
    rng = np.random.default_rng(1)
    n_deep = n_shallow = 0
    for it in range(500):
        a0, a1, r, T, h = _random_case(rng)
        msg = f"case {it}: a0={a0.tolist()} a1={a1.tolist()} r={r} T={T.tolist()} h={h.tolist()}"
        ref = dk.capsule_box_np(a0, a1, r, T, h)
        out = _kernel_capsule_box(a0, a1, r, T, h)
        assert abs(out[0] - ref[0]) <= 1e-12, msg
        _check_witnesses(out[0], out[1:4], out[4:7], out[7:10], a0, a1, r, msg)
        _check_witnesses(*ref, a0, a1, r, msg)
        # the box witness is on the box surface
        wb = T[:3, :3].T @ (out[4:7] - T[:3, 3])
        assert np.all(np.abs(wb) <= h + 1e-12) and np.any(np.abs(np.abs(wb) - h) <= 1e-12), msg
        if out[0] > -r + 1e-9:  # the segment is outside the box: unique witness, as coal
            np.testing.assert_allclose(out[1:], np.concatenate(ref[1:]), atol=1e-9, err_msg=msg)
            assert abs(out[0] - coal_capsule_box(a0, a1, r, T, h)) <= 1e-7, msg
            n_shallow += out[0] < 0
        else:  # the segment enters the box: the deepest point's depth, >= -penetration
            assert coal_capsule_box(a0, a1, r, T, h) <= out[0] + 1e-7, msg
            n_deep += 1
        ts = np.linspace(0.0, 1.0, 2001)
        P = (a0 + ts[:, None] * (a1 - a0) - T[:3, 3]) @ T[:3, :3]
        brute = dk.point_box_sd_np(P, h).min() - r
        assert out[0] <= brute + 1e-12, msg
        assert brute - out[0] <= np.linalg.norm(a1 - a0) / 2000 + 1e-12, msg
    assert n_deep > 20 and n_shallow > 20  # penetration was exercised, both kinds


def test_capsule_capsule_numba_numpy_coal():
    rng = np.random.default_rng(2)
    for it in range(500):
        a0 = rng.normal(size=3) * 0.2
        a1 = a0 + rng.normal(size=3) * rng.choice([0.0, 0.2])
        b0 = rng.normal(size=3) * 0.2
        b1 = b0 + rng.normal(size=3) * 0.2
        ra, rb = rng.uniform(0.01, 0.1, 2)
        msg = f"case {it}: {a0.tolist()} {a1.tolist()} {ra} {b0.tolist()} {b1.tolist()} {rb}"
        ref = dk.capsule_capsule_np(a0, a1, ra, b0, b1, rb)
        out = np.empty(10)
        dk.capsule_capsule(np.array([[a0, a1], [b0, b1]]), 0, 1, ra, rb, out, 0)
        np.testing.assert_allclose(out, np.r_[ref[0], ref[1], ref[2], ref[3]], atol=1e-12,
                                   err_msg=msg)  # fmt: skip
        _check_witnesses(*ref, a0, a1, ra, msg)
        ca, Ma = coal_capsule(a0, a1, ra)
        cb, Mb = coal_capsule(b0, b1, rb)
        assert abs(out[0] - coal_distance(ca, Ma, cb, Mb)) <= 1e-7, msg


def test_segment_segment_against_a_grid():
    rng = np.random.default_rng(3)
    g = np.linspace(0.0, 1.0, 401)
    for it in range(200):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        if it % 10 == 0:
            q1 = q0 + 2.0 * (p1 - p0)  # parallel
        _, _, c1, c2 = dk.segment_segment_np(p0, p1, q0, q1)
        sk, tk = dk.segment_segment(*p0, *p1, *q0, *q1)
        P = p0 + g[:, None] * (p1 - p0)
        Q = q0 + g[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(P[:, None] - Q[None], axis=2))
        d = np.linalg.norm(c1 - c2)
        dkk = np.linalg.norm(p0 + sk * (p1 - p0) - q0 - tk * (q1 - q0))
        assert d <= brute + 1e-12 and dkk <= brute + 1e-12, it
        assert abs(d - dkk) <= 1e-12, it
        assert brute - d <= 2.0 * (np.linalg.norm(p1 - p0) + np.linalg.norm(q1 - q0)) / 400, it


@pytest.mark.parametrize("seed", [4, 5])
def test_distance_pairs_numba_numpy_and_no_broad_phase_loss(seed):
    rng = np.random.default_rng(seed)
    C, B = 12, 5
    E = rng.normal(size=(C, 2, 3)) * 0.3
    E[:, 1] = E[:, 0] + rng.normal(size=(C, 3)) * 0.15
    radius = rng.uniform(0.03, 0.08, C)
    T = np.tile(np.eye(4), (B, 1, 1))
    for b in range(B):
        T[b, :3, :3] = pin.exp3(rng.normal(size=3))
        T[b, :3, 3] = rng.normal(size=3) * 0.3
    H = rng.uniform(0.03, 0.2, (B, 3))
    pairs = np.array([(a, b) for a in range(6) for b in range(6, C)], dtype=np.int64)
    d_i = 0.25
    got = dk.distance_pairs_call(E, radius, T, H, pairs, d_i)
    ref = dk.distance_pairs_np(E, radius, T, H, pairs, d_i)
    for name in got._fields:
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), atol=1e-12,
                                   err_msg=name)  # fmt: skip
    # every pair within d_i is found (the broad phase drops none)
    expect = {(c, b, 0) for b in range(B) for c in range(C)
              if dk.capsule_box_np(E[c, 0], E[c, 1], radius[c], T[b], H[b])[0] < d_i}
    expect |= {(a, b, 1) for a, b in pairs
               if dk.capsule_capsule_np(E[a, 0], E[a, 1], radius[a], E[b, 0], E[b, 1],
                                        radius[b])[0] < d_i}  # fmt: skip
    found = set(zip(got.capsule.tolist(), got.other.tolist(), got.kind.tolist(), strict=True))
    assert found == expect and len(found) > 5
    assert np.all(got.d < d_i)
