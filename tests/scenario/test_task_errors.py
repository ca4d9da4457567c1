"""Malformed task files: each gives a ConfigError naming the file and the key path."""

from pathlib import Path

import pytest
import yaml

from kssf_qp.errors import ConfigError, KssfError
from kssf_qp.scenario.build import build_simulation
from kssf_qp.scenario.task import load_task

GOOD = {
    "robot": "panda",
    "duration_s": 1.0,
    "targets": {"arm": "hold"},
    "sources": [{"type": "box", "name": "b", "size": [0.1, 0.1, 0.1],
                 "motion": {"type": "static", "pose": {"position": [0.5, 0.3, 0.4]}}}],
}


def _write(tmp_path: Path, cfg) -> Path:
    p = tmp_path / "task.yaml"
    p.write_text(cfg if isinstance(cfg, str) else yaml.safe_dump(cfg))
    return p


def _with(**changes):
    cfg = yaml.safe_load(yaml.safe_dump(GOOD))
    for key, value in changes.items():
        node, *rest = key.split("__")
        if rest:
            cfg[node][rest[0]] = value
        elif value is None:
            cfg.pop(node)
        else:
            cfg[node] = value
    return cfg


CASES = [
    # (description, config, expected path fragment, expected message fragment)
    ("unknown top-level key", _with(duraton_s=2.0), "duraton_s", "unknown key"),
    ("missing duration", _with(duration_s=None), "duration_s", "required"),
    ("negative duration", _with(duration_s=-1), "duration_s", "must be > 0"),
    ("period above duration", _with(period_s=0.5, duration_s=0.2), "period_s", "<= duration_s"),
    ("unknown robot", _with(robot="kuka"), "robot", "shipped robots: "),
    ("gamma <= 0", _with(field={"gamma": 0}), "field.gamma", "must be > 0"),
    ("bad weighting", _with(field={"weighting": "volume"}), "field.weighting", "triangle"),
    ("controller variant without type", _with(controllers={"mpc": {}}), "controllers.mpc",
     "needs a type"),
    ("controller variant of unknown type", _with(controllers={"mpc": {"type": "mpc"}}),
     "controllers.mpc.type", "one of"),
    ("block named like a type with another type",
     _with(controllers={"pinv": {"type": "hqp"}}), "controllers.pinv.type", "variant"),
    ("bad controller variant name", _with(controllers={"a b": {"type": "hqp"}}),
     "controllers.a b", "start with a letter"),
    ("variant's bad arm keeps its key path",
     _with(controllers={"hqp_field_only": {"type": "hqp", "levels": [
         [{"type": "ee_pose", "arms": ["left"]}]]}}),
     "controllers.hqp_field_only.levels[0][0].arms", "left"),
    ("variant's bad gain", _with(controllers={"pinv_slow": {"type": "pinv",
                                                            "ee_gain": [-1.0]}}),
     "controllers.pinv_slow.ee_gain", "> 0"),
    ("default controller not defined", _with(default_controller="hqp_x"),
     "default_controller", "hqp"),
    ("unknown arm", _with(targets={"left": "hold"}), "targets.left", "unknown arm"),
    ("waypoint times not increasing",
     _with(targets={"arm": {"waypoints": [{"t": 2.0}, {"t": 1.0}]}}),
     "targets.arm.waypoints[1].t", "must increase"),
    ("waypoint vector length", _with(targets={"arm": {"waypoints": [{"t": 1.0,
                                                                     "offset": [0, 1]}]}}),
     "targets.arm.waypoints[0].offset", "list of 3 numbers"),
    ("unknown joint in initial_q", _with(initial_q={"elbow": 0.1}), "initial_q.elbow",
     "unknown joint"),
    ("initial_q outside limits", _with(initial_q={"panda_joint4": 1.0}),
     "initial_q.panda_joint4", "within the joint limits"),
    ("box size negative", _with(sources=[{"type": "box", "name": "b", "size": [0.1, -1, 0.1]}]),
     "sources[0].size", ""),
    ("unknown source type", _with(sources=[{"type": "sphere", "name": "s"}]),
     "sources[0].type", "box"),
    ("controller gain negative", _with(controllers={"pinv": {"ee_gain": [-1.0]}}),
     "controllers.pinv.ee_gain", "> 0"),
    ("relaxation eps out of range",
     _with(controllers={"hqp": {"relaxation": {"eps": 1.5}}}),
     "controllers.hqp.relaxation.eps", "(0, 1)"),
    ("unknown QP backend", _with(controllers={"hqp": {"backend": "nope"}}),
     "controllers.hqp.backend", "available"),
]


@pytest.mark.parametrize("desc,cfg,where,what", CASES, ids=[c[0] for c in CASES])
def test_malformed_task_is_rejected_with_its_key_path(tmp_path, desc, cfg, where, what):
    path = _write(tmp_path, cfg)
    controller = next(iter(cfg.get("controllers", {"hqp": 0})))
    with pytest.raises(ConfigError) as info:
        build_simulation(load_task(path), controller, ground_truth=False)
    msg = str(info.value)
    assert str(path) in msg, msg
    assert where in msg, f"{desc}: {msg!r} lacks {where!r}"
    assert what in msg, f"{desc}: {msg!r} lacks {what!r}"


def test_not_yaml_and_not_a_mapping(tmp_path):
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_task(_write(tmp_path, "robot: [panda\n"))
    with pytest.raises(ConfigError, match="must be a mapping"):
        load_task(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ConfigError, match="not found"):
        load_task(tmp_path / "missing.yaml")


def test_good_task_builds(tmp_path):
    sim = build_simulation(load_task(_write(tmp_path, GOOD)), "none", ground_truth=False)
    assert sim.robot.n == 7 and len(sim.sources) == 1


def test_every_error_is_a_kssf_error():
    assert issubclass(ConfigError, KssfError)


@pytest.mark.parametrize("value", ["my_robot.yaml", "my_robot.yml", "bots/arm"])
def test_a_missing_robot_file_is_named_by_its_resolved_path(tmp_path, value):
    path = _write(tmp_path, _with(robot=value))
    with pytest.raises(ConfigError) as info:
        load_task(path)
    assert str(info.value) == f"{path}: robot: no such robot file {(tmp_path / value).resolve()}"
