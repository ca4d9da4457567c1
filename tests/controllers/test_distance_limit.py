"""DistanceLimit rows: against finite differences of coal distances (capsules and the URDF
collision model), the source-velocity term, the numpy reference, filtering and errors."""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.limits._distance_rows import damper_rows_np, witness_row_np
from kssf_qp.controllers.limits.constraint import ConstraintTick
from kssf_qp.controllers.limits.distance import DistanceLimit, box_of_vertices
from kssf_qp.errors import ConfigError
from kssf_qp.robot import _distance_kernels as dk
from kssf_qp.world import BoxSource, ConstantTwist

D_S, D_I, XI = 0.05, 0.3, 0.5


def _coal_capsule(a0, a1, r):
    L = float(np.linalg.norm(a1 - a0))
    z = (a1 - a0) / L if L > 0 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    return coal.Capsule(float(r), L), pin.SE3(np.c_[x, np.cross(z, x), z], 0.5 * (a0 + a1))


def _dist(g1, M1, g2, M2) -> float:
    return float(coal.distance(g1, M1, g2, M2, coal.DistanceRequest(), coal.DistanceResult()))


def _capsule_box(robot, q, c, T, size) -> float:
    E = robot.kinematics(q).capsule_endpoints[c]
    cap, M = _coal_capsule(E[0], E[1], robot.capsules.radius[c])
    return _dist(cap, M, coal.Box(*size), pin.SE3(T[:3, :3], T[:3, 3]))


def _capsule_capsule(robot, q, a, b) -> float:
    E = robot.kinematics(q).capsule_endpoints
    r = robot.capsules.radius
    ga, Ma = _coal_capsule(E[a, 0], E[a, 1], r[a])
    gb, Mb = _coal_capsule(E[b, 0], E[b, 1], r[b])
    return _dist(ga, Ma, gb, Mb)


def _box_near(robot, q, rng, name="box", kind="human", v=(0, 0, 0), omega=(0, 0, 0)):
    """A randomly oriented box whose centre is 0-25 cm beyond the surface of a random
    capsule (so that the pair is within d_i, sometimes penetrating)."""
    kin = robot.kinematics(q)
    c = int(rng.integers(robot.capsules.C))
    E = kin.capsule_endpoints[c]
    size = rng.uniform(0.05, 0.3, 3)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    p = E[0] + rng.random() * (E[1] - E[0])
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.normal(size=3) * 2.0)
    T[:3, 3] = p + u * (robot.capsules.radius[c] + 0.5 * size.min() + rng.uniform(-0.04, 0.2))
    return BoxSource(name, kind, size, ConstantTwist(T, v, omega), gamma=2.75)


def _tick(robot, q, states):
    return ConstraintTick(robot.kinematics(q), q, states, 0.004)


@pytest.mark.parametrize("name", ["baxter", "panda"])
def test_rows_match_finite_differences_of_coal_distances(name, request):
    """Seeded randomized: for every capsule-box row with a unique witness (segment outside
    the box), n^T J_w qdot = -(G qdot) equals the central difference of coal's
    capsule-box distance along qdot; h is the damper term for a static box."""
    robot = request.getfixturevalue(name)
    lim = DistanceLimit(robot, D_S, D_I, XI, sources=("human", "obstacle"))
    rng = np.random.default_rng(10)
    eps, checked = 1e-6, 0
    for trial in range(12):
        q = robot.random_q(rng)
        sources = [_box_near(robot, q, rng, f"b{i}") for i in range(3)]
        con = lim.compute_qp_inequalities(_tick(robot, q, [s.state(0.0) for s in sources]))
        pr = lim.last_pairs
        assert con.m == lim.n_pairs == len(pr.d)
        for k in range(con.m):
            c, b = int(pr.capsule[k]), int(pr.other[k])
            rate = XI * (pr.d[k] - D_S) / (D_I - D_S)
            assert abs(con.h[k] - rate) <= 1e-12  # static source: no velocity term
            if pr.d[k] <= -robot.capsules.radius[c] + 1e-3:
                continue
            src = sources[b]
            T, size = src.state(0.0).T_wl, src.size
            assert abs(_capsule_box(robot, q, c, T, size) - pr.d[k]) <= 1e-7
            qd = rng.uniform(-1.0, 1.0, robot.n)
            fd = (_capsule_box(robot, q + eps * qd, c, T, size)
                  - _capsule_box(robot, q - eps * qd, c, T, size)) / (2 * eps)  # fmt: skip
            pred = -(con.G[k] @ qd)
            assert abs(fd - pred) <= 1e-5 + 1e-4 * abs(pred), (
                f"{name} trial {trial} row {k}: fd {fd:.8g} vs row {pred:.8g}; q={q.tolist()} "
                f"qdot={qd.tolist()} capsule={robot.capsules.names[c]} T={T.tolist()} "
                f"size={size.tolist()}")
            checked += 1
    assert checked >= 15


def test_source_velocity_term_matches_finite_differences_in_time(panda):
    """A moving box: d(t) changes at -n^T v_s(w) = h - xi (d - d_s)/(d_i - d_s) with the
    robot still, and at -(G qdot) + that with the robot moving too."""
    robot = panda
    lim = DistanceLimit(robot, D_S, D_I, XI)
    rng = np.random.default_rng(11)
    eps, t, checked = 1e-6, 0.3, 0
    for trial in range(10):
        q = robot.random_q(rng)
        v, om = rng.normal(size=3) * 0.8, rng.normal(size=3) * 2.0
        src = _box_near(robot, q, rng, v=v, omega=om)
        state = src.state(t)
        con = lim.compute_qp_inequalities(_tick(robot, q, [state]))
        pr = lim.last_pairs
        qd = rng.uniform(-1.0, 1.0, robot.n)
        for k in range(con.m):
            c = int(pr.capsule[k])
            if pr.d[k] <= -robot.capsules.radius[c] + 1e-3:
                continue
            term = con.h[k] - XI * (pr.d[k] - D_S) / (D_I - D_S)  # = -n^T v_s(w)
            d = [_capsule_box(robot, q + s * eps * qd * mv, c, src.state(t + s * eps).T_wl,
                              src.size) for mv in (0.0, 1.0) for s in (1.0, -1.0)]  # fmt: skip
            fd_src = (d[0] - d[1]) / (2 * eps)
            fd_both = (d[2] - d[3]) / (2 * eps)
            msg = f"trial {trial}: q={q.tolist()} v={v.tolist()} omega={om.tolist()}"
            assert abs(fd_src - term) <= 1e-5 + 1e-4 * abs(term), msg
            pred = term - con.G[k] @ qd
            assert abs(fd_both - pred) <= 1e-5 + 1e-4 * abs(pred), msg
            checked += 1
    assert checked >= 5


def test_arm_arm_rows_match_finite_differences(baxter):
    robot = baxter
    lim = DistanceLimit(robot, D_S, 0.5, XI, sources=("self",))
    rng = np.random.default_rng(12)
    eps, checked = 1e-6, 0
    for trial in range(40):
        q = robot.random_q(rng)
        con = lim.compute_qp_inequalities(_tick(robot, q, []))
        pr = lim.last_pairs
        assert np.all(pr.kind == dk.KIND_CAPSULE)
        for k in range(con.m):
            a, b = int(pr.capsule[k]), int(pr.other[k])
            if pr.d[k] <= 0.0:
                continue
            assert abs(_capsule_capsule(robot, q, a, b) - pr.d[k]) <= 1e-7
            assert abs(con.h[k] - XI * (pr.d[k] - D_S) / (0.5 - D_S)) <= 1e-12
            qd = rng.uniform(-1.0, 1.0, robot.n)
            fd = (_capsule_capsule(robot, q + eps * qd, a, b)
                  - _capsule_capsule(robot, q - eps * qd, a, b)) / (2 * eps)  # fmt: skip
            pred = -(con.G[k] @ qd)
            assert abs(fd - pred) <= 1e-5 + 1e-4 * abs(pred), f"trial {trial}, q={q.tolist()}"
            checked += 1
    assert checked >= 10


def test_witness_jacobian_against_the_urdf_collision_model(panda):
    """The row formula n^T (J_v - skew(w - o) J_omega) with coal's witness on the real
    collision geometry predicts the derivative of the ground-truth distance (checked
    where the closest geometry is unique: the runner-up is >= 1 cm farther)."""
    from kssf_qp.robot.collision import CollisionChecker

    robot = panda
    gm = robot.collision_model
    gdata = pin.GeometryData(gm)
    model, data = robot.pin_model, robot.pin_model.createData()
    caps = robot.capsules
    rng = np.random.default_rng(13)
    eps, checked = 1e-6, 0
    for trial in range(20):
        q = robot.random_q(rng)
        src = _box_near(robot, q, rng)
        T = src.state(0.0).T_wl
        box, Mb = coal.Box(*src.size), pin.SE3(T[:3, :3], T[:3, 3])
        pin.updateGeometryPlacements(model, data, gm, gdata, q)
        res = []
        for i, go in enumerate(gm.geometryObjects):
            if go.parentJoint == 0:
                continue
            r = coal.DistanceResult()
            d = coal.distance(go.geometry, gdata.oMg[i], box, Mb, coal.DistanceRequest(), r)
            res.append((d, i, r.getNearestPoint1().copy(), r.getNearestPoint2().copy()))
        res.sort(key=lambda x: x[0])
        d0, i0, w_r, w_b = res[0]
        if d0 < 0.01 or res[1][0] - d0 < 0.01:
            continue
        n = (w_r - w_b) / np.linalg.norm(w_r - w_b)
        kin = robot.kinematics(q)
        c = int(np.nonzero(caps.joint_id == gm.geometryObjects[i0].parentJoint)[0][0])
        row = witness_row_np(kin.capsule_jacobians[c], kin.capsule_origins[c], w_r, n)
        checker = CollisionChecker(robot, [("box", src.size)])
        qd = rng.uniform(-1.0, 1.0, robot.n)
        fd = (checker.external_distances(q + eps * qd, [T])[0]
              - checker.external_distances(q - eps * qd, [T])[0]) / (2 * eps)  # fmt: skip
        assert abs(fd - row @ qd) <= 1e-4 + 1e-3 * abs(fd), f"trial {trial}: q={q.tolist()}"
        checked += 1
    assert checked >= 5


def test_switch_selects_the_rows(baxter):
    """The compiled rows with numba on, the numpy reference with ``KSSF_QP_NO_NUMBA=1``."""
    from kssf_qp import _jit

    assert DistanceLimit(baxter, D_S, D_I, XI).use_numba == _jit.enabled()


@pytest.mark.skipif(not __import__("kssf_qp._jit", fromlist=["enabled"]).enabled(),
                    reason="compiled rows disabled (KSSF_QP_NO_NUMBA=1)")
def test_numba_rows_equal_the_numpy_reference(baxter):
    """The compiled rows against the numpy reference, directly and through the limit's
    own numpy path (its rows, pair records and minimum distance)."""
    robot = baxter
    lim = DistanceLimit(robot, D_S, D_I, XI)
    ref = DistanceLimit(robot, D_S, D_I, XI)
    ref.use_numba = False
    rng = np.random.default_rng(14)
    for trial in range(8):
        q = robot.random_q(rng)
        states = [_box_near(robot, q, rng, f"b{i}", v=rng.normal(size=3),
                            omega=rng.normal(size=3)).state(0.1) for i in range(6)]  # fmt: skip
        con = lim.compute_qp_inequalities(_tick(robot, q, states))
        kin = robot.kinematics(q)
        G, h, w, pr = damper_rows_np(kin.capsule_endpoints, robot.capsules.radius,
                                     kin.capsule_origins, kin.capsule_jacobians,
                                     lim.pack_sources(states), robot.capsules.pairs, D_I, D_S,
                                     XI, 1e4)  # fmt: skip
        assert con.m == len(h) > 0
        np.testing.assert_allclose(lim.last_pairs.d, pr.d, atol=1e-12)
        # a segment inside a box: the optimum is where two faces tie, so the normal (a
        # valid one either way) depends on rounding; compare the unique ones
        u = pr.d > -robot.capsules.radius[pr.capsule] + 1e-9
        np.testing.assert_allclose(con.G[u], G[u], atol=1e-11, err_msg=f"trial {trial}")
        np.testing.assert_allclose(con.h[u], h[u], atol=1e-11, err_msg=f"trial {trial}")
        np.testing.assert_array_equal(con.slack_weight[u], w[u])
        assert lim.min_distance == pytest.approx(pr.d.min(), abs=1e-12)
        con_np = ref.compute_qp_inequalities(_tick(robot, q, states))
        assert con_np.m == con.m and ref.min_distance == pytest.approx(lim.min_distance, abs=1e-12)
        np.testing.assert_allclose(con_np.G[u], con.G[u], atol=1e-11)
        np.testing.assert_allclose(con_np.h[u], con.h[u], atol=1e-11)
        for a, b in zip(ref.last_pairs, lim.last_pairs, strict=True):
            np.testing.assert_allclose(np.asarray(a)[u], np.asarray(b)[u], atol=1e-11)


def test_slack_only_on_rows_that_rest_violates(panda):
    rng = np.random.default_rng(15)
    lim = DistanceLimit(panda, D_S, D_I, XI, slack_weight=123.0)
    seen_soft = seen_hard = 0
    for _ in range(10):
        q = panda.random_q(rng)
        states = [_box_near(panda, q, rng, f"b{i}", v=rng.normal(size=3)).state(0.0)
                  for i in range(3)]  # fmt: skip
        con = lim.compute_qp_inequalities(_tick(panda, q, states))
        np.testing.assert_array_equal(con.slack_weight, np.where(con.h < 0, 123.0, 0.0))
        seen_soft += int(np.sum(con.h < 0))
        seen_hard += int(np.sum(con.h >= 0))
    assert seen_soft > 0 and seen_hard > 0


def test_invalid_self_and_unselected_sources_give_no_rows(baxter):
    robot = baxter
    rng = np.random.default_rng(16)
    q = robot.q_neutral
    st = _box_near(robot, q, rng, kind="obstacle").state(0.0)
    full = DistanceLimit(robot, D_S, D_I, XI, sources=("obstacle", "human"))
    n_rows = full.compute_qp_inequalities(_tick(robot, q, [st])).m
    assert n_rows > 0
    stale = dataclasses.replace(st, valid=False)
    link = dataclasses.replace(st, kind="self")
    assert full.compute_qp_inequalities(_tick(robot, q, [stale, link])).m == 0
    assert full.n_pairs == 0 and full.min_distance == np.inf
    human_only = DistanceLimit(robot, D_S, D_I, XI, sources=("human",))
    assert human_only.compute_qp_inequalities(_tick(robot, q, [st])).m == 0
    # arm-arm rows only with "self": bring the hands together
    both = DistanceLimit(robot, D_S, 2.0, XI, sources=("self",))
    con = both.compute_qp_inequalities(_tick(robot, q, [st]))
    assert con.m > 0 and np.all(both.last_pairs.kind == dk.KIND_CAPSULE)
    assert con.G.shape == (con.m, robot.n)


def test_packing_from_the_screened_stack_equals_packing_source_by_source(baxter):
    """The rows are the same whether the sources come with the fail-safe's stack (copied
    in three assignments) or not (source by source), and a list with a source that does
    not count (another kind, stale) falls back to the source-by-source path."""
    from kssf_qp.controllers.safety.failsafe import _stack

    robot = baxter
    rng = np.random.default_rng(19)
    q = robot.q_neutral
    kinds = ("human", "obstacle", "human", "human")
    states = [_box_near(robot, q, rng, name=f"b{i}", kind=k, v=rng.normal(size=3) * 0.5,
                        omega=rng.normal(size=3)).state(0.0) for i, k in enumerate(kinds)]
    lim = DistanceLimit(robot, D_S, D_I, XI, lookahead_s=0.1)
    lists = [states, states[::-1], [*states[:2], dataclasses.replace(states[2], valid=False)],
             [dataclasses.replace(states[0], kind="self"), *states[1:]]]
    for sources in lists:
        tick = _tick(robot, q, sources)
        plain = lim.compute_qp_inequalities(tick)
        plain = tuple(np.array(a) for a in plain)
        stacked = lim.compute_qp_inequalities(tick._replace(stacked=_stack(sources)))
        assert len(plain[1]) > 0
        for a, b in zip(plain, stacked, strict=True):
            np.testing.assert_array_equal(a, b)


def test_box_of_vertices_and_box_sources():
    V = np.array([[0.1, -0.2, 0.0], [0.3, 0.2, 0.5], [0.2, 0.0, 0.1]])
    np.testing.assert_allclose(box_of_vertices(V), [0.2, 0.0, 0.25, 0.1, 0.2, 0.25])
    still = ConstantTwist(np.eye(4), (0, 0, 0), (0, 0, 0))
    src = BoxSource("b", "human", (0.1, 0.2, 0.3), still, gamma=2.75)
    np.testing.assert_allclose(box_of_vertices(src.state(0.0).field.vertices),
                               [0, 0, 0, 0.05, 0.1, 0.15], atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    "kwargs, key",
    [({"d_s": -0.1}, "distance.d_s"), ({"d_i": 0.05}, "distance.d_i"),
     ({"xi": 0.0}, "distance.xi"), ({"xi": True}, "distance.xi"),
     ({"slack_weight": -1.0}, "distance.slack_weight"),
     ({"sources": ("human", "robot")}, "distance.sources[1]"),
     ({"sources": "human"}, "distance.sources"), ({"d_i": float("nan")}, "distance.d_i")],
)  # fmt: skip
def test_bad_parameters_are_config_errors(panda, kwargs, key):
    args = {"d_s": D_S, "d_i": D_I, "xi": XI} | kwargs
    with pytest.raises(ConfigError) as exc:
        DistanceLimit(panda, **args)
    assert exc.value.path == key


def test_lookahead_tightens_approaching_human_rows_only(panda):
    """With ``lookahead_s`` the rows of an approaching human source are those of the
    distance ``d - tau n^T v_s``; a receding human and any obstacle keep their rows."""
    rng = np.random.default_rng(61)
    q = np.asarray(panda.q_neutral, float)
    tau = 0.1
    scale = XI / (D_I - D_S)
    checked = 0
    for trial in range(30):
        v = rng.normal(size=3)
        for kind in ("human", "obstacle"):
            src = _box_near(panda, q, np.random.default_rng(trial), kind=kind, v=v)
            st = [src.state(0.0)]
            plain = DistanceLimit(panda, D_S, D_I, XI).compute_qp_inequalities(
                _tick(panda, q, st))
            lim = DistanceLimit(panda, D_S, D_I, XI, lookahead_s=tau)
            ahead = lim.compute_qp_inequalities(_tick(panda, q, st))
            assert plain.m == ahead.m
            assert np.array_equal(plain.G, ahead.G)
            if plain.m == 0:
                continue
            pr = lim.last_pairs
            approach = scale * (pr.d - D_S) - plain.h  # n^T v_s per row
            want = plain.h - (scale * tau * np.maximum(approach, 0.0) if kind == "human"
                              else 0.0)
            assert np.allclose(ahead.h, want, atol=1e-12), f"trial {trial} {kind}"
            assert np.array_equal(ahead.slack_weight > 0, ahead.h < 0)
            checked += int(kind == "human" and (approach > 0).any())
    assert checked > 5
