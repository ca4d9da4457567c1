"""Every shipped sweep file validates and makes its first scenario."""

from pathlib import Path

import pytest

from kssf_qp.sweep import worker
from kssf_qp.sweep.scenario import make_scenario, scenario_task
from kssf_qp.sweep.spec import load_sweep

SWEEPS = sorted((Path(__file__).resolve().parents[2] / "sweeps").glob("*.yaml"))


def test_the_required_sweeps_are_there():
    assert {"panda_approach", "baxter_approach", "baxter_reach"} <= {p.stem for p in SWEEPS}


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_sweep_file_makes_scenarios(path):
    spec = load_sweep(path, n=2)
    for i in (0, spec.total - 1):
        task = scenario_task(spec, make_scenario(spec, i, worker.frozen_for))
        for name in spec.controllers:
            assert task.controller_type(name) in ("none", "pinv", "hqp")
