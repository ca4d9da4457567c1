"""hqp's fallback path: a failed solve with safety rows is a counted fallback (not a
stop), a fallback tick that then overruns is a stop and only a stop, the last command
is scaled (not clipped joint by joint) into the box, and rows of the wrong width are a
stop on both cascade paths."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.cascade import Cascade, CascadeResult
from kssf_qp.controllers.factory import build_controller
from kssf_qp.controllers.hqp import _scaled_into
from kssf_qp.controllers.limits import Constraint
from kssf_qp.controllers.stops import Stop, StopReason
from kssf_qp.world import BoxSource, ConstantTwist

from .fakes import rows_task


def _scene(panda):
    q = np.asarray(panda.q_neutral, dtype=float)
    kin = panda.kinematics(q, np.zeros(panda.n))
    T = np.eye(4)
    T[:3, 3] = kin.capsule_endpoints[5].mean(axis=0) + np.array([0.2, 0.0, 0.0])
    src = BoxSource("hand", "human", (0.1, 0.1, 0.1), ConstantTwist(T, (0, 0, 0), (0, 0, 0)),
                    gamma=2.75)
    ctrl = build_controller("hqp", panda, {}, "hqp")
    targets = {a.name: EETarget(np.array(kin.ee_pose(a.name))) for a in panda.arms}
    ctrl.reset(q.copy())
    ctrl.step(ControlInput(0.0, kin, targets, [src.state(0.0)], q=q))
    return ctrl, kin, targets, src, q


def test_fallback_is_counted_and_a_stop_is_not_a_fallback(panda, caplog):
    ctrl, kin, targets, src, q = _scene(panda)
    assert ctrl.constraints, "the default hqp has distance rows"
    ctrl.cascade.solve = lambda *a, **k: CascadeResult(None, [], Stop(StopReason.SOLVER, "x"))
    out = ctrl.step(ControlInput(0.004, kin, targets, [src.state(0.004)], q=q))
    assert out.fallback and not out.stopped and ctrl.fallbacks == 1
    with caplog.at_level(logging.CRITICAL):
        out = ctrl.step(ControlInput(0.008, kin, targets, [src.state(0.008)], q=q,
                                     tick_elapsed_s=1.0))  # then the tick overruns
    assert out.stopped and not out.fallback
    assert ctrl.fallbacks == 1 and ctrl.failsafe.protective_stops == 1


def test_scaled_into_keeps_the_direction_when_a_bound_is_zero():
    v = np.array([1.0, 1.0])
    assert _scaled_into(v, np.array([-1.0, -1.0]), np.array([0.0, 2.0])) == pytest.approx(
        [0.0, 0.0])
    assert _scaled_into(v, np.array([-1.0, -1.0]), np.array([0.5, 2.0])) == pytest.approx(
        [0.5, 0.5])
    assert _scaled_into(-v, np.array([-2.0, -0.25]), np.array([1.0, 1.0])) == pytest.approx(
        [-0.25, -0.25])



@pytest.mark.parametrize("use_numba", [True, False])
@pytest.mark.parametrize("width", [2, 4])
def test_rows_of_the_wrong_width_are_refused(use_numba, width):
    n = 3
    c = Cascade([[rows_task(np.eye(n), np.ones(n))]], n, "proxsuite", SolverSettings(), 1e-9,
                use_numba=use_numba)
    res = c.solve(None, -np.ones(n), np.ones(n),
                  Constraint(np.ones((2, width)), np.ones(2), np.zeros(2)))
    assert res.qdot is None and res.reason.reason is StopReason.OTHER
    assert "do not fit 3 joints" in res.reason.message
