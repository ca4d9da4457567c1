"""The task registry ``tasks.TASK_TYPES``: the config schema and hqp's builder read it, a
task type registered from outside the package runs through the cascade on the compiled
and the numpy path, and an unknown type is the one-line ConfigError at its key path."""

from __future__ import annotations

import numpy as np
import pytest

from kssf_qp.controllers.backends import SolverSettings
from kssf_qp.controllers.base import ControlInput, EETarget
from kssf_qp.controllers.cascade import Cascade
from kssf_qp.controllers.config import HqpConfig, TaskSpec
from kssf_qp.controllers.hqp import HqpController
from kssf_qp.controllers.tasks import TASK_TYPES, Task, TaskRows, Tick, make_tick
from kssf_qp.errors import ConfigError

from .fakes import FakeBank, no_constraints, panda


class EEHeightTask(Task):
    """A toy task type: the end effector's height ``z`` of arm ``arm`` moves toward
    ``Z_GOAL`` [m], ``J_z qdot -> gain (Z_GOAL - z)`` (1 row, rows from Python only)."""

    Z_GOAL = 0.5
    summary = "the end effector rises toward z = 0.5 m"
    config_keys = ("gain", "arms")
    defaults = {"gain": 0.3}  # noqa: RUF012 - a test double
    n_rows = 1

    def __init__(self, arm: str, gain: float, weight: float):
        self.arm, self.gain, self.weight = arm, gain, weight
        self.name = f"ee_height[{arm}]"
        self._w = np.full(1, weight)

    @classmethod
    def from_spec(cls, spec, build, path):
        return [cls(a, spec.gain, spec.weight) for a in (spec.arms or build.arms)]

    def rows(self, tick: Tick) -> TaskRows:
        i = tick.arm_index(self.arm)
        z = tick.ee_T[i][2, 3]
        J = tick.ee_J[i][2:3]
        return TaskRows(J, np.array([self.gain * (self.Z_GOAL - z)]), self._w)


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setitem(TASK_TYPES, "ee_height", EEHeightTask)
    return EEHeightTask


def _expected(kin, gain):
    """Level 1 fixes ``J_z qdot``, level 2 (damping) takes the smallest such qdot:
    the minimum-norm solution ``J_z^T b / |J_z|^2`` (the box is far from it)."""
    J = kin.ee_jacobian("arm")[2]
    b = gain * (EEHeightTask.Z_GOAL - kin.ee_pose("arm")[2, 3])
    return J * b / (J @ J)


def test_registered_task_runs_on_both_cascade_paths(toy):
    robot = panda()
    d = {"levels": [["ee_height"], [{"type": "damping", "weight": 0.5}]],
         "constraints": {"distance": {"enabled": False}}, "relaxation": {"enabled": False}}
    cfg = HqpConfig.from_config(d)
    assert cfg.levels[0][0] == TaskSpec("ee_height", gain=0.3)  # the class's default gain
    ctl = HqpController(robot, cfg, bank_factory=FakeBank)
    assert [type(t) for t in ctl.cascade.levels[0]] == [EEHeightTask]
    q = robot.q_neutral.copy()
    kin = robot.kinematics(q)
    expect = _expected(kin, 0.3)
    assert abs(kin.ee_pose("arm")[2, 3] - EEHeightTask.Z_GOAL) > 0.05  # a real target
    # the controller (its default path: compiled when numba is on)
    out = ctl.step(ControlInput(0.0, kin, {"arm": EETarget(kin.ee_pose("arm"))}, [], q=q))
    assert not out.stopped, out.reason
    np.testing.assert_allclose(out.qdot, expect, atol=1e-7)
    # both cascade paths on the controller's tasks
    tick = make_tick(kin, ctl.arms, q)
    lb, ub = ctl.bounds(q)
    lb, ub = lb.copy(), ub.copy()
    res = {}
    for use in (True, False):
        cas = Cascade(ctl.cascade.levels, robot.n, "proxsuite", SolverSettings(), 1e-9,
                      use_numba=use, arms=ctl.arms)
        res[use] = cas.solve(tick, lb, ub)
        assert res[use].qdot is not None, res[use].reason
        np.testing.assert_allclose(res[use].qdot, expect, atol=1e-7, err_msg=f"numba {use}")
    np.testing.assert_allclose(res[True].qdot, res[False].qdot, atol=1e-9)


def test_schema_lists_registered_types(toy):
    spec = TaskSpec.from_config({"type": "ee_height", "gain": 2.0}, "t")
    assert spec == TaskSpec("ee_height", gain=2.0)
    assert TaskSpec.from_config("posture", "t").gain == 1.0
    assert TaskSpec.from_config("repulsion_cartesian", "t").gain == 0.05


def test_unknown_type_is_a_config_error_at_its_key_path():
    with pytest.raises(ConfigError) as e:
        HqpConfig.from_config({"levels": [["ee_pose"], ["nope"]]})
    assert str(e.value) == ("controller.levels[1][0].type: must be one of ee_pose, "
                            "repulsion_cartesian, repulsion_joint, posture, damping, got 'nope'")
    # a spec built in code (no schema check) fails in the builder the same way
    cfg = HqpConfig(levels=((TaskSpec("nope"),),), constraints=no_constraints())
    with pytest.raises(ConfigError) as e:
        HqpController(panda(), cfg, bank_factory=FakeBank)
    assert str(e.value).startswith("levels[0][0].type: must be one of ee_pose,")


def test_registry_classes_declare_their_keys():
    """Every registered type reads only level-entry keys and builds tasks of its class."""
    from kssf_qp.controllers.config import TASK_KEYS

    for name, cls in TASK_TYPES.items():
        assert set(cls.config_keys) <= set(TASK_KEYS) - {"type", "weight"}, name
        assert set(cls.defaults) <= set(cls.config_keys), name
        assert cls.summary, name


def test_tick_record_holds_the_kinematics_per_arm():
    """``TickBuffers.build`` stacks what the per-arm accessors give (stand-in kinematics)
    and fills the references and m in the tick's arm order; missing m is 1."""
    from .fakes import baxter

    robot = baxter()
    rng = np.random.default_rng(3)
    q = robot.q_neutral + 0.1 * rng.standard_normal(robot.n)
    kin = robot.kinematics(q)
    arms = [a.name for a in robot.arms]
    ref = {a: np.eye(4) * (i + 1) for i, a in enumerate(arms)}
    tw = {a: np.full(6, float(i)) for i, a in enumerate(arms)}
    tick = make_tick(kin, arms, q, ref, tw, {arms[0]: 0.25})
    for i, a in enumerate(arms):
        assert tick.arm_index(a) == i
        np.testing.assert_array_equal(tick.ee_T[i], kin.ee_pose(a))
        np.testing.assert_array_equal(tick.ee_J[i], kin.ee_jacobian(a))
        np.testing.assert_array_equal(tick.ref_T[i], ref[a])
        np.testing.assert_array_equal(tick.ref_tw[i], tw[a])
    assert tick.m.tolist() == [0.25, 1.0]
    assert tick.cp_J.shape == (len(robot.control_points), 3, robot.n)
    assert not tick.dp0.any() and not tick.qdot0.any()
