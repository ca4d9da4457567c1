"""The ground truth's broad phase: the placement view and the compiled sphere bounds
against element-by-element reads and the numpy reference, and the bounds as lower bounds
of coal's distances."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import StateError
from kssf_qp.robot import collision
from kssf_qp.robot.collision import CollisionChecker


def _random_pose(rng) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.normal(size=3))
    T[:3, 3] = rng.uniform(-0.8, 0.8, size=3) + np.array([0.3, 0.0, 0.5])
    return T


@pytest.fixture(scope="module")
def checker(panda):
    return CollisionChecker(panda, [("box", [0.08, 0.08, 0.25]), ("box", [0.3, 0.1, 0.1])],
                            convex_meshes=True)


def test_placement_view_equals_element_reads(checker, panda):
    assert checker._oMg is not None  # the bulk view is in use on this Pinocchio
    for _ in range(20):
        q = pin.randomConfiguration(panda.pin_model)
        checker._place(q)
        want = np.array([M.rotation @ c + M.translation
                         for M, c in zip(checker._M, checker._c_local, strict=True)])
        np.testing.assert_allclose(checker._c_world, want, rtol=0, atol=1e-14)


def test_compiled_bounds_equal_numpy_and_bound_coal(checker, panda, monkeypatch):
    rng = np.random.default_rng(1)
    for _ in range(30):
        q = pin.randomConfiguration(panda.pin_model)
        T = np.array([_random_pose(rng) for _ in checker.external])
        checker._place(q)
        compiled = checker._sphere_bounds(T)
        monkeypatch.setattr(collision, "_sk", None)
        checker._place(q)
        reference = checker._sphere_bounds(T)
        monkeypatch.undo()
        np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-12)
        exact = checker.external_distances(q, list(T))
        assert np.all(compiled.min(axis=1) <= exact + 1e-12)


def test_cutoff_keeps_exact_values_below_it(checker, panda):
    rng = np.random.default_rng(2)
    for _ in range(30):
        q = pin.randomConfiguration(panda.pin_model)
        poses = [_random_pose(rng) for _ in checker.external]
        exact = checker.external_distances(q, poses)
        cut = exact + rng.choice([-0.05, 0.05], size=len(exact))
        got = checker.external_distances(q, poses, cutoff=cut)
        below = exact < cut
        np.testing.assert_array_equal(got[below], exact[below])
        assert np.all(got[~below] >= cut[~below] - 1e-12)
        assert np.all(got <= exact + 1e-12)


@pytest.mark.parametrize("compiled", [True, False])
def test_non_finite_pose_is_a_state_error(checker, panda, monkeypatch, compiled):
    if not compiled:
        monkeypatch.setattr(collision, "_sk", None)
    T = [np.eye(4), np.eye(4)]
    T[1] = T[1].copy()
    T[1][0, 3] = np.nan
    with pytest.raises(StateError, match="finite"):
        checker.external_distances(panda.q_neutral, T)


def test_capsule_bounds_are_lower_bounds_of_coal_also_when_penetrating(checker, panda):
    """Boxes placed at random points of the arm (many overlap it): the capsule bound never
    exceeds coal's signed distance (its -depth when overlapping), and it is tighter than
    the spheres on most draws."""
    assert checker._caps is not None
    rng = np.random.default_rng(3)
    tighter = overlapping = 0
    for _ in range(300):
        q = pin.randomConfiguration(panda.pin_model)
        kin = panda.kinematics(q)
        T = []
        for _box in checker.external:
            c = kin.capsule_endpoints[rng.integers(panda.capsules.C)]
            T_s = _random_pose(rng)
            T_s[:3, 3] = c[0] + rng.uniform() * (c[1] - c[0]) + rng.normal(scale=0.08, size=3)
            T.append(T_s)
        exact = checker.external_distances(q, T)
        caps = checker.capsule_bounds(q, T)
        assert np.all(caps <= exact + 1e-9), (caps, exact)
        spheres, _ = checker.lower_bounds(q, T, self_pairs=False)
        tighter += int(np.sum(caps > spheres))
        overlapping += int(np.sum(exact < 0))
    assert overlapping > 50 and tighter > 300


def test_capsule_bounds_series_from_the_kinematics_equal_the_placed_bounds(checker, panda):
    """The bounds from the kinematics' capsule segments of many instants, in one call,
    equal the bounds of placing the robot at each instant; bad shapes and non-finite input
    are state errors."""
    rng = np.random.default_rng(4)
    qs = [pin.randomConfiguration(panda.pin_model) for _ in range(40)]
    E = np.array([panda.kinematics(q).capsule_endpoints for q in qs])
    T = np.array([[_random_pose(rng) for _ in checker.external] for _ in qs])
    got = checker.capsule_bounds_series(E, T)
    want = np.array([checker.capsule_bounds(q, T_i) for q, T_i in zip(qs, T, strict=True)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(got))
    with pytest.raises(StateError, match="capsule segments"):
        checker.capsule_bounds_series(E[:, 1:], T)
    E[3, 2, 0, 1] = np.nan
    with pytest.raises(StateError, match="finite"):
        checker.capsule_bounds_series(E, T)


def test_closest_link_is_the_link_of_the_smallest_coal_distance(checker, panda):
    """Boxes on random points of the arm: closest_link's distance is external_distances'
    exact value, and the link it names has the smallest coal distance of all links."""
    import coal

    rng = np.random.default_rng(8)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    for _ in range(20):
        q = pin.randomConfiguration(panda.pin_model)
        c = panda.kinematics(q).capsule_endpoints[rng.integers(panda.capsules.C)]
        T0 = _random_pose(rng)
        T0[:3, 3] = c[0] + rng.uniform() * (c[1] - c[0]) + rng.normal(scale=0.1, size=3)
        T = [T0, _random_pose(rng)]
        d, link = checker.closest_link(q, T, 0)
        assert d == checker.external_distances(q, T)[0]
        per_link: dict[str, float] = {}
        M = pin.SE3(T0[:3, :3], T0[:3, 3])
        for g, name in enumerate(checker._link):
            res.clear()
            dg = coal.distance(checker._geoms[g], checker._M[g], checker.external[0], M, req,
                               res)
            per_link[name] = min(per_link.get(name, np.inf), dg)
        assert per_link[link] == d == min(per_link.values())
    with pytest.raises(Exception, match="no external object 2"):
        checker.closest_link(q, T, 2)
