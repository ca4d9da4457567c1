"""Experiment #2 (kssf_qp/reproduce/exp2.py): a quick version at the fast speed only.

The full three-speed run is `kssf-qp reproduce exp2`; here one speed with a short settle
time keeps the test at a few seconds of simulation per run.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.reproduce import exp2
from kssf_qp.world.motion import motion_from_config


@pytest.fixture(scope="module")
def fast_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp2")
    return exp2.run_exp2("pinv", out, speeds_mps=(1.0,), settle_s=0.3), out


def test_result_keys_lengths_and_paper(fast_result):
    res, _ = fast_result
    for key in ("speeds_mps", "static_increase_pct", "kinetostatic_increase_pct",
                "min_distance_m", "definition", "paper", "t_min_s", "protective_stops"):
        assert key in res, key
    assert res["speeds_mps"] == [1.0]
    assert len(res["static_increase_pct"]) == len(res["kinetostatic_increase_pct"]) == 1
    assert set(res["min_distance_m"]) == {"static", "kinetostatic", "frozen"}
    assert all(len(v) == 1 for v in res["min_distance_m"].values())
    assert res["paper"] == {"static_fast_pct": 6.6, "kinetostatic_fast_pct": 19.3}
    assert "frozen" in res["definition"] and "d_min" in res["definition"]


def test_increases_are_recomputed_from_the_min_distances(fast_result):
    res, _ = fast_result
    d = res["min_distance_m"]
    for mode in ("static", "kinetostatic"):
        pct = res[f"{mode}_increase_pct"][0]
        assert math.isfinite(pct), (mode, pct)
        expect = (d[mode][0] - d["frozen"][0]) / d["frozen"][0] * 100.0
        assert pct == pytest.approx(expect, rel=1e-12), (mode, d)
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


def test_plot_written(fast_result):
    res, out = fast_result
    png = out / "exp2.png"
    assert res["plot"] == str(png)
    assert png.stat().st_size > 5000


def test_variant_sets_speed_field_and_duration():
    raw = exp2.read_task()
    v = exp2.variant(raw, 0.25, kinetic=False, settle_s=0.5)
    m = v["sources"][exp2.FOREARM]["motion"]
    assert m["v_max"] == 0.25 and v["field"]["kinetic"] is False
    assert raw["sources"][exp2.FOREARM]["motion"]["v_max"] != 0.25  # input not mutated
    # trapezoid closed form: t_start + v/a + d/v when d >= v^2/a
    d, a, t0 = m["distance"], m["a_max"], m["t_start"]
    assert d >= 0.25**2 / a
    assert v["duration_s"] == pytest.approx(t0 + 0.25 / a + d / 0.25 + 0.5, rel=1e-12)
    assert motion_from_config(m, "m").t_end == pytest.approx(v["duration_s"] - 0.5)
    assert exp2.variant(raw, 1.0, kinetic=True, settle_s=0.0)["field"]["kinetic"] is True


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
                                {"speeds_mps": (float("nan"),)}])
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
