"""Fixtures of the sweep tests."""

import pytest

from .helpers import write_sweep


@pytest.fixture
def tiny_sweep(tmp_path):
    from kssf_qp.sweep.spec import load_sweep

    # a 100 s tick budget: a loaded machine must not trigger the overrun stop
    return load_sweep(write_sweep(tmp_path), sets=[("tick_budget_s", 100.0)])
