"""Experiment #2 (kssf_qp/reproduce/exp2.py): a quick version at the fastest speed only.

The full six-speed run is `kssf-qp reproduce exp2`; here one speed (2.5 m/s, the one the
task file's own acceleration could not reach) with a short settle time, run through the
CLI so that the JSON it writes is what the tests read (``conftest.exp2_fast``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.field import SafetyField, gradient_reversal_speed
from kssf_qp.reproduce import exp2
from kssf_qp.world.motion import motion_from_config


@pytest.fixture(scope="module")
def fast_result(exp2_fast):
    return exp2_fast


def test_cli_json_keys_and_paper(fast_result):
    res, _ = fast_result
    for key in ("speeds_mps", "reached_speeds_mps", "accel_mps2", "static_increase_pct",
                "kinetostatic_increase_pct", "increase_cm", "kinetostatic_over_static_pct",
                "fast_over_slow_pct", "min_distance_m", "final_distance_m",
                "frozen_final_distance_m", "definition", "paper", "t_min_s",
                "protective_stops", "reversed_gradient_ticks", "ee_speed_at_arrival_mps",
                "travel_m", "accel_fraction", "plots"):
        assert key in res, key
    assert "profiles" not in res  # the bulky time series stay out of the JSON
    assert res["speeds_mps"] == [2.5]
    assert len(res["static_increase_pct"]) == len(res["kinetostatic_increase_pct"]) == 1
    assert set(res["min_distance_m"]) == {"static", "kinetostatic", "frozen"}
    assert all(len(v) == 1 for v in res["min_distance_m"].values())
    assert res["paper"] == {"static_fast_pct": 6.6, "kinetostatic_fast_pct": 19.3}
    assert "frozen" in res["definition"] and "d_min" in res["definition"]


def test_the_requested_peak_speed_is_reached(fast_result):
    """Measured from the box poses the run recorded, not read back from the profile."""
    res, _ = fast_result
    assert res["reached_speeds_mps"][0] == pytest.approx(2.5, rel=1e-6)
    assert res["accel_mps2"][0] == pytest.approx(2.5**2 / (2 * 0.25 * 0.6), rel=1e-12)
    # with the task file's own a_max the same request is capped far below 2.5 m/s
    raw = exp2.read_task()
    m = exp2.variant(raw, 2.5, False, 0.0, accel_fraction=None)["sources"][0]["motion"]
    assert motion_from_config(m, "m").profile.v_peak == pytest.approx(math.sqrt(0.6 * 2.0))


def test_increases_are_recomputed_from_the_min_distances(fast_result):
    res, _ = fast_result
    d = res["min_distance_m"]
    for mode in ("static", "kinetostatic"):
        pct = res[f"{mode}_increase_pct"][0]
        assert math.isfinite(pct), (mode, pct)
        expect = (d[mode][0] - d["frozen"][0]) / d["frozen"][0] * 100.0
        assert pct == pytest.approx(expect, rel=1e-12), (mode, d)
        assert res["increase_cm"][mode][0] == pytest.approx(
            (d[mode][0] - d["frozen"][0]) * 100, rel=1e-12)
    assert res["kinetostatic_over_static_pct"][0] == pytest.approx(
        (d["kinetostatic"][0] - d["static"][0]) / d["static"][0] * 100, rel=1e-12)
    # the two fields give different runs (eq. 6 vs eq. 7), not one run reported twice
    assert d["static"][0] != d["kinetostatic"][0], d


def test_frozen_min_distance_is_the_gap_at_the_goal(fast_result):
    """The `none` run holds q0, so its d_min is the coal distance robot <-> box at goal."""
    from kssf_qp.robot.collision import CollisionChecker
    from kssf_qp.scenario.build import build_robot, initial_q
    from kssf_qp.scenario.task import parse_task

    res, _ = fast_result
    raw = exp2.read_task()
    spec = parse_task(raw, exp2.TASK_FILE)
    robot = build_robot(spec)
    q0 = initial_q(spec, robot)
    box = raw["sources"][exp2.FOREARM]
    mcfg = box["motion"]
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*mcfg["pose"]["rpy"])
    u = np.asarray(mcfg["direction"], float)
    p0 = np.asarray(mcfg["pose"]["position"], float)
    T[:3, 3] = p0 + mcfg["distance"] * u / np.linalg.norm(u)
    gap = float(CollisionChecker(robot, [("box", np.asarray(box["size"], float))])
                .external_distances(q0, [T])[0])
    assert 0.01 < gap < 0.06, gap  # the design: 2-5 cm short of the wrist
    assert res["min_distance_m"]["frozen"][0] == pytest.approx(gap, abs=1e-6), (res, gap)
    assert res["frozen_final_distance_m"][0] == pytest.approx(gap, abs=1e-6)


def test_plots_written(fast_result):
    res, out = fast_result
    assert res["plots"] == [str(out / "exp2.png"), str(out / "exp2_fig16.png")]
    for p in res["plots"]:
        assert (out / p.split("/")[-1]).stat().st_size > 5000


def test_reversed_gradient_ticks_on_a_synthetic_approach():
    """One control point approaching the box on its x axis at a constant speed: every
    tick after the first is reversed iff the capped speed exceeds the threshold there."""
    field = SafetyField.box([0.08, 0.08, 0.28], 2.75)
    dt, n = 0.004, 20
    for speed in (1.0, 2.5):
        x = 0.9 - speed * dt * np.arange(n)
        arrays = {"source_T": np.tile(np.eye(4), (n, 1, 1, 1)),
                  "cp_pos": np.stack([x, 0 * x, 0 * x], axis=1)[:, None, :]}
        ticks = exp2.reversed_gradient_ticks(arrays, field, dt)
        s_star = gradient_reversal_speed(field, np.stack([x, 0 * x, 0 * x], 1))
        cap = 2.75 / (x + field.bounding_radius)
        expect = int((np.minimum(speed, cap)[1:] > s_star[1:]).sum())
        assert ticks == expect
        assert (ticks > 0) == (speed == 2.5)  # 1 m/s is below s* ~ 2 m/s at 0.9 m
    # the box moving toward a still point is the same relative motion
    x_box = speed * dt * np.arange(n)
    T = np.tile(np.eye(4), (n, 1, 1, 1))
    T[:, 0, 0, 3] = x_box
    arrays = {"source_T": T, "cp_pos": np.tile([[[0.9, 0.0, 0.0]]], (n, 1, 1))}
    assert exp2.reversed_gradient_ticks(arrays, field, dt) == expect


def test_variant_sets_speed_accel_travel_field_and_duration():
    raw = exp2.read_task()
    v = exp2.variant(raw, 0.25, kinetic=False, settle_s=0.5)
    m = v["sources"][exp2.FOREARM]["motion"]
    assert m["v_max"] == 0.25 and v["field"]["kinetic"] is False
    assert raw["sources"][exp2.FOREARM]["motion"]["v_max"] != 0.25  # input not mutated
    d, a, t0 = m["distance"], m["a_max"], m["t_start"]
    assert a == pytest.approx(0.25**2 / (2 * 0.25 * d))
    # trapezoid closed form: accelerating over a quarter of d, t_end = t0 + 1.5 d / v
    assert v["duration_s"] == pytest.approx(t0 + 1.5 * d / 0.25 + 0.5, rel=1e-12)
    assert motion_from_config(m, "m").t_end == pytest.approx(v["duration_s"] - 0.5)
    assert motion_from_config(m, "m").profile.v_peak == pytest.approx(0.25)
    w = exp2.variant(raw, 1.0, kinetic=True, settle_s=0.0, travel_m=0.55)
    assert w["field"]["kinetic"] is True
    assert w["sources"][exp2.FOREARM]["motion"]["distance"] == 0.55


@pytest.mark.parametrize(("d", "f", "expect"), [(0.04, 0.03, 100 / 3), (0.03, 0.03, 0.0),
                                               (0.015, 0.03, -50.0)])
def test_increase_pct_values(d, f, expect):
    assert exp2.increase_pct(d, f) == pytest.approx(expect, rel=1e-12)


@pytest.mark.parametrize(("d", "f"), [(0.01, 0.0), (float("nan"), 0.03), (0.02, float("inf")),
                                      (-0.01, 0.03)])
def test_increase_pct_rejects_bad_distances(d, f):
    with pytest.raises(ConfigError):
        exp2.increase_pct(d, f)


@pytest.mark.parametrize("kw", [{"controller": "none"}, {"speeds_mps": ()},
                                {"speeds_mps": (0.0,)}, {"settle_s": -1.0},
                                {"speeds_mps": (float("nan"),)}, {"accel_fraction": 0.7},
                                {"travel_m": 0.0}])
def test_run_exp2_rejects_bad_arguments(kw):
    with pytest.raises(ConfigError):
        exp2.run_exp2(**kw)


def test_read_task_rejects_a_file_without_the_trapezoid(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text("robot: baxter\nduration_s: 1\ntargets: {right: hold}\n"
                 "sources: [{type: box, name: b, size: [0.1, 0.1, 0.1]}]\n")
    with pytest.raises(ConfigError, match="linear_trapezoid"):
        exp2.read_task(p)
    with pytest.raises(ConfigError, match="not found"):
        exp2.read_task(tmp_path / "missing.yaml")


def test_recorded_task_path_does_not_name_the_checkout(tmp_path, monkeypatch):
    """Below the working directory: the relative path; elsewhere: the file name."""
    (tmp_path / "tasks").mkdir()
    monkeypatch.chdir(tmp_path)
    assert exp2.recorded_path(tmp_path / "tasks" / "exp2.yaml") == "tasks/exp2.yaml"
    assert exp2.recorded_path("tasks/exp2.yaml") == "tasks/exp2.yaml"
    assert exp2.recorded_path(tmp_path.parent / "elsewhere" / "x.yaml") == "x.yaml"
