"""Named controller variants, ``--set KEY=VALUE``, ``--seed`` and the provenance of results."""

import hashlib
import json
from pathlib import Path

import pytest
import yaml

from kssf_qp.cli.main import main
from kssf_qp.errors import ConfigError
from kssf_qp.scenario.keypath import get_path, parse_assignment, parse_path, set_path
from kssf_qp.scenario.task import load_task

ROOT = Path(__file__).resolve().parents[2]
PANDA = ROOT / "tasks" / "panda_moving_obstacle.yaml"
EXP4 = ROOT / "tasks" / "exp4_task_relaxation.yaml"


def test_key_paths_round_trip_and_reject_malformed():
    assert parse_path("sources[0].motion.v_max") == ["sources", 0, "motion", "v_max"]
    assert parse_path("controllers.hqp.levels[0][1]") == ["controllers", "hqp", "levels", 0, 1]
    for bad in ("", ".a", "a..b", "[0]", "a.[0]", "a b", "a."):
        with pytest.raises(ConfigError, match="not a key path"):
            parse_path(bad)
    raw = {"sources": [{"motion": {"v_max": 1.0}}]}
    out = set_path(raw, "sources[0].motion.v_max", 2.0)
    assert out["sources"][0]["motion"]["v_max"] == 2.0 and raw["sources"][0]["motion"][
        "v_max"] == 1.0                                       # a copy, the input untouched
    assert get_path(set_path({}, "controllers.hqp.evasion.k_v", 0.1),
                    "controllers.hqp.evasion.k_v") == 0.1    # mappings created on the way
    with pytest.raises(ConfigError, match=r"has 1 entries, no \[3\]"):
        set_path(raw, "sources[3].size", [1, 1, 1])
    with pytest.raises(ConfigError, match="is not a list"):
        set_path(raw, "sources[0].motion[0]", 1)
    assert parse_assignment("a.b=[1, 2]") == ("a.b", [1, 2])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_assignment("a.b")


def test_a_set_value_that_is_not_yaml_is_one_line_naming_the_item():
    with pytest.raises(ConfigError) as info:
        parse_assignment("controllers.hqp.evasion.k_v=[0.1")
    assert str(info.value) == ("--set controllers.hqp.evasion.k_v: value '[0.1' is not valid "
                               "YAML: expected ',' or ']', but got '<stream end>' (while "
                               "parsing a flow sequence)")


def test_set_is_validated_like_the_file():
    spec = load_task(PANDA, sets=[("sources[0].size", [0.3, 0.2, 0.2]),
                                  ("controllers.hqp.evasion.k_v", 0.1)])
    assert spec.sources[0]["size"] == [0.3, 0.2, 0.2]
    assert spec.controllers["hqp"]["evasion"]["k_v"] == 0.1
    with pytest.raises(ConfigError) as info:
        load_task(PANDA, sets=[("duration_s", -1.0)])
    # the error names the --set that caused it (and the file it was applied to)
    assert str(info.value) == ("--set duration_s (on panda_moving_obstacle.yaml): "
                               "must be > 0, got -1")


@pytest.mark.parametrize("key, value, want", [
    ("controllers.hqp.evasion.kv", "0.1",                 # unknown key (checked when built)
     "--set controllers.hqp.evasion.kv (on panda_moving_obstacle.yaml): unknown key; "
     "did you mean 'k_v'?"),
    ("controllers.hqp.evasion.k_v", "-1",                 # bad value (checked when built)
     "--set controllers.hqp.evasion.k_v (on panda_moving_obstacle.yaml): must be > 0"),
    ("sources[0].motion.vmax", "1.5",                     # unknown key below a list entry
     "--set sources[0].motion.vmax (on panda_moving_obstacle.yaml): unknown key"),
    ("sources[3].size", "1",                              # no such entry
     "--set sources[3].size (on panda_moving_obstacle.yaml): sources has 1 entries, no [3]"),
])
def test_a_bad_set_is_reported_as_the_set_not_as_the_file(key, value, want, capsys):
    assert main(["run", str(PANDA), "--duration", "0.02", "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"kssf-qp: error: {want}"), err


def test_an_error_of_the_file_itself_still_names_the_file(tmp_path, capsys):
    raw = yaml.safe_load(PANDA.read_text())
    raw["controllers"]["hqp"]["evasion"]["kv"] = 0.1      # the typo is in the file
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(raw))
    assert main(["run", str(bad), "--duration", "0.02",
                 "--set", "controllers.hqp.evasion.k_v=0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"kssf-qp: error: {bad}: controllers.hqp.evasion.kv: unknown key"), err


def test_variant_runs_and_compare_names_it(tmp_path, capsys):
    raw = yaml.safe_load(PANDA.read_text())
    raw["controllers"]["hqp_slow"] = {"type": "hqp", "evasion": {"k_v": 0.01}}
    raw["default_controller"] = "hqp_slow"
    task = tmp_path / "t.yaml"
    task.write_text(yaml.safe_dump(raw))
    spec = load_task(task)
    assert spec.controller_type("hqp_slow") == "hqp" and spec.default_controller == "hqp_slow"
    assert spec.controller_names == ("none", "pinv", "hqp", "hqp_field_only", "hqp_slow")
    out = tmp_path / "c.json"
    assert main(["compare", str(task), "--controllers", "pinv,hqp_slow", "--duration", "0.1",
                 "--json", str(out), "--set", "sources[0].size=[0.25, 0.2, 0.2]"]) == 0
    data = json.loads(out.read_text())
    assert set(data["controllers"]) == {"pinv", "hqp_slow"}
    prov = data["provenance"]
    assert prov["task_sha256"] == hashlib.sha256(task.read_bytes()).hexdigest()
    assert prov["overrides"] == {"sources[0].size": [0.25, 0.2, 0.2]}
    assert prov["seed"] is None and prov["kssf_qp_version"]
    assert main(["run", str(task), "--controller", "mpc", "--duration", "0.1"]) == 2
    assert "--controller: unknown controller 'mpc'" in capsys.readouterr().err


def test_seed_reseeds_the_trackers_and_is_recorded(tmp_path, capsys):
    spec = load_task(EXP4, seed=7)
    assert spec.sources[0]["tracker"]["seed"] == 7 and spec.seed == 7
    assert dict(spec.sets) == {"sources[0].tracker.seed": 7}
    with pytest.raises(ConfigError, match="no random parts"):
        load_task(PANDA, seed=1)
    out = tmp_path / "m.json"
    assert main(["run", str(EXP4), "--controller", "none", "--duration", "0.05", "--seed", "3",
                 "--json", str(out)]) == 0
    prov = json.loads(out.read_text())["provenance"]
    assert prov["seed"] == 3 and prov["overrides"] == {"sources[0].tracker.seed": 3}
