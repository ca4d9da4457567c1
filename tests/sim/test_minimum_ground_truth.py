"""The sweep's ground truth (poses kept during the run, exact minima after it) gives the
same minima as measuring every tick, on runs with one box, the tracked human's eight
boxes and the arm-arm distance; what its series hold is never above the exact value."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kssf_qp.scenario.build import build_simulation

TASKS = Path(__file__).resolve().parents[2] / "tasks"
KEYS = ("min_distance_human_m", "min_distance_obstacle_m", "min_distance_self_m")


@pytest.mark.parametrize("task, controller, duration", [
    ("panda_moving_obstacle.yaml", "hqp", 3.0),
    ("panda_moving_obstacle.yaml", "none", 3.0),
    ("exp4_task_relaxation.yaml", "pinv", 2.0),
    ("exp3_human_coexistence.yaml", "hqp", 1.0),
])
def test_minima_equal_the_every_tick_measure(task, controller, duration):
    runs, sims = {}, {}
    for mode in (True, "minimum"):
        sim = build_simulation(TASKS / task, controller, duration_s=duration,
                               ground_truth=mode, convex_meshes=True,
                               tick_budget_s=1e6)  # an overrun stop would change one run
        runs[mode], sims[mode] = sim.run(), sim
    full, low = runs[True], runs["minimum"]
    measured = 0
    for key in KEYS:
        a, b = full.metrics[key], low.metrics[key]
        assert (a is None) == (b is None), key
        if a is not None:
            assert b == a, (key, a, b)
            measured += 1
    assert measured >= 1
    for name in ("d_human", "d_obstacle", "d_self"):
        f, m = full.arrays[name], low.arrays[name]
        if np.isfinite(f).any():  # measured calls: exact or a lower bound >= the minimum
            ok = np.isfinite(m)
            assert ok.any() and np.all(m[ok] <= f[ok] + 1e-12), name
            assert np.nanmin(m) == np.nanmin(f), name
    d_f, d_m = full.arrays["d_source"], low.arrays["d_source"]
    np.testing.assert_array_equal(np.nanmin(d_f, axis=0), np.nanmin(d_m, axis=0))
    # the call it names as holding each minimum holds it in the every-tick measure too
    every, argmin = sims["minimum"].distance_every, sims["minimum"].ground_truth.argmin
    for s in range(d_f.shape[1]):
        if np.isfinite(d_f[:, s]).any():
            assert argmin[s] >= 0
            assert d_f[argmin[s] * every, s] == np.nanmin(d_f[:, s]), s


def test_capsule_segments_or_spheres_give_the_same_minima():
    """Replaying a run's states into the measure with the robot's capsule segments (one
    compiled bound pass) and without them (spheres, the robot placed at every call) gives
    the same exact minima."""
    sim = build_simulation(TASKS / "panda_moving_obstacle.yaml", "none", duration_s=3.0,
                           ground_truth="minimum", convex_meshes=True, tick_budget_s=1e6)
    res = sim.run()
    gt = sim.ground_truth
    qs, poses = res.arrays["q"], res.arrays["source_T"]
    minima = {}
    for with_caps in (True, False):
        gt.reset()
        for q, T in zip(qs, poses, strict=True):
            E = sim.robot.kinematics(q).capsule_endpoints if with_caps else None
            gt.distances(q, 0.0, T, E)
        refined = gt.refine()
        minima[with_caps] = np.nanmin([d.per_source for d in refined.values()], axis=0)
    assert np.isfinite(minima[True]).all()
    np.testing.assert_array_equal(minima[True], minima[False])
    assert minima[True][0] == res.metrics["min_distance_obstacle_m"]
