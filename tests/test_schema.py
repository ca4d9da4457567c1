"""The schema tables against the readers, the generated reference pages and the JSON Schema.

Every block of the task-file and robot-file schemas is probed through the reader that reads
it: the reader's allowed keys (listed by its unknown-key error) are the table's keys, every
documented bound and choice is enforced at the documented key path, every documented
numeric default is accepted, and every example parses. ``docs/TASKS.md`` and
``docs/ROBOTS.md`` must equal what ``kssf-qp schema NAME --markdown`` prints now.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from kssf_qp.cli import schema_catalog as catalog
from kssf_qp.errors import ConfigError
from kssf_qp.schema.keys import REQUIRED, Block, Key, dataclass_block, key

ROOT = Path(__file__).resolve().parents[1]
ALL_BLOCKS = {b.anchor: b for name in catalog.NAMES for b in catalog.schema(name).walk()}


# --------------------------------------------------------------------------- probes


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    """A folder with a mesh file and a keypoint CSV for the mesh and csv readers."""
    import trimesh

    from kssf_qp.world.human.body import HumanBody
    from kssf_qp.world.human.skeleton import KEYPOINT_NAMES

    d = tmp_path_factory.mktemp("schema")
    trimesh.creation.box((0.1, 0.1, 0.1)).export(d / "part.stl")
    kp = HumanBody().neutral_keypoints(np.eye(4))
    header = ",".join(f"{n}_{c}" for n in KEYPOINT_NAMES for c in "xyz")
    row = ",".join(f"{x:.6f}" for x in kp.reshape(-1))
    (d / "walk.csv").write_text("\n".join([header, row, row, row]) + "\n")
    return d


def _probes(d: Path) -> dict[str, tuple[Callable[[Any], Any], dict, str]]:
    """Anchor -> (read(mapping of the block), a valid mapping of the block, the block's key
    path in the errors) for every block that is not a config dataclass."""
    from kssf_qp.robot.config import parse_robot_config
    from kssf_qp.scenario.task import parse_task
    from kssf_qp.world import sources_from_config
    from kssf_qp.world._checks import pose_from_config
    from kssf_qp.world.human.body import HumanBody
    from kssf_qp.world.human.tracker import TrackerSettings
    from kssf_qp.world.motion import motion_from_config

    task_file = d / "t.yaml"
    task0 = {"robot": "panda", "duration_s": 1.0, "targets": {"arm": "hold"}}

    def task(wrap):
        return lambda m: parse_task({**task0, **wrap(m)}, task_file)

    def source(m):
        return sources_from_config([m], "sources", 2.75, base_dir=d)

    def human_motion(wrap):
        return lambda m: source({"type": "human", "motion": wrap(m)})

    robot0 = yaml.safe_load((ROOT / "robots" / "panda.yaml").read_text())

    def robot(wrap):
        return lambda m: parse_robot_config({**robot0, **wrap(m)}, "r.yaml")

    arm0 = robot0["arms"]["arm"]
    f = f"{task_file}: "
    script = {"type": "script", "keypoints": {"hand_right": [{"t": 1.0, "position": [0, 0, 1]}]}}
    return {
        "task": (task(lambda m: m), task0, f.rstrip(": ")),
        "field": (task(lambda m: {"field": m}), {}, f + "field"),
        "controllers": (task(lambda m: {"controllers": m}), {}, f + "controllers"),
        "target": (task(lambda m: {"targets": {"arm": m}}), {"waypoints": [{"t": 1.0}]},
                   f + "targets.arm"),
        "waypoint": (task(lambda m: {"targets": {"arm": {"waypoints": [m]}}}), {"t": 1.0},
                     f + "targets.arm.waypoints[0]"),
        "metrics": (task(lambda m: {"metrics": m}), {}, f + "metrics"),
        "source-box": (source, {"type": "box", "name": "b", "size": [0.1, 0.1, 0.1]},
                       "sources[0]"),
        "source-mesh": (source, {"type": "mesh", "name": "m", "file": "part.stl"},
                        "sources[0]"),
        "source-human": (source, {"type": "human"}, "sources[0]"),
        "pose": (lambda m: pose_from_config(m, "p"), {}, "p"),
        "motion-static": (lambda m: motion_from_config(m, "m"), {"type": "static"}, "m"),
        "motion-constant-twist": (lambda m: motion_from_config(m, "m"),
                                  {"type": "constant_twist"}, "m"),
        "motion-linear-trapezoid": (lambda m: motion_from_config(m, "m"),
                                    {"type": "linear_trapezoid", "v_max": 0.5, "a_max": 1.0,
                                     "direction": [1, 0, 0], "distance": 0.2}, "m"),
        "motion-waypoints": (lambda m: motion_from_config(m, "m"),
                             {"type": "waypoints", "poses": [{}], "times": [1.0]}, "m"),
        "human-body": (lambda m: HumanBody.from_config(m, "b"), {}, "b"),
        "human-motion-static": (human_motion(lambda m: m), {"type": "static"},
                                "sources[0].motion"),
        "human-motion-script": (human_motion(lambda m: m), script, "sources[0].motion"),
        "human-motion-csv": (human_motion(lambda m: m), {"type": "csv", "file": "walk.csv"},
                             "sources[0].motion"),
        "timed-position": (human_motion(lambda m: {"type": "script",
                                                   "keypoints": {"hand_right": [m]}}),
                           {"t": 1.0, "position": [0.0, 0.0, 1.0]},
                           "sources[0].motion.keypoints.hand_right[0]"),
        "timed-offset": (human_motion(lambda m: {"type": "script", "translation": [m]}),
                         {"t": 1.0, "offset": [0.1, 0.0, 0.0]}, "sources[0].motion.translation[0]"),
        "tracker": (lambda m: TrackerSettings.from_config(m, "tr"), {}, "tr"),
        "tracker-fault": (lambda m: TrackerSettings.from_config({"faults": [m]}, "tr"),
                          {"kind": "nan", "t_start": 1.0, "t_end": 2.0}, "tr.faults[0]"),
        "robot": (robot(lambda m: m), robot0, "r.yaml"),
        "limits": (robot(lambda m: {"limits": m}), {}, "r.yaml: limits"),
        "arm": (robot(lambda m: {"arms": {"arm": m}}), arm0, "r.yaml: arms.arm"),
        "control-points": (robot(lambda m: {"control_points": m}), {}, "r.yaml: control_points"),
        "control-point": (robot(lambda m: {"control_points": {"points": [m]}}),
                          {"link": "panda_link1"}, "r.yaml: control_points.points[0]"),
        "link-sources": (robot(lambda m: {"link_sources": m}), {}, "r.yaml: link_sources"),
        "self-collision": (robot(lambda m: {"self_collision": m}), {}, "r.yaml: self_collision"),
    }


def _reader(b: Block, probes) -> tuple[Callable[[Any], Any], dict, str]:
    if b.cls is not None:  # a config dataclass: its own from_config
        base = {k.name: k.example for k in b.keys if k.required}
        return (lambda m: b.cls.from_config(m, "c")), base, "c"
    return probes[b.anchor]


PROBED = [a for a, b in ALL_BLOCKS.items() if not b.variants]


def _error(read, m) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        read(m)
    return info.value


#: keys a config record's from_config reads that its task-file block leaves out
_NOT_IN_TASK_FILES = {"period_s"}  # set by the task's period_s (make_controller rejects it)


@pytest.mark.parametrize("anchor", PROBED)
def test_the_table_has_the_keys_the_reader_allows(anchor, files):
    b = ALL_BLOCKS[anchor]
    read, base, where = _reader(b, _probes(files))
    read(base)  # the minimal mapping is valid
    if anchor == "controllers":  # any other name is a named variant: a mapping with a type
        e = _error(read, {**base, "zz_unknown": {}})
        assert e.path.endswith("controllers.zz_unknown") and "type" in e.message, str(e)
        return
    e = _error(read, {**base, "zz_unknown": 1})
    assert e.path == f"{where}.zz_unknown" or e.path == f"{where}: zz_unknown", str(e)
    assert e.message.startswith("unknown key; allowed: "), str(e)
    allowed = set(e.message.removeprefix("unknown key; allowed: ").split(", "))
    if b.cls is not None:
        allowed -= _NOT_IN_TASK_FILES
    assert allowed == set(b.names), (
        f"{anchor}: the reader allows {sorted(allowed)}, the table documents "
        f"{sorted(b.names)}; add the missing keys to the table (a config record: a field "
        "written with kssf_qp.schema.keys.key) and regenerate the docs")


def _outside(k: Key) -> float | None:
    if k.gt is not None:
        return k.gt
    if k.ge is not None:
        return k.ge - 1.0
    if k.lt is not None:
        return k.lt
    if k.le is not None:
        return k.le + 1.0
    return None


def _value(k: Key, x: Any) -> Any:
    """``x`` as a value of ``k``'s type (a vector of x, a map of one name to x)."""
    t = k.types
    if "integer" in t and float(x).is_integer():
        x = int(x)
    if "map" in t:
        return {"panda_joint1" if k.values else "x": x}
    for v in t:
        if v.startswith("vector") and v[6:].isdigit():
            return [x] * int(v[6:])
    return x


@pytest.mark.parametrize("anchor", PROBED)
def test_documented_bounds_choices_and_defaults_are_the_readers(anchor, files):
    b = ALL_BLOCKS[anchor]
    read, base, where = _reader(b, _probes(files))
    sep = ": " if where.endswith(".yaml") else "."
    for k in b.keys:
        at = f"{where}{sep}{k.name}"
        bad = _outside(k)
        if bad is not None:
            e = _error(read, {**base, k.name: _value(k, bad)})
            assert e.path.startswith(at), (at, str(e))
        if "string" in k.types and k.allowed and k.type != "string|vector":
            for ok in k.allowed:
                read({**base, k.name: ok})
            if "map" not in k.types:
                e = _error(read, {**base, k.name: "zz_bad"})
                assert e.path.startswith(at), (at, str(e))
        plain = isinstance(k.default, (bool, int, float, str)) and not k.default_doc
        if plain and not k.required:
            read({**base, k.name: k.default})  # the documented default is a valid value


def test_config_records_read_their_documented_defaults():
    from kssf_qp.controllers.config import HqpConfig, NoneConfig, PinvConfig, TaskSpec

    for cls in (NoneConfig, PinvConfig, HqpConfig):
        assert cls.from_config({}, "c") == cls()
        assert cls.from_config(None, "c") == cls()
    assert TaskSpec.from_config({"type": "posture"}, "t") == TaskSpec("posture")


def test_every_key_is_documented():
    missing = [f"{a}.{k.name}" for a, b in ALL_BLOCKS.items() for k in b.keys if not k.doc]
    assert not missing, (f"keys without a description: {missing}; write each as "
                         "key(default, 'what it means', unit=..., gt=...) and regenerate")


def _examples(b: Block) -> list[Any]:
    if not b.example:
        return []
    doc = yaml.safe_load(b.example)
    return doc if isinstance(doc, list) else [doc]


@pytest.mark.parametrize("anchor", [a for a, b in ALL_BLOCKS.items() if b.example])
def test_every_example_is_valid(anchor, files):
    from kssf_qp.world import sources_from_config

    b = ALL_BLOCKS[anchor]
    probes = _probes(files)
    for ex in _examples(b):
        if anchor == "target":
            for arm_cfg in ex.values():
                probes["target"][0](arm_cfg)
        elif anchor == "arm":
            probes["arm"][0](ex["arm"])
        elif anchor.startswith("source-"):
            mesh = {"file": "part.stl"} if anchor == "source-mesh" else {}
            sources_from_config([{**ex, **mesh}], "sources", 2.75, base_dir=files)
        elif anchor in ("motion", "human-motion") or b.variants:
            probes[f"{anchor}-{ex['type'].replace('_', '-')}"][0](ex)
        else:
            _reader(b, probes)[0](ex)


def test_the_task_example_builds_and_validates(files):
    from kssf_qp.scenario.task import parse_task

    spec = parse_task(yaml.safe_load(catalog.schema("task").example), files / "t.yaml")
    assert spec.sources and spec.controllers["hqp"]["relaxation"]["delta"] == "auto"


def test_variants_are_the_dispatchers_types(files):
    from kssf_qp.world import sources_from_config
    from kssf_qp.world.motion import MOTION_KEYS

    assert {t for t, _ in ALL_BLOCKS["source"].variants} == {"box", "mesh", "human"}
    assert {t for t, _ in ALL_BLOCKS["motion"].variants} == set(MOTION_KEYS)
    e = _error(lambda m: sources_from_config([m], "s", 2.75), {"type": "zz"})
    assert e.path == "s[0].type" and "box, mesh, human" in e.message
    from kssf_qp.world.human.human_source import HUMAN_MOTION_KEYS

    assert {t for t, _ in ALL_BLOCKS["human-motion"].variants} == set(HUMAN_MOTION_KEYS)


# --------------------------------------------------------------------------- documents


@pytest.mark.parametrize("name", catalog.NAMES)
def test_the_reference_pages_are_fresh(name):
    path = ROOT / catalog.DOC_FILES[name]
    assert path.is_file() and path.read_text() == catalog.markdown(name), (
        f"{catalog.DOC_FILES[name]} is stale: run "
        f"`kssf-qp schema {name} --markdown > {catalog.DOC_FILES[name]}`")


def test_a_new_record_field_is_documented_by_writing_it():
    @dataclasses.dataclass(frozen=True)
    class Inner:
        d_min: float = key(0.05, "smallest distance kept", unit="m", gt=0)

    @dataclasses.dataclass(frozen=True)
    class Toy:
        gain: float = key(2.0, "a gain", unit="1/s", gt=0, le=5)
        mode: str = key("a", "the mode", allowed=("a", "b"))
        plain: int = 3  # written without key(): listed, without a description
        inner: Inner = key(doc="nested", factory=Inner)

    b = dataclass_block(Toy, "toy", "toy")
    assert b.names == ("gain", "mode", "plain", "inner")
    g = b.key("gain")
    assert (g.type, g.default, g.unit, g.range_text()) == ("number", 2.0, "1/s", "(0, 5]")
    assert b.key("plain").type == "integer" and b.key("plain").doc == ""
    assert b.key("inner").block.names == ("d_min",)
    from kssf_qp.schema import json_schema, markdown

    page = markdown.render(b, heading="Toy")
    assert "| `gain` | number | `2` | 1/s | (0, 5] | a gain |" in page
    assert "| `mode` | string | `a` |  | `a`, `b` | the mode |" in page
    s = json_schema.render(b, "toy")["$defs"]
    assert s["toy"]["properties"]["gain"]["exclusiveMinimum"] == 0
    assert s["toy"]["properties"]["gain"]["maximum"] == 5
    assert s["toy"]["properties"]["inner"] == {**s["toy"]["properties"]["inner"],
                                               "$ref": "#/$defs/inner"}
    assert s["inner"]["properties"]["d_min"]["default"] == 0.05
    assert Key("x", "number", "", REQUIRED).required


def test_json_schema_accepts_the_shipped_files_and_rejects_unknown_keys():
    jsonschema = pytest.importorskip("jsonschema")
    for name, folder in (("task", "tasks"), ("robot", "robots")):
        schema = catalog.json_schema(name)
        jsonschema.Draft202012Validator.check_schema(schema)
        v = jsonschema.Draft202012Validator(schema)
        files = sorted((ROOT / folder).glob("*.yaml"))
        assert files
        for f in files:
            doc = yaml.safe_load(f.read_text())
            errors = [e.message for e in v.iter_errors(doc)]
            assert not errors, (f, errors[:3])
        doc = yaml.safe_load(files[0].read_text())
        assert not v.is_valid({**doc, "zz_unknown": 1})
    v = jsonschema.Draft202012Validator(catalog.json_schema("task"))
    doc = yaml.safe_load((ROOT / "tasks" / "panda_moving_obstacle.yaml").read_text())
    doc["controllers"]["hqp"]["relaxation"]["eps"] = 1.5
    assert not v.is_valid(doc)
    doc["controllers"]["hqp"]["relaxation"] = {"delta": "auto"}
    assert v.is_valid(doc)


def test_the_schema_command_prints_both_forms(capsys):
    from kssf_qp.cli.main import main

    assert main(["schema", "robot"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["$defs"]["robot"]["required"] == ["name", "urdf", "controlled_joints", "arms"]
    assert main(["schema", "task", "--markdown"]) == 0
    assert capsys.readouterr().out == catalog.markdown("task")
