"""Config validation: errors name the key path and say what is allowed."""

import pytest

from kssf_qp.controllers.backends import available_backends, make_level_solver
from kssf_qp.controllers.backends.base import SolverSettings
from kssf_qp.controllers.config import HqpConfig, NoneConfig, PinvConfig
from kssf_qp.controllers.factory import build_controller
from kssf_qp.errors import ConfigError, SolverError

from .fakes import baxter


@pytest.mark.parametrize("params,path,needle", [
    ({"ee_gain": -1}, "c.ee_gain[0]", "> 0"),
    ({"ee_gain": [1, 2, 3]}, "c.ee_gain", "6 numbers"),
    ({"relaxation": {"eps": 1.5}}, "c.relaxation.eps", "(0, 1)"),
    ({"relaxation": {"delta": 0}}, "c.relaxation.delta", "> 0"),
    ({"evasion": {"k_v": 0}}, "c.evasion.k_v", "> 0"),
    ({"evasion": {"sf_sources": "robots"}}, "c.evasion.sf_sources", "all, human"),
    ({"backend": "cplex"}, "c.backend", "proxsuite"),
    ({"levels": []}, "c.levels", "non-empty"),
    ({"levels": [[{"type": "repulsion_joint"}], [{"type": "ee_pose"}]]}, "c.levels", "above"),
    ({"levels": [[{"type": "ee_pose"}, {"type": "repulsion_cartesian"}]]}, "c.levels", "above"),
    ({"levels": [[{"type": "flying"}]]}, "c.levels[0][0].type", "ee_pose"),
    ({"levels": [[{"type": "posture", "weight": -2}]]}, "c.levels[0][0].weight", "> 0"),
    ({"position_gain": 2.0}, "c.position_gain", "(0, 1]"),
    ({"max_iter": 0}, "c.max_iter", ">= 1"),
    ({"recovery": {"max_linear_velocity": 0}}, "c.recovery.max_linear_velocity", "> 0"),
    ({"failsafe": {"tracking_timeout_s": -1}}, "c.failsafe.tracking_timeout_s", "> 0"),
    ({"bogus": 1}, "c.bogus", "unknown key; allowed: "),
])
def test_hqp_config_errors(params, path, needle):
    with pytest.raises(ConfigError) as ei:
        HqpConfig.from_config(params, "c")
    assert ei.value.path == path and needle in ei.value.message, str(ei.value)


@pytest.mark.parametrize("cls", [HqpConfig, PinvConfig, NoneConfig])
def test_unknown_key_does_not_offer_period_s(cls):
    """A task's controller block may not set period_s (the task's period_s is used), so
    the unknown-key message neither lists nor suggests it; the key itself is still taken
    (the task's builder passes its period_s that way)."""
    with pytest.raises(ConfigError) as ei:
        cls.from_config({"period": 0.01}, "c")
    assert ei.value.message.startswith("unknown key; allowed: type, ee_gain, ")
    assert "period_s" not in ei.value.message
    assert cls.from_config({"period_s": 0.01}, "c").period_s == 0.01


def test_valid_configs_round_trip():
    c = HqpConfig.from_config({"ee_gain": [5, 2], "levels": [[{"type": "ee_pose"}],
                                                            ["repulsion_cartesian", "damping"]]})
    assert c.ee_gain == (5, 5, 5, 2, 2, 2)
    assert [t.type for t in c.levels[1]] == ["repulsion_cartesian", "damping"]
    assert PinvConfig.from_config({"damping": 0.01}).damping == 0.01
    assert NoneConfig.from_config(None).damping == 0.0
    with pytest.raises(ConfigError):
        PinvConfig.from_config({"levels": []}, "p")


def test_factory_names_and_unknown_arm():
    robot = baxter()
    assert build_controller("none", robot).name == "none"
    with pytest.raises(ConfigError) as ei:
        build_controller("hqp", robot, {"levels": [[{"type": "ee_pose", "arms": ["middle"]}]]},
                         "controllers.hqp")
    assert ei.value.path == "controllers.hqp.levels[0][0].arms" and "left" in ei.value.message
    with pytest.raises(ConfigError) as ei:
        build_controller("fancy", robot)
    assert "none, pinv, hqp" in str(ei.value)


def test_backend_registry():
    names = available_backends()
    assert names[0] == "proxsuite" and "qpsolvers-osqp" in names
    with pytest.raises(SolverError) as ei:
        make_level_solver("gurobi", 3, 0, True, SolverSettings())
    assert "proxsuite" in str(ei.value)
