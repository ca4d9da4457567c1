"""What the builder makes of task options."""

from dataclasses import replace
from pathlib import Path

from kssf_qp.scenario import build_simulation, load_task
from kssf_qp.scenario.build import build_robot

TASKS = Path(__file__).resolve().parents[2] / "tasks"


def test_self_collision_switch_reaches_the_robot():
    spec = load_task(TASKS / "exp1_self_collision.yaml")
    on = build_robot(spec).self_collision
    assert on["left"] and on["right"]
    off = build_robot(replace(spec, self_collision=False)).self_collision
    assert off == {"left": [], "right": []}


def test_tick_budget_reaches_the_fail_safe(tmp_path):
    text = (TASKS / "panda_reach.yaml").read_text()
    f = tmp_path / "reach.yaml"  # the shipped file lifts the budget; this copy does not
    f.write_text("\n".join(ln for ln in text.splitlines()
                           if not ln.startswith("tick_budget_s")) + "\n")
    spec = load_task(f)
    assert spec.tick_budget_s == spec.period_s          # default: the control period
    sim = build_simulation(spec, "hqp", ground_truth=False, tick_budget_s=0.5)
    assert sim.controller.failsafe.max_tick_s == 0.5
