"""Run metrics: limit-violation counting, null where not applicable, timing figures."""

import numpy as np

from kssf_qp.sim.metrics import METRIC_NAMES, compute_metrics


def _run(T=100, n=3, A=1):
    return {
        "q": np.zeros((T, n)), "qdot": np.zeros((T, n)), "tick_us": np.full(T, 100.0),
        "ee_pos_err": np.zeros((T, A)), "ee_rot_err": np.zeros((T, A)), "m": np.ones((T, A)),
        "d_human": np.full(T, np.nan), "d_obstacle": np.full(T, np.nan),
        "d_self": np.full(T, np.nan), "stopped": np.zeros(T, bool),
        "nonfinite": np.zeros(T, bool),
    }


LIM = {"q_min": -np.ones(3), "q_max": np.ones(3), "qdot_max": np.full(3, 2.0),
       "period_s": 0.004}


def test_every_metric_present_and_not_applicable_is_none():
    m = compute_metrics(_run(), has_relaxation=False, **LIM)
    assert tuple(m) == METRIC_NAMES
    for key in ("min_distance_human_m", "min_distance_obstacle_m", "min_distance_self_m",
                "relaxation_min_m", "relaxed_time_s"):
        assert m[key] is None, key
    assert m["ticks"] == 100 and abs(m["duration_s"] - 0.4) < 1e-12


def test_violations_counted_per_tick():
    run = _run()
    run["q"][10, 0] = 1.01          # position violation
    run["q"][11, 2] = -1.5          # another tick
    run["qdot"][20, 1] = 2.1        # velocity violation
    run["qdot"][20, 2] = -2.5       # same tick: counted once
    run["q"][30, 0] = 1.0           # exactly at the bound: not a violation
    m = compute_metrics(run, has_relaxation=False, **LIM)
    assert m["joint_position_violations"] == 2
    assert m["joint_velocity_violations"] == 1


def test_distances_relaxation_timing_and_stops():
    run = _run(A=2)
    run["d_human"][:] = np.linspace(0.5, 0.2, 100)
    run["d_human"][::2] = np.nan                  # measured every other tick
    run["m"][40:50, 1] = 0.3
    run["m"][45:55, 0] = 0.8
    run["tick_us"][5] = 5000.0                    # one deadline miss
    run["stopped"][7] = True
    run["ee_pos_err"][:, 0] = 0.01
    m = compute_metrics(run, has_relaxation=True, **LIM)
    assert abs(m["min_distance_human_m"] - run["d_human"][99]) < 1e-12
    assert m["relaxation_min_m"] == 0.3
    assert abs(m["relaxed_time_s"] - 15 * 0.004) < 1e-12   # ticks 40..54 on any arm
    assert m["deadline_misses"] == 1 and m["tick_us_max"] == 5000.0
    assert m["tick_us_median"] == 100.0
    assert m["protective_stops"] == 1
    assert abs(m["ee_position_error_rms_m"] - 0.01 / np.sqrt(2)) < 1e-12


def test_stopped_ticks_do_not_count_as_relaxed():
    run = _run()
    run["stopped"][:5] = True
    run["m"][:5] = 0.0          # what a controller may report while stopped
    run["m"][50] = 0.5
    m = compute_metrics(run, has_relaxation=True, **LIM)
    assert m["relaxation_min_m"] == 0.5
    assert abs(m["relaxed_time_s"] - 0.004) < 1e-12
    assert m["protective_stops"] == 5
