"""The kinematics micro-benchmark (no timing asserts: only that it measures and validates)."""

from __future__ import annotations

import math

import pytest

from kssf_qp.errors import KssfError
from kssf_qp.robot.bench import time_kinematics


def test_time_kinematics_returns_a_median(panda, monkeypatch):
    calls = []
    real = type(panda).kinematics

    def counting(self, q, qdot=None):
        calls.append(1)
        return real(self, q, qdot)

    monkeypatch.setattr(type(panda), "kinematics", counting)
    us = time_kinematics(panda, 25)
    assert math.isfinite(us) and us > 0.0
    assert len(calls) == 26  # one warm-up + n timed calls


@pytest.mark.parametrize("n", [0, -3, 2.5, True])
def test_bad_n_is_rejected(panda, n):
    with pytest.raises(KssfError, match="n must be an integer >= 1"):
        time_kinematics(panda, n)
