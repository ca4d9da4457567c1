"""``kssf_qp.TaskController``: one's own loop gives the simulator's commands, and protective
stops are counted and logged."""

import logging
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import kssf_qp
from kssf_qp.controllers.stops import StopReason
from kssf_qp.errors import ConfigError
from kssf_qp.scenario import build_simulation, load_task

TASK = Path(__file__).resolve().parents[2] / "tasks" / "panda_moving_obstacle.yaml"
TICKS = 40


@pytest.fixture(scope="module")
def ctrl():
    return kssf_qp.TaskController.from_task(TASK, "hqp")


def test_a_users_loop_gives_the_simulators_commands(ctrl):
    spec = load_task(TASK)
    sim = build_simulation(spec, "hqp", duration_s=TICKS * spec.period_s, ground_truth=False)
    ref = sim.run().arrays
    ctrl.reset()
    q, dt = ctrl.q0.copy(), ctrl.period_s
    for k in range(TICKS):
        qdot = ctrl.step(q, k * dt)
        np.testing.assert_allclose(qdot, ref["qdot"][k], rtol=0, atol=1e-12)
        q = q + qdot * dt
    assert ctrl.last.m == {"arm": pytest.approx(ref["m"][-1, 0])}
    assert ctrl.protective_stops == 0 and not ctrl.stop_reasons
    assert ctrl.robot.n == 7 and set(ctrl.targets) == {"arm"}
    np.testing.assert_allclose(ctrl.target("arm", 0.0).pose[:3, 3], ref["ee_pos_des"][0, 0])


def test_the_targets_start_where_the_robot_is_and_can_be_replaced(ctrl):
    q = ctrl.q0.copy()
    q[0] += 0.1
    ctrl.reset(q)
    T = np.asarray(ctrl.robot.kinematics(q, np.zeros(7)).ee_pose("arm"))
    np.testing.assert_allclose(ctrl.target("arm", 5.0).pose, T)  # hold: the pose at reset
    goal = T.copy()
    goal[2, 3] += 0.05
    for k in range(200):                  # 0.8 s; recovery's limits: 0.25 m/s, 1 m/s^2
        q = q + ctrl.step(q, k * ctrl.period_s, targets={"arm": goal}) * ctrl.period_s
    z = ctrl.robot.kinematics(q, np.zeros(7)).ee_pose("arm")[2, 3]
    assert abs(z - goal[2, 3]) < 5e-3     # the hand went up to the given target
    with pytest.raises(ConfigError, match="q: must have 7 entries"):
        ctrl.step(np.zeros(6), 0.0)


def test_protective_stops_are_counted_and_logged_once_per_episode(ctrl, caplog):
    ctrl.reset()
    q, dt = ctrl.q0.copy(), ctrl.period_s
    box = ctrl.sources[0]
    caplog.set_level(logging.INFO, logger="kssf_qp.failsafe")
    for k in range(12):
        t = k * dt
        state = box.state(t)
        if 3 <= k < 8:                         # the tracker loses the box for 5 ticks
            state = replace(state, valid=False)
        qdot = ctrl.step(q, t, sources=[state])
        assert (not np.any(qdot)) == (3 <= k < 8)
    _assert_one_episode(ctrl, caplog, StopReason.INVALID_SOURCE, 5,
                        "protective stop at t = 0.012 s: invalid source box (qdot = 0; 1 "
                        "since reset)", "moving again at t = 0.032 s after 5 stopped ticks")


def _assert_one_episode(ctrl, caplog, kind, ticks, warning, info):
    """``ticks`` stops of ``kind`` in one run, logged as one warning and one info line."""
    assert ctrl.protective_stops == ticks and ctrl.stop_reasons == {kind: ticks}
    assert ctrl.last.stopped is False
    records = [(r.levelname, r.getMessage()) for r in caplog.records
               if r.name == "kssf_qp.failsafe"]
    assert records == [("WARNING", warning), ("INFO", info)]


def test_a_tick_budget_too_small_for_the_machine_stops_and_says_why(caplog):
    c = kssf_qp.TaskController.from_task(TASK, "pinv", tick_budget_s=1e-9)
    c.reset()
    caplog.set_level(logging.WARNING, logger="kssf_qp.failsafe")
    for k in range(5):
        c.step(c.q0, k * c.period_s)
    # the first tick is exempt
    assert c.protective_stops == 4 and c.stop_reasons == {StopReason.TICK_OVERRUN: 4}
    warnings = [r.getMessage() for r in caplog.records if r.name == "kssf_qp.failsafe"]
    assert len(warnings) == 1 and warnings[0].startswith("protective stop at t = 0.004 s: "
                                                         "tick overrun")
    with pytest.raises(ConfigError, match="tick_budget_s: must be > 0"):
        kssf_qp.TaskController.from_task(TASK, "pinv", tick_budget_s=0)


def test_tracked_states_from_pose_and_twist_give_the_tasks_commands(ctrl):
    """``source_state(name, T_wl, v_o, omega)`` with the pose and twist the task's own source
    has gives the same commands as the task's own states; bad input is one typed error."""
    from kssf_qp.errors import KssfError

    box = ctrl.sources[0]
    runs = []
    for tracked in (False, True):
        ctrl.reset()
        q, dt, out = ctrl.q0.copy(), ctrl.period_s, []
        for k in range(0, 400, 10):  # the box comes in from t = 1 s
            s = box.state(k * dt)
            src = [ctrl.source_state("box", s.T_wl, s.v_o, s.omega)] if tracked else [s]
            qdot = ctrl.step(q, k * dt, sources=src)
            out.append(qdot)
            q = q + qdot * dt
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[0]).max() > 1e-3  # the arm moved: the states mattered
    lost = ctrl.source_state("box", np.eye(4), valid=False)
    assert not lost.valid and lost.kind == box.kind
    with pytest.raises(KssfError, match=r"unknown source 'hand'; the task's: 'box'"):
        ctrl.source_state("hand", np.eye(4))
    with pytest.raises(KssfError, match=r"v_o must have shape \(3,\), got \(2,\)"):
        ctrl.source_state("box", np.eye(4), v_o=(1.0, 2.0))
    with pytest.raises(KssfError, match=r"^sources\[0\]: must be a SourceState .* got dict"):
        ctrl.step(ctrl.q0, 0.0, sources=[{"T_wl": np.eye(4)}])


def test_a_non_finite_q_or_qdot_is_a_protective_stop_not_an_error(ctrl, caplog):
    """NaN in q or in the measured qdot: qdot = 0, counted and logged (the fail-safe's
    stop), and the loop goes on; the next finite tick moves again."""
    caplog.set_level(logging.INFO, logger="kssf_qp.failsafe")
    ctrl.reset()
    q, dt = ctrl.q0.copy(), ctrl.period_s
    bad_q = q.copy()
    bad_q[3] = np.nan
    bad_v = np.zeros(7)
    bad_v[0] = np.inf
    ticks = [(q, None), (bad_q, None), (bad_q, None), (q, bad_v), (q, None)]
    out = [ctrl.step(qk, k * dt, qdot=vk) for k, (qk, vk) in enumerate(ticks)]
    assert [not np.any(x) for x in out[1:4]] == [True, True, True]
    _assert_one_episode(ctrl, caplog, StopReason.NONFINITE_KINEMATICS, 3,
                        "protective stop at t = 0.004 s: non-finite kinematics in q (qdot = 0; "
                        "1 since reset)", "moving again at t = 0.016 s after 3 stopped ticks")
    assert ctrl.controller.failsafe.log[-1] == (0.012, "non-finite kinematics in the "
                                                       "measured qdot")


def test_a_non_finite_first_tick_stops_and_the_targets_start_at_the_first_finite_q(caplog):
    c = kssf_qp.TaskController.from_task(TASK, "none")
    caplog.set_level(logging.WARNING, logger="kssf_qp.failsafe")
    q = c.q0.copy()
    q[0] += 0.1
    assert not np.any(c.step(np.full(7, np.nan), 0.0))   # no reset yet: a stop, no error
    c.step(q, c.period_s)
    assert c.protective_stops == 1                         # kept by the first finite tick
    T = np.asarray(c.robot.kinematics(q, np.zeros(7)).ee_pose("arm"))
    np.testing.assert_allclose(c.target("arm", 1.0).pose, T)
    assert any("non-finite kinematics in q" in r.getMessage() for r in caplog.records)


def test_a_target_for_an_arm_the_robot_does_not_have_is_an_error(ctrl):
    from kssf_qp.errors import KssfError

    ctrl.reset()
    with pytest.raises(KssfError, match=r"^step: targets: unknown arm 'left'; the robot's "
                                        r"arms: arm$"):
        ctrl.step(ctrl.q0, 0.0, targets={"left": np.eye(4)})
