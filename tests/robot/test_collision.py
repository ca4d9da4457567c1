"""coal ground-truth distances vs brute force on primitives (Baxter's collision model is
cylinders and boxes): points sampled on one surface, analytic distances to the other."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from kssf_qp.errors import KssfError, MeshError, StateError
from kssf_qp.robot import RobotModel
from kssf_qp.robot.collision import CollisionChecker, make_geometry

from .conftest import BAXTER_YAML

H = 0.004  # sampling step on surfaces [m]


# ---- brute-force helpers (independent of coal) ------------------------------------------
def _grid(a, b, h):
    return np.linspace(a, b, max(2, int(np.ceil((b - a) / h)) + 1))


def box_surface_points(half, h=H):
    """Points on the surface of a box with half extents ``half``, spacing <= h."""
    pts = []
    for ax in range(3):
        u, v = [k for k in range(3) if k != ax]
        gu, gv = np.meshgrid(_grid(-half[u], half[u], h), _grid(-half[v], half[v], h))
        for s in (-1.0, 1.0):
            p = np.zeros((gu.size, 3))
            p[:, u], p[:, v], p[:, ax] = gu.ravel(), gv.ravel(), s * half[ax]
            pts.append(p)
    return np.concatenate(pts)


def cylinder_surface_points(radius, half_len, h=H):
    n_t = max(8, int(np.ceil(2 * np.pi * radius / h)))
    th = np.linspace(0, 2 * np.pi, n_t, endpoint=False)
    z = _grid(-half_len, half_len, h)
    T, Z = np.meshgrid(th, z)
    side = np.c_[radius * np.cos(T.ravel()), radius * np.sin(T.ravel()), Z.ravel()]
    caps = []
    for r in _grid(0.0, radius, h):
        m = max(1, int(np.ceil(2 * np.pi * r / h)))
        t = np.linspace(0, 2 * np.pi, m, endpoint=False)
        for s in (-1.0, 1.0):
            caps.append(np.c_[r * np.cos(t), r * np.sin(t), np.full(m, s * half_len)])
    return np.concatenate([side, *caps])


def surface_points(geom, h=H):
    if isinstance(geom, coal.Box):
        return box_surface_points(np.asarray(geom.halfSide), h)
    if isinstance(geom, coal.Cylinder):
        return cylinder_surface_points(geom.radius, geom.halfLength, h)
    raise TypeError(type(geom).__name__)


def point_distance(geom, p):
    """Distance (>= 0, 0 inside) from points p (N,3), in the geometry frame, to the solid."""
    if isinstance(geom, coal.Box):
        return np.linalg.norm(np.maximum(np.abs(p) - np.asarray(geom.halfSide), 0.0), axis=1)
    if isinstance(geom, coal.Cylinder):
        dr = np.maximum(np.hypot(p[:, 0], p[:, 1]) - geom.radius, 0.0)
        dz = np.maximum(np.abs(p[:, 2]) - geom.halfLength, 0.0)
        return np.hypot(dr, dz)
    if isinstance(geom, coal.Sphere):
        return np.maximum(np.linalg.norm(p, axis=1) - geom.radius, 0.0)
    raise TypeError(type(geom).__name__)


def placed_geometry(robot, q):
    """[(geometry, oMg)] of the moving collision geometry, placed via oMi * placement."""
    model, gm = robot.pin_model, robot.collision_model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return {
        go.name: (go.geometry, data.oMi[go.parentJoint] * go.placement)
        for go in gm.geometryObjects
        if go.parentJoint != 0
    }


def brute_distance_to_points(placed, pts_w):
    best = np.inf
    for geom, M in placed.values():
        local = (pts_w - M.translation) @ M.rotation
        best = min(best, float(point_distance(geom, local).min()))
    return best


@pytest.fixture(scope="module")
def baxter_checker(baxter):
    return CollisionChecker(baxter, [("box", [0.2, 0.1, 0.3])])


# ---- tests -------------------------------------------------------------------------------
def test_baxter_collision_model_is_primitive(baxter):
    kinds = {
        type(go.geometry).__name__
        for go in baxter.collision_model.geometryObjects
        if go.parentJoint != 0
    }
    assert kinds <= {"Box", "Cylinder"}, kinds


def test_box_box_distance_matches_the_axis_aligned_closed_form():
    rng = np.random.default_rng(31)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    checked = 0
    while checked < 50:
        s1, s2 = rng.uniform(0.05, 0.5, 3), rng.uniform(0.05, 0.5, 3)
        c1, c2 = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
        gap = np.abs(c1 - c2) - (s1 + s2) / 2
        if np.all(gap <= 0):
            continue  # overlapping: no simple closed form
        expected = np.linalg.norm(np.maximum(gap, 0.0))
        for spec in (("box", s1), ("mesh", *_box_mesh(s1))):
            g1, g2 = make_geometry(spec), make_geometry(("box", s2))
            res.clear()
            d = coal.distance(g1, pin.SE3(np.eye(3), c1), g2, pin.SE3(np.eye(3), c2), req, res)
            assert d == pytest.approx(expected, abs=1e-6), (spec[0], s1, s2, c1, c2)
        checked += 1


def _box_mesh(size):
    m = trimesh.creation.box(extents=size)
    return np.asarray(m.vertices), np.asarray(m.faces)


def test_external_box_distance_vs_brute_force(baxter, baxter_checker):
    rng = np.random.default_rng(32)
    size = np.array([0.2, 0.1, 0.3])
    pts_l = box_surface_points(size / 2)
    checked = 0
    for _ in range(40):
        q = baxter.random_q(rng)
        kin = baxter.kinematics(q)
        anchor = kin.cp_positions[rng.integers(len(kin.cp_positions))]
        u = rng.normal(size=3)
        T = np.eye(4)
        T[:3, :3] = pin.exp3(rng.normal(size=3))
        T[:3, 3] = anchor + rng.uniform(0.15, 0.4) * u / np.linalg.norm(u)
        d = baxter_checker.external_distances(q, [T])[0]
        if d < 0.005:
            continue
        d_bf = brute_distance_to_points(placed_geometry(baxter, q), pts_l @ T[:3, :3].T + T[:3, 3])
        assert d <= d_bf + 1e-5 and d >= d_bf - H, f"q={q.tolist()} T={T.tolist()}: {d} vs {d_bf}"
        checked += 1
        if checked == 6:
            break
    assert checked >= 3


def test_self_distance_vs_brute_force(baxter, baxter_checker):
    rng = np.random.default_rng(33)
    geoms = {go.name: go.geometry for go in baxter.collision_model.geometryObjects}
    names = baxter_checker.robot_geometry
    samples = {}
    checked = 0
    for _ in range(200):
        q = baxter.random_q(rng)
        d = baxter_checker.self_distance(q)
        if not 0.01 < d < 0.3:
            continue
        placed = placed_geometry(baxter, q)
        best = np.inf
        for a, b in baxter_checker.self_pairs:
            na, nb = names[a], names[b]
            if na not in samples:
                samples[na] = surface_points(geoms[na])
            _, Ma = placed[na]
            gb, Mb = placed[nb]
            pw = samples[na] @ Ma.rotation.T + Ma.translation
            local = (pw - Mb.translation) @ Mb.rotation
            best = min(best, float(point_distance(gb, local).min()))
        assert d <= best + 1e-5 and d >= best - H, f"q={q.tolist()}: {d} vs {best}"
        checked += 1
        if checked == 2:
            break
    assert checked == 2


def test_distances_record_and_consistency(baxter, baxter_checker):
    q = baxter.q_neutral
    T = np.eye(4)
    T[:3, 3] = [0.9, 0.0, 0.1]
    rep = baxter_checker.distances(q, [T])
    assert rep.external.shape == (1,)
    assert rep.external[0] == baxter_checker.external_distances(q, [T])[0]
    assert rep.self_m == baxter_checker.self_distance(q)
    a, b = rep.self_pair
    assert a.startswith("left") != b.startswith("left")  # one link of each arm
    # the broad phase does not change the answer: exhaustive minimum over all pairs
    placed = placed_geometry(baxter, q)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    names = baxter_checker.robot_geometry
    exhaustive = min(
        coal.distance(
            placed[names[i]][0],
            placed[names[i]][1],
            placed[names[j]][0],
            placed[names[j]][1],
            req,
            res,
        )
        for i, j in baxter_checker.self_pairs
    )
    assert rep.self_m == pytest.approx(exhaustive, abs=1e-9)


def test_only_cross_arm_pairs_are_measured(baxter, baxter_checker):
    arm_of = {}
    for go in baxter.collision_model.geometryObjects:
        arm_of[go.name] = baxter.pin_model.names[go.parentJoint].split("_")[0]
    names = baxter_checker.robot_geometry
    assert baxter_checker.has_self_pairs
    assert all(arm_of[names[a]] != arm_of[names[b]] for a, b in baxter_checker.self_pairs)
    n_left = sum(arm_of[n] == "left" for n in names)
    n_right = sum(arm_of[n] == "right" for n in names)
    assert len(baxter_checker.self_pairs) + _excluded_geometry_pairs(baxter_checker) == (
        n_left * n_right
    )


def _excluded_geometry_pairs(checker):
    ex = {frozenset(p) for p in checker.excluded_pairs}
    links = checker._link
    return sum(
        1
        for a in range(len(links))
        for b in range(a + 1, len(links))
        if frozenset((links[a], links[b])) in ex and checker._arm[a] != checker._arm[b]
    )


def test_pairs_touching_at_neutral_are_excluded():
    margin = 0.45
    r = RobotModel.from_yaml(
        BAXTER_YAML, {"self_collision": {"touch_margin_m": margin}}, build_fields=False
    )
    c = CollisionChecker(r)
    assert c.excluded_pairs, "expected some link pairs within 0.45 m at the neutral pose"
    placed = placed_geometry(r, r.q_neutral)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    link = dict(zip(c.robot_geometry, c._link, strict=True))

    def link_pair_distance(la, lb):
        return min(
            coal.distance(placed[ga][0], placed[ga][1], placed[gb][0], placed[gb][1], req, res)
            for ga in c.robot_geometry
            if link[ga] == la
            for gb in c.robot_geometry
            if link[gb] == lb
        )

    for a, b in c.excluded_pairs:
        assert link_pair_distance(a, b) <= margin + 1e-9, (a, b)
        assert "touch at q_neutral" in c.exclusion_reasons[(a, b)]
    names = c.robot_geometry
    for i, j in c.self_pairs:
        assert link_pair_distance(link[names[i]], link[names[j]]) > margin
    assert c.self_distance(r.q_neutral) > margin


def test_configured_exclusions_and_no_pairs():
    r = RobotModel.from_yaml(
        BAXTER_YAML,
        {"self_collision": {"exclude_pairs": [["left_wrist", "right_wrist"]]}},
        build_fields=False,
    )
    c = CollisionChecker(r)
    assert ("left_wrist", "right_wrist") in c.excluded_pairs
    assert c.exclusion_reasons[("left_wrist", "right_wrist")] == "robot yaml"
    assert not any(
        {c._link[a], c._link[b]} == {"left_wrist", "right_wrist"} for a, b in c.self_pairs
    )
    everything = RobotModel.from_yaml(
        BAXTER_YAML, {"self_collision": {"touch_margin_m": 10.0}}, build_fields=False
    )
    c2 = CollisionChecker(everything)
    assert not c2.has_self_pairs and np.isnan(c2.self_distance(everything.q_neutral))


def test_single_arm_has_no_self_measure(panda):
    c = CollisionChecker(panda, [("box", [0.1, 0.1, 0.1])])
    assert not c.has_self_pairs and c.excluded_pairs == []
    T = np.eye(4)
    T[:3, 3] = [0.6, 0.0, 0.4]
    rep = c.distances(panda.q_neutral, [T])
    assert np.isnan(rep.self_m) and rep.self_pair is None
    assert 0.0 < rep.external[0] < 0.6


def test_bad_inputs(baxter, baxter_checker):
    with pytest.raises(KssfError, match="got 0 poses for 1 external geometries"):
        baxter_checker.external_distances(baxter.q_neutral, [])
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(StateError, match="finite"):
        baxter_checker.external_distances(baxter.q_neutral, [bad])
    with pytest.raises(StateError):
        baxter_checker.self_distance(np.zeros(3))
    with pytest.raises(MeshError, match="box size"):
        make_geometry(("box", [0.1, -1.0, 0.1]))
    with pytest.raises(MeshError, match="integer indices"):
        make_geometry(("mesh", np.zeros((3, 3)), np.array([[0, 1, 5]])))
    with pytest.raises(KssfError, match="allowed: 'box', 'mesh'"):
        make_geometry(("cone", 1.0))
