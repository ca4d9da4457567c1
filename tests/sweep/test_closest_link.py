"""The row's ``closest_link`` is the link hit: the same as the every-tick measure's link at
its minimum, also in a run whose sweep series holds its minimum at a second tick as a
lower bound (Panda approach 863 with hqp's rows alone, the escape planner off: the box
hits link 3, link 2 is near)."""

import numpy as np

from kssf_qp.scenario.build import build_simulation
from kssf_qp.sweep.scenario import make_scenario, scenario_task
from kssf_qp.sweep.spec import load_sweep
from kssf_qp.sweep.worker import frozen_for, robot_for, run_scenario

from .helpers import ROOT


def test_closest_link_equals_the_every_tick_measure():
    spec = load_sweep(ROOT / "sweeps" / "panda_approach.yaml", controllers=["hqp"],
                      sets=[("tick_budget_s", 100.0),
                            ("controllers.hqp.escape.enabled", False)])
    row = run_scenario(spec, 863)[0]
    assert row["error"] is None
    task = scenario_task(spec, make_scenario(spec, 863, frozen_for))
    sim = build_simulation(task, "hqp", robot=robot_for(task), ground_truth=True,
                           convex_meshes=True)
    res = sim.run()
    d = res.arrays["d_source"]
    k, s = np.unravel_index(np.nanargmin(d), d.shape)
    d_min, link = sim.ground_truth.checker.closest_link(res.arrays["q"][k],
                                                         res.arrays["source_T"][k], int(s))
    assert d_min == row["min_distance_human_m"] < 0
    assert row["closest_link"] == link == "panda_link3"
