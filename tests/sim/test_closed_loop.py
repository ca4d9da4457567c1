"""Closed-loop runs through the whole harness (task file -> simulation -> metrics)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from kssf_qp.scenario.build import build_simulation
from kssf_qp.scenario.task import load_task
from kssf_qp.sim.ground_truth import true_pose
from kssf_qp.sim.metrics import METRIC_NAMES
from kssf_qp.sim.run_file import load_run

TASKS = Path(__file__).resolve().parents[2] / "tasks"
READY = yaml.safe_load((TASKS / "exp1_self_collision.yaml").read_text())["initial_q"]


def _task(tmp_path, cfg):
    p = tmp_path / "task.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return load_task(p)


def _final_errors(sim, result):
    """Final EE position errors [m] per arm, recomputed from the last state."""
    q_end = result.arrays["q"][-1] + result.arrays["qdot"][-1] * sim.period_s
    kin = sim.robot.kinematics(q_end, np.zeros(sim.robot.n))
    out = {}
    for arm, traj in sim.targets.items():
        T_d = traj(sim.duration_s).pose
        T = kin.ee_pose(arm)
        out[arm] = (np.linalg.norm(T_d[:3, 3] - T[:3, 3]),
                    np.linalg.norm(pin.log3(T[:3, :3].T @ T_d[:3, :3])))
    return out


def test_none_brings_panda_hand_onto_reachable_target(tmp_path):
    spec = _task(tmp_path, {
        "robot": "panda", "duration_s": 3.0,
        "targets": {"arm": {"waypoints": [{"t": 1.5, "offset": [0.08, -0.12, 0.06],
                                           "rpy": [3.0, 0.2, 0.1]}]}},
    })
    sim = build_simulation(spec, "none", ground_truth=False)
    res = sim.run()
    for arm, (dp, dr) in _final_errors(sim, res).items():
        assert dp < 1e-3, (arm, dp)
        assert dr < 1e-3, (arm, dr)
    assert res.metrics["nonfinite_commands"] == 0


def test_none_brings_both_baxter_arms_onto_reachable_targets(tmp_path):
    spec = _task(tmp_path, {
        "robot": "baxter", "duration_s": 3.0,
        "initial_q": READY,   # grippers down in front, away from wrist singularities
        "targets": {
            "left": {"waypoints": [{"t": 1.5, "offset": [0.05, -0.10, 0.10]}]},
            "right": {"waypoints": [{"t": 1.5, "offset": [0.10, 0.05, -0.05]}]},
        },
    })
    sim = build_simulation(spec, "none", ground_truth=False)
    res = sim.run()
    errs = _final_errors(sim, res)
    assert set(errs) == {"left", "right"}
    for arm, (dp, dr) in errs.items():
        assert dp < 1e-3, (arm, dp)
        assert dr < 1e-3, (arm, dr)


def test_run_file_round_trip_and_metrics(tmp_path):
    spec = load_task(TASKS / "panda_moving_obstacle.yaml")
    sim = build_simulation(spec, "hqp", duration_s=0.4)
    res = sim.run()
    assert tuple(res.metrics) == METRIC_NAMES
    assert res.metrics["ticks"] == 100
    assert res.metrics["min_distance_obstacle_m"] is not None
    assert res.metrics["min_distance_human_m"] is None       # no human in this task
    res.save(tmp_path / "run.npz")
    back = load_run(tmp_path / "run.npz")
    for key, arr in res.arrays.items():
        np.testing.assert_array_equal(getattr(back, key), arr, err_msg=key)
    assert back.meta["controller"] == "hqp"
    assert [s.name for s in back.sources] == ["box"]
    # the recorded ground-truth distance is that of the recorded state
    k = 50
    d = sim.ground_truth.distances(back.q[k], back.t[k])
    assert abs(d.obstacle - back.d_obstacle[k]) < 1e-9


def test_run_file_holds_one_distance_curve_per_source(tmp_path):
    spec = load_task(TASKS / "exp4_task_relaxation.yaml")
    sim = build_simulation(spec, "none", duration_s=0.2)
    back = load_run(sim.run().save(tmp_path / "run.npz"))
    names = [s.name for s in back.sources]
    assert back.d_source.shape == (back.n_samples, len(names)) and len(names) == 8
    measured = np.flatnonzero(np.isfinite(back.d_human))
    assert measured.size >= 2
    # the merged curve is the smallest of the per-source ones; those are coal distances of
    # the recorded state to each source's true pose, in the order of meta.sources
    np.testing.assert_array_equal(back.d_human[measured],
                                  np.min(back.d_source[measured], axis=1))
    checker = sim.ground_truth.checker
    for k in measured[[0, -1]]:
        poses = [true_pose(s, back.t[k]) for s in sim.sources]
        np.testing.assert_allclose(back.d_source[k], checker.external_distances(back.q[k], poses),
                                   atol=1e-12)
    assert np.all(np.isnan(np.delete(back.d_source, measured, axis=0)))  # not measured: NaN
    assert len(set(np.round(back.d_source[measured[0]], 9))) > 1  # distinct curves, not merged
