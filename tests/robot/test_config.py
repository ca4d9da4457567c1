"""Bad robot YAML: every error names the file and the key path, and says what is allowed."""

from __future__ import annotations

import copy

import pytest
import yaml

from kssf_qp.errors import ConfigError
from kssf_qp.robot import RobotModel
from kssf_qp.robot.config import deep_merge, load_robot_config

from .conftest import BAXTER_YAML, PANDA_YAML


def _write(tmp_path, doc, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p


def _panda_doc():
    return yaml.safe_load(PANDA_YAML.read_text())


def _set(doc, path, value):
    keys = path.split(".")
    d = doc
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    if value is _DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


_DELETE = object()

# (key path to change, new value, key path expected in the error, text expected in the error)
STRUCTURAL = [
    ("colour", "red", "colour", "unknown key; allowed: name, urdf"),
    ("urdf", _DELETE, "urdf", "required key missing"),
    ("controlled_joints", "panda_joint1", "controlled_joints", "must be a list of names"),
    ("controlled_joints", [], "controlled_joints", "at least one joint"),
    ("locked_joints.panda_joint1", 0.0, "locked_joints", "both controlled and locked"),
    ("limits.qdot_max", {"panda_joint1": -1.0}, "limits.qdot_max.panda_joint1", "must be > 0"),
    ("limits.q_min", {"panda_joint1": ".5"}, "limits.q_min.panda_joint1", "must be a number"),
    ("limits.speed", {}, "limits.speed", "unknown key; allowed: q_min, q_max, qdot_max"),
    ("arms.arm.ee_frame", _DELETE, "arms.arm.ee_frame", "required key missing"),
    (
        "arms.arm.joints",
        ["panda_joint1", "panda_finger_joint1"],
        "arms.arm.joints[1]",
        "is not a controlled joint",
    ),
    ("link_sources.gamma", 0.0, "link_sources.gamma", "must be > 0"),
    ("link_sources.gamma", float("nan"), "link_sources.gamma", "must be finite"),
    ("link_sources.weighting", "volume", "link_sources.weighting", "must be one of triangle, area"),
    ("link_sources.geometry", "both", "link_sources.geometry", "must be one of visual, collision"),
    ("control_points.com", "centroid", "control_points.com", "must be one of link, joint"),
    ("control_points.points", [{"offset": [0, 0, 1]}], "control_points.points[0]", "needs 'link'"),
    (
        "control_points.points",
        [{"name": "a", "frame": "panda_link1", "offset": [0, 1]}],
        "control_points.points[0].offset",
        "list of 3 numbers",
    ),
    ("self_collision.acting", {"leg": []}, "self_collision.acting.leg", "unknown arm; known: arm"),
    (
        "self_collision.exclude_pairs",
        [["panda_link1"]],
        "self_collision.exclude_pairs[0]",
        "must be a pair",
    ),
    ("self_collision.touch_margin_m", -0.1, "self_collision.touch_margin_m", "must be >= 0"),
]


@pytest.mark.parametrize("path, value, key, text", STRUCTURAL)
def test_structural_errors_name_the_key(tmp_path, path, value, key, text):
    doc = _panda_doc()
    _set(doc, path, value)
    f = _write(tmp_path, doc)
    with pytest.raises(ConfigError) as ei:
        load_robot_config(f)
    msg = str(ei.value)
    assert msg.startswith(f"{f}: {key}: "), msg
    assert text in msg, msg


# Errors only the URDF can reveal (the model is built, so these load Pinocchio).
SEMANTIC = [
    ("arms.arm.ee_frame", "x", "arms.arm.ee_frame", "unknown frame 'x'; known: universe"),
    ("arms.arm.ee_frame", "panda_link0", "arms.arm.ee_frame", "not a joint of arm arm"),
    (
        "controlled_joints",
        ["panda_joint1", "panda_joint9"],
        "controlled_joints[1]",
        "unknown joint 'panda_joint9'; known: panda_joint1",
    ),
    (
        "locked_joints.panda_finger_joint1",
        0.5,
        "locked_joints.panda_finger_joint1",
        "outside the URDF limits [0, 0.04]",
    ),
    ("q_neutral.panda_joint4", 0.5, "q_neutral.panda_joint4", "outside the limits"),
    (
        "limits.q_max",
        {"panda_joint1": -3.0},
        "limits.q_min.panda_joint1",
        "need finite q_min < q_max",
    ),
    (
        "limits.qdot_max",
        {"panda_finger_joint1": 1.0},
        "limits.qdot_max.panda_finger_joint1",
        "not a controlled joint",
    ),
    (
        "control_points.points",
        [{"link": "panda_link99"}],
        "control_points.points[0].link",
        "unknown link 'panda_link99'",
    ),
    (
        "control_points.points",
        [{"link": "panda_link8"}],
        "control_points.points[0]",
        "has no mass in the URDF",
    ),
    (
        "control_points.points",
        [{"link": "panda_link0"}],
        "control_points.points[0]",
        "does not move with any arm joint",
    ),
    ("link_sources.links", ["panda_link8"], "link_sources.links[0]", "has no visual geometry"),
    (
        "link_sources.merge",
        {"panda_link7": ["panda_link3"]},
        "link_sources.merge.panda_link7[0]",
        "is not rigid with 'panda_link7'",
    ),
    (
        "link_sources.merge",
        {"panda_link0": []},
        "link_sources.merge.panda_link0",
        "not a link source",
    ),
]


@pytest.mark.parametrize("path, value, key, text", SEMANTIC)
def test_model_errors_name_the_key(tmp_path, path, value, key, text):
    doc = _panda_doc()
    if path == "controlled_joints":
        doc["arms"]["arm"]["joints"] = ["panda_joint1"]
        doc["q_neutral"] = {}
    if path == "link_sources.links":
        doc["link_sources"]["merge"] = {}
    _set(doc, path, value)
    f = _write(tmp_path, doc)
    with pytest.raises(ConfigError) as ei:
        RobotModel.from_yaml(f, build_fields=False)
    msg = str(ei.value)
    assert msg.startswith(f"{f}: {key}: "), msg
    assert text in msg, msg


def test_baxter_self_collision_cannot_act_on_its_own_arm(tmp_path):
    doc = yaml.safe_load(BAXTER_YAML.read_text())
    doc["self_collision"]["acting"]["left"] = ["left_wrist"]
    f = _write(tmp_path, doc)
    with pytest.raises(
        ConfigError,
        match=r"self_collision\.acting\.left\[0\]: link source "
        r"'left_wrist' belongs to arm left itself",
    ):
        RobotModel.from_yaml(f, build_fields=False)


def test_unreadable_and_empty_files(tmp_path):
    with pytest.raises(ConfigError, match=r"missing.yaml: robot file not found$"):
        load_robot_config(tmp_path / "missing.yaml")
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(ConfigError, match=r"folder.yaml: robot file not found$"):
        load_robot_config(tmp_path / "folder.yaml")
    (tmp_path / "empty.yaml").write_text("")
    with pytest.raises(ConfigError, match=r"empty.yaml: the robot file is empty \(nothing but "
                                          r"blanks or comments\); it must be a mapping of keys$"):
        load_robot_config(tmp_path / "empty.yaml")
    (tmp_path / "broken.yaml").write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match=r"broken.yaml:2:1: not valid YAML: "):
        load_robot_config(tmp_path / "broken.yaml")


def test_overrides_are_deep_merged_and_validated():
    cfg = load_robot_config(PANDA_YAML, {"link_sources": {"gamma": 4.0}})
    assert cfg.gamma == 4.0 and cfg.weighting == "triangle"  # sibling keys kept
    with pytest.raises(ConfigError, match=r"link_sources\.gamma: must be > 0"):
        load_robot_config(PANDA_YAML, {"link_sources": {"gamma": -1}})
    base = {"a": {"b": 1, "c": 2}, "d": 3}
    merged = deep_merge(base, {"a": {"b": 5}, "e": 6})
    assert merged == {"a": {"b": 5, "c": 2}, "d": 3, "e": 6}
    assert base == copy.deepcopy({"a": {"b": 1, "c": 2}, "d": 3})
