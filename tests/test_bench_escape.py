"""`kssf-qp bench escape` times the planner inside the loop without changing the run, and
refuses a sweep whose hqp block has no planner (no timing assertions: the figures are the
benchmark's output)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kssf_qp.bench import escape as be
from kssf_qp.data import SWEEPS_DIR
from kssf_qp.errors import KssfError


def test_the_timed_run_is_the_run_and_the_figures_are_consistent(tmp_path):
    from kssf_qp.cli.main import main
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario, scenario_task
    from kssf_qp.sweep.spec import load_sweep

    out = tmp_path / "escape.json"
    assert main(["bench", "escape", "--scenarios", "1", "--json", str(out)]) in (0, None)
    got = json.loads(out.read_text())
    (row,) = got["scenarios"]
    assert row["index"] == 1 and 0 < row["moving_ticks"] <= row["ticks"]
    assert 0 < row["escape_ticks"] <= row["moving_ticks"] and row["plans"] > 0
    p = row["planner_us"]
    assert 0.0 < p["median"] <= p["p99"] <= p["max"]
    assert 0.0 < row["tick_us"]["median"] <= row["tick_us"]["p99"]
    assert 0.0 < row["tick_us_rows_alone"]["median"]
    assert got["pooled"]["moving_ticks"] == row["moving_ticks"]
    assert 0.0 < got["pooled"]["planner_share"] < 1.0
    # the same scenario run plainly: the same motion (the timing wrappers change nothing)
    spec = load_sweep(SWEEPS_DIR / "panda_approach.yaml")
    task = scenario_task(spec, make_scenario(spec, 1, worker.frozen_for))
    res = build_simulation(task, "hqp", robot=worker.robot_for(task), ground_truth=False).run()
    assert res.metrics["escape_ticks"] == row["escape_ticks"]
    assert len(res.arrays["tick_us"]) == row["ticks"]
    sim = build_simulation(task, "hqp", robot=worker.robot_for(task), ground_truth=False)
    timed = be._run(sim, "wall", True)
    assert np.array_equal(timed["result"].arrays["q"], res.arrays["q"])  # the same motion
    assert np.array_equal(timed["result"].arrays["qdot"], res.arrays["qdot"])
    assert int(timed["fast"].sum()) == row["moving_ticks"]
    assert np.isfinite(timed["planner_us"]).sum() == row["ticks"]  # called every tick
    # the ticks counted as "a source moves fast" are the run's own, tick by tick (not
    # shifted by the warm-up's steps): from the sources' states at the run's times
    ms2 = sim.controller.cfg.escape.min_speed_mps ** 2
    want = np.array([any(st.kind in ("obstacle", "human") and st.valid
                         and float(st.v_o @ st.v_o) > ms2
                         for st in (src.state(float(t)) for src in sim.sources))
                     for t in res.arrays["t"]])
    assert np.array_equal(timed["fast"], want) and 0 < want.sum() < len(want)
    assert np.all(timed["fast"][res.arrays["escape"]])  # the planner acts only on those
    assert "step" not in vars(sim.controller) and "command" not in vars(sim.controller.escape)


def test_a_sweep_without_the_planner_and_bad_indices_are_refused():
    with pytest.raises(KssfError, match="escape planner off"):
        be.bench_scenarios(SWEEPS_DIR / "baxter_approach.yaml", [0])
    with pytest.raises(KssfError, match=r"scenario 5000 is not in .* indices 0-999"):
        be.bench_scenarios(SWEEPS_DIR / "panda_approach.yaml", [1, 5000])
    for bad in ("x", "-1", "3-a", "", "5-2", "1,,2", "3,3"):
        with pytest.raises(KssfError, match="--scenarios must be"):
            be.scenario_indices(bad)
    assert be.scenario_indices("2-4") == [2, 3, 4] and be.scenario_indices("5,1") == [5, 1]
