"""Protective stops happen exactly on the injected fault ticks and the run goes on."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.config import (
    EvasionConfig,
    FailSafeConfig,
    HqpConfig,
    PinvConfig,
    RelaxationConfig,
)
from kssf_qp.controllers.hqp import HqpController
from kssf_qp.controllers.limits import Box
from kssf_qp.controllers.pinv import PinvController
from kssf_qp.controllers.stops import Stop, StopReason

from .fakes import FakeBank, box_source, no_constraints, panda

DT = 0.004
FS = FailSafeConfig(tracking_timeout_s=0.1, max_tick_s=0.5)  # generous: no load-induced stops


def _make(name, robot):
    common = dict(evasion=EvasionConfig(k_v=0.05), relaxation=RelaxationConfig(True, 50.0, 0.2),
                  failsafe=FS)
    if name == "pinv":
        return PinvController(robot, PinvConfig(**common), bank_factory=FakeBank)
    return HqpController(robot, HqpConfig(**common, constraints=no_constraints()),
                         bank_factory=FakeBank)


def _human(t, valid=True, nan=False):
    T = pin.SE3(np.eye(3), np.array([0.5, 0.3 + 0.1 * np.sin(t), 0.4])).homogeneous
    if nan:
        T[0, 3] = np.nan
    return box_source("human_torso", T, kind="human", v_o=(0, 0.1 * np.cos(t), 0), valid=valid)


#: the kind of stop each injected fault must give
FAULT_STOP = {"invalid": StopReason.INVALID_SOURCE, "overrun": StopReason.TICK_OVERRUN,
              "nan_target": StopReason.NONFINITE_TARGET, "bad_bounds": StopReason.SOLVER,
              "nan_pose": StopReason.STALE_SOURCE}


@pytest.mark.parametrize("name", ["pinv", "hqp"])
def test_stops_exactly_on_injected_faults(name):
    robot = panda()
    ctrl = _make(name, robot)
    q = robot.q_neutral.copy()
    ctrl.reset(q)
    T0 = robot.kinematics(q).ee_pose("arm").copy()
    target = T0.copy()
    target[:3, 3] += [0.05, -0.05, 0.05]
    # fault schedule: tick -> kind
    faults = {20: "invalid", 21: "invalid", 40: "overrun", 60: "nan_target"}
    faults.update({k: "nan_pose" for k in range(100, 100 + 40)})  # 40 ticks = 0.16 s of NaN
    if name == "hqp":
        faults[80] = "bad_bounds"
    n_ticks = 220
    expected = set()
    stopped = []
    real_bounds = getattr(ctrl, "bounds", None)
    for k in range(n_ticks):
        t = k * DT
        kind = faults.get(k)
        src = _human(t, valid=(kind != "invalid"), nan=(kind == "nan_pose"))
        tgt = EETarget(target)
        if kind == "nan_target":
            bad = target.copy()
            bad[1, 3] = np.nan
            tgt = EETarget(bad)
        elapsed = 1.0 if kind == "overrun" else 0.0
        if kind == "bad_bounds":
            ctrl.bounds = lambda q_: Box(np.full(7, 1.0), np.full(7, -1.0))  # lb > ub
        kin = robot.kinematics(q)
        out = ctrl.step(ControlInput(t, kin, {"arm": tgt}, [src], tick_elapsed_s=elapsed, q=q))
        if kind == "bad_bounds":
            ctrl.bounds = real_bounds
        if kind in ("invalid", "overrun", "nan_target", "bad_bounds"):
            expected.add(k)
        if kind == "nan_pose" and (k - 100 + 1) * DT > 0.1 + 1e-9:  # held for 0.1 s, then stop
            expected.add(k)
        if out.stopped:
            stopped.append(k)
            assert np.all(out.qdot == 0) and out.reason
            assert out.stop_reason is FAULT_STOP[kind], (k, out.reason)
            assert Stop.parse(out.reason).reason is out.stop_reason, out.reason
        else:
            assert out.stop_reason is None and out.reason is None
        assert np.all(np.isfinite(out.qdot)), k
        q = q + DT * out.qdot
    assert set(stopped) == expected, (sorted(set(stopped) ^ expected))
    assert ctrl.failsafe.protective_stops == len(expected)
    reasons = {r.split(" ")[0] for _, r in ctrl.failsafe.log}
    assert {"invalid", "tick", "stale"} <= reasons, reasons
    kinds = {FAULT_STOP[kind] for k, kind in faults.items() if k in expected}
    assert set(ctrl.failsafe.reasons) == kinds, ctrl.failsafe.reasons
    assert sum(ctrl.failsafe.reasons.values()) == len(expected)
    # the run went on: after the last fault the arm converges to the target
    err = np.linalg.norm(robot.kinematics(q).ee_pose("arm")[:3, 3] - target[:3, 3])
    assert err < 0.02, err


def test_nonfinite_field_gives_stop_not_nan():
    robot = panda()
    ctrl = _make("hqp", robot)
    q = robot.q_neutral.copy()
    src = _human(0.0)

    class NanField:
        m1 = np.zeros(3)
        gamma = 3.0
        bounding_radius = 0.2

        def value_grad(self, r, v):
            return np.full(len(r), np.nan), np.full((len(r), 3), np.nan)

    bad = dataclasses.replace(src, field=NanField())
    kin = robot.kinematics(q)
    tgt = {"arm": EETarget(kin.ee_pose("arm").copy())}
    out = ctrl.step(ControlInput(0.0, kin, tgt, [bad], q=q))
    assert out.stopped and out.reason == "non-finite evasion"
    out = ctrl.step(ControlInput(0.004, kin, tgt, [src], q=q))
    assert not out.stopped


class _CorruptKin:
    """Wraps a Kinematics and makes one of its EE quantities non-finite, in the per-arm
    method (``ee_pose`` / ``ee_jacobian``) and in the stacked attribute (``ee_poses`` /
    ``ee_jacobians``) alike: one corrupted state."""

    def __init__(self, kin, method: str):
        self._kin, self._method = kin, method

    def __getattr__(self, name):
        if name == self._method + "s":  # the stacked form
            return np.full(np.shape(getattr(self._kin, name)), np.nan)
        if name == self._method:
            return lambda arm: np.full(np.shape(getattr(self._kin, name)(arm)), np.nan)
        return getattr(self._kin, name)


@pytest.mark.parametrize("name", ["pinv", "hqp"])
def test_nonfinite_qdot_is_stopped(name):
    robot = panda()
    ctrl = _make(name, robot)
    q = robot.q_neutral.copy()
    kin = robot.kinematics(q)
    tgt = {"arm": EETarget(kin.ee_pose("arm").copy())}
    out = ctrl.step(ControlInput(0.0, _CorruptKin(kin, "ee_jacobian"), tgt, [_human(0.0)], q=q))
    assert out.stopped and np.all(out.qdot == 0), out.reason
    assert out.reason.startswith(("non-finite", "solver")), out.reason
    out = ctrl.step(ControlInput(0.004, kin, tgt, [_human(0.0)], q=q))
    assert not out.stopped and ctrl.failsafe.protective_stops == 1


def test_nonfinite_q_is_stopped_even_if_no_task_reads_q():
    """A NaN in ControlInput.q with finite kinematics: hqp stops ("non-finite kinematics")
    even when no task row depends on q (no posture) -- the NaN would otherwise only reach
    the position box, where a compiled min/max would silently drop that joint's limit."""
    from kssf_qp.controllers.factory import build_controller

    robot = panda()
    levels = [[{"type": "ee_pose"}], [{"type": "repulsion_joint"},
                                      {"type": "damping", "weight": 0.01}]]
    ctrl = build_controller("hqp", robot, {"levels": levels, "failsafe": {"max_tick_s": 1e6},
                                             "constraints": {"distance": {"enabled": False}}},
                            "test")
    q = robot.q_neutral.copy()
    ctrl.reset(q)
    kin = robot.kinematics(q)
    tgt = {"arm": EETarget(kin.ee_pose("arm").copy())}
    assert not ctrl.step(ControlInput(0.0, kin, tgt, [], q=q)).stopped
    bad = q.copy()
    bad[0] = np.nan
    out = ctrl.step(ControlInput(DT, kin, tgt, [], q=bad))
    assert out.stopped and out.reason == "non-finite kinematics" and np.all(out.qdot == 0)
    assert not ctrl.step(ControlInput(2 * DT, kin, tgt, [], q=q)).stopped


@pytest.mark.parametrize("name", ["pinv", "hqp"])
def test_one_corrupted_pose_on_the_first_tick_does_not_latch(name):
    """A non-finite EE pose on the first tick after reset (the trajectory generator seeds
    from the actual pose there) stops that tick only; the generator does not keep the
    non-finite state, and the arm then reaches its target."""
    robot = panda()
    ctrl = _make(name, robot)
    q = robot.q_neutral.copy()
    ctrl.reset(q)
    target = robot.kinematics(q).ee_pose("arm").copy()
    target[:3, 3] += [0.03, -0.03, 0.03]
    stopped = []
    for k in range(400):
        kin = robot.kinematics(q)
        out = ctrl.step(ControlInput(k * DT, _CorruptKin(kin, "ee_pose") if k == 0 else kin,
                                     {"arm": EETarget(target)}, [], q=q))
        if out.stopped:
            stopped.append(k)
        assert np.all(np.isfinite(out.qdot)), k
        q = q + DT * out.qdot
    assert stopped == [0], stopped[:5]
    err = np.linalg.norm(robot.kinematics(q).ee_pose("arm")[:3, 3] - target[:3, 3])
    assert err < 1e-3, err
