"""Every task file in tasks/ validates and runs end to end with every controller, and the
compare command's JSON holds every metric."""

import json
from pathlib import Path

import numpy as np
import pytest

from kssf_qp.cli.main import main
from kssf_qp.controllers.factory import CONTROLLER_TYPES
from kssf_qp.scenario import build_simulation, load_task
from kssf_qp.sim.metrics import METRIC_NAMES

TASKS = sorted((Path(__file__).resolve().parents[1] / "tasks").glob("*.yaml"))


def test_the_paper_experiments_are_there():
    names = {p.stem for p in TASKS}
    for required in ("exp1_self_collision", "exp2_human_arm_speeds", "exp3_human_coexistence",
                     "exp4_task_relaxation", "panda_moving_obstacle"):
        assert required in names
    for p in TASKS:   # gamma by the rule of sec. 4.1, stated in each file
        assert "2.75" in p.read_text(), p


@pytest.mark.parametrize("task", TASKS, ids=[p.stem for p in TASKS])
def test_task_validates(task, capsys):
    assert main(["validate", str(task)]) == 0
    assert f"{task}: ok" in capsys.readouterr().out


@pytest.mark.parametrize("controller", CONTROLLER_TYPES)
@pytest.mark.parametrize("task", TASKS, ids=[p.stem for p in TASKS])
def test_task_runs_with_every_controller(task, controller):
    sim = build_simulation(load_task(task), controller, duration_s=0.2)
    res = sim.run()
    m = res.metrics
    assert tuple(m) == METRIC_NAMES
    assert m["ticks"] == 50 and m["nonfinite_commands"] == 0
    assert np.all(np.isfinite(res.arrays["q"]))
    # distances are measured for exactly the kinds of sources the task has
    kinds = {s.kind for s in sim.sources}
    assert (m["min_distance_human_m"] is None) == ("human" not in kinds)
    assert (m["min_distance_obstacle_m"] is None) == ("obstacle" not in kinds)
    assert (m["relaxation_min_m"] is None) == (controller == "none")


def test_compare_json_holds_every_metric(tmp_path, capsys):
    out = tmp_path / "c.json"
    task = next(p for p in TASKS if p.stem == "panda_moving_obstacle")
    assert main(["compare", str(task), "--duration", "0.2", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["task"] == "panda_moving_obstacle"
    assert set(data["controllers"]) == {"none", "pinv", "hqp"}
    for metrics in data["controllers"].values():
        assert set(metrics) == set(METRIC_NAMES)
    printed = capsys.readouterr().out
    assert "min_distance_obstacle_m" in printed and "hqp" in printed


def test_bad_input_exit_code_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: panda\nduration_s: -1\ntargets: {arm: hold}\n")
    assert main(["run", str(bad)]) == 2
    assert "duration_s: must be > 0" in capsys.readouterr().err
