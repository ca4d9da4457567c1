"""Bad sweep files: each gives a ConfigError naming the file and the key path."""

import pytest
import yaml

from kssf_qp.errors import ConfigError
from kssf_qp.sweep.spec import load_sweep

from .helpers import ROOT, write_sweep

CASES = [
    # (description, changes, expected key path, expected message fragment)
    ("unknown top-level key", {"seeds": 1}, "seeds", "unknown key"),
    ("missing seed", {"seed": None}, "seed", "required"),
    ("n below 1", {"n": 0}, "n", ">= 1"),
    ("unknown controller", {"controllers": ["none", "mpc"]}, "controllers[1]",
     "unknown controller 'mpc'"),
    ("controller twice", {"controllers": ["hqp", "hqp"]}, "controllers", "twice"),
    ("unknown family", {"family": {"type": "juggle"}}, "family.type", "approach"),
    ("unknown family key", {"family": {"type": "approach", "speed": 1}}, "family.speed",
     "unknown key"),
    ("bad family range", {"family": {"type": "approach", "speed_mps": [2.0, 1.0]}},
     "family.speed_mps", "low <= high"),
    ("bad box size", {"family": {"type": "approach", "sizes": {"fist": [0.1, 0.1]}}},
     "family.sizes.fist", "3 numbers"),
    ("bad reach side", {"family": {"type": "reach", "side": "both"}}, "family.side",
     "right"),
    ("no task, no family", {"family": None, "task": None}, "task",
     "required unless a family"),
    ("family without task or robot", {"task": None}, "robot", "required with a family"),
    ("task file missing", {"task": "nope.yaml"}, "task", "not found"),
    ("task and robot", {"robot": "panda"}, "robot", "either task"),
    ("bad key path in params", {"params": {"sources[0]..v_max": {"uniform": [0, 1]}}},
     "params.sources[0]..v_max", "not a key path"),
    ("two distributions", {"params": {"a": {"uniform": [0, 1], "choice": [1]}}}, "params.a",
     "exactly one"),
    ("uniform low >= high", {"params": {"a": {"uniform": [1, 1]}}}, "params.a.uniform",
     "low < high"),
    ("normal without std", {"params": {"a": {"normal": {"mean": 1}}}}, "params.a.normal.std",
     "required"),
    ("normal mean outside bounds", {"params": {"a": {"normal": {"mean": 5, "std": 1,
                                                                  "max": 2}}}},
     "params.a.normal.mean", "[min, max]"),
    ("empty choice", {"params": {"a": {"choice": []}}}, "params.a.choice", "non-empty"),
    ("grid axis not a list", {"grid": {"controllers.hqp.relaxation.delta": 6.0}},
     "grid.controllers.hqp.relaxation.delta", "non-empty list"),
    ("grid and params on one key", {"grid": {"controllers.hqp.evasion.k_v": [0.1]}},
     "grid.controllers.hqp.evasion.k_v", "also randomized"),
    ("speed bands not increasing", {"speed_bands": [1.0, 0.5]}, "speed_bands", "increase"),
    ("bad duration", {"duration_s": -1}, "duration_s", "> 0"),
]


@pytest.mark.parametrize("desc,changes,where,what", CASES, ids=[c[0] for c in CASES])
def test_bad_sweep_file_names_file_and_key_path(tmp_path, desc, changes, where, what):
    path = write_sweep(tmp_path, **changes)
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {where}"), f"{desc}: {msg!r} lacks {where!r}"
    assert what in msg, f"{desc}: {msg!r} lacks {what!r}"


def test_bad_base_task_is_reported_with_its_own_path(tmp_path):
    task = tmp_path / "t.yaml"
    raw = yaml.safe_load((ROOT / "tasks" / "panda_moving_obstacle.yaml").read_text())
    raw["controllers"]["hqp_x"] = {"evasion": {"k_v": 0.1}}       # a variant without type
    task.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as info:
        load_sweep(write_sweep(tmp_path, task=str(task)))
    assert f"task: {task}: controllers.hqp_x: a controller variant needs a type" in str(
        info.value)


def test_not_yaml_and_missing_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("seed: [1,\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_sweep(p)
    with pytest.raises(ConfigError, match="sweep file not found"):
        load_sweep(tmp_path / "none.yaml")


def test_n_override_and_grid_cells(tmp_path):
    path = write_sweep(tmp_path, params=None,
                       grid={"controllers.hqp.evasion.k_v": [0.05, 0.1],
                             "controllers.hqp.relaxation.delta": [6.0, 12.0, 18.0]})
    spec = load_sweep(path, n=7)
    assert spec.n == 7 and len(spec.cells) == 6 and spec.total == 42
    assert spec.cells[1] == {"controllers.hqp.evasion.k_v": 0.05,
                             "controllers.hqp.relaxation.delta": 12.0}
    assert spec.identity == load_sweep(path, n=3).identity     # n is not part of it
    with pytest.raises(ConfigError, match=r"^--n: must be >= 1, got 0"):
        load_sweep(path, n=0)


def test_controllers_override_replaces_the_files_and_is_validated(tmp_path):
    path = write_sweep(tmp_path)
    spec = load_sweep(path, controllers=["none"])
    assert spec.controllers == ("none",)
    assert spec.identity != load_sweep(path).identity  # another output directory's rows
    # the names came from the command line: an unknown one is the option's error
    with pytest.raises(ConfigError) as info:
        load_sweep(path, controllers=["none", "nope"])
    assert str(info.value).startswith("--controllers: unknown controller 'nope'; known: ")
    assert str(path) not in str(info.value)



@pytest.mark.parametrize("key", ["family.speed_mps", "grid.controllers.hqp.evasion.k_v",
                                 "params.x", "seed", "n"])
def test_set_on_a_sweep_reaches_the_base_task_only(tmp_path, key):
    """--set on a sweep sets keys of its base task; the sweep's own keys are the file's."""
    path = write_sweep(tmp_path)
    with pytest.raises(ConfigError) as info:
        load_sweep(path, sets=[(key, [0.5, 0.6])])
    msg = str(info.value)
    assert msg.startswith(f"--set {key}: --set on a sweep sets keys of its base task "), msg
    assert "family, grid and params keys" in msg and f"edited in the sweep file {path}" in msg
    assert "\n" not in msg
    assert load_sweep(path, sets=[("tick_budget_s", 0.5)]).sets == (("tick_budget_s", 0.5),)


# ------------------------------------------------ values checked before anything runs
def _check(path):
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import check_values

    spec = load_sweep(path)           # the file itself is valid: the values are checked next
    with pytest.raises(ConfigError) as info:
        check_values(spec, worker.robot_for, worker.frozen_for)
    return str(info.value)


@pytest.mark.parametrize("changes,where,what", [
    ({"grid": {"controllers.hqp.constraints.distance.xi": [0.5, -1.0]}},
     "grid.controllers.hqp.constraints.distance.xi[1]", "must be > 0, got -1"),
    ({"grid": {"controllers.hqp.evasion": [{"k_v": 0.1}, {"k_v": 0.1, "bogus": 1}]}},
     "grid.controllers.hqp.evasion[1].bogus", "unknown key"),
    ({"grid": {"initial_q.panda_joint4": [-1.0, 1.0]}},
     "grid.initial_q.panda_joint4[1]", "within the joint limits"),
    ({"params": {"controllers.hqp.evasion.k_v": {"uniform": [-0.1, 0.3]}}},
     "params.controllers.hqp.evasion.k_v", "must be > 0, got -0.1"),
    ({"params": {"controllers.hqp.evasion.k_v": {"uniform": [0.1, 0.3]},
                 "controllers.hqp.relaxation.eps": {"choice": [0.5, 1.5]}}},
     "params.controllers.hqp.relaxation.eps", "(0, 1)"),
    ({"family": {"type": "approach", "links": ["panda_link2", "panda_link9"]}},
     "family.links[1]", "unknown link 'panda_link9'; allowed (the robot's moving links): "
                        "panda_link1, "),
])
def test_bad_values_name_the_sweep_file_and_key_before_anything_runs(tmp_path, changes,
                                                                      where, what):
    path = write_sweep(tmp_path, **changes)
    msg = _check(path)
    assert msg.startswith(f"{path}: {where}: "), msg
    assert what in msg and "\n" not in msg, msg


def test_a_bad_value_in_a_scenario_names_the_sweep_file_not_the_task(tmp_path):
    """A scenario built without the check (the library's run_sweep): its row's error names
    the sweep file and the grid key, not the base task's resolved path."""
    from kssf_qp.sweep import worker

    path = write_sweep(tmp_path, params=None, n=1, controllers=["hqp"],
                       grid={"controllers.hqp.relaxation.delta": [6.0, -1.0]})
    spec = load_sweep(path)
    assert worker.run_scenario(spec, 1)[0]["error"] == (
        f"scenario 1: {path}: grid.controllers.hqp.relaxation.delta[1]: must be > 0, "
        "got -1.0")


def test_good_values_pass_the_check(tmp_path):
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import check_values

    path = write_sweep(tmp_path, grid={"controllers.hqp.relaxation.delta": [6.0, 12.0]})
    check_values(load_sweep(path), worker.robot_for, worker.frozen_for)


def test_the_cli_refuses_a_bad_grid_value_with_exit_2_and_runs_nothing(tmp_path, capsys):
    from kssf_qp.cli.main import main

    path = write_sweep(tmp_path, grid={"controllers.hqp.constraints.distance.xi": [0.5, -1]})
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "0", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"kssf-qp: error: {path}: grid.controllers.hqp.constraints.distance.xi[1]: "
        "must be > 0, got -1\n")
    assert not out.exists()


def test_seed_option_replaces_the_files_seed():
    """``--seed`` (``load_sweep(seed=)``) draws other scenarios of the same family; a
    negative seed is refused in one line."""
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.scenario import make_scenario

    path = ROOT / "sweeps/panda_approach.yaml"
    a, b = load_sweep(path, n=2), load_sweep(path, n=2, seed=11)
    assert (a.seed, b.seed) == (1, 11) and a.identity != b.identity
    pa = make_scenario(a, 0, worker.frozen_for).params
    pb = make_scenario(b, 0, worker.frozen_for).params
    assert pa["family.speed_mps"] != pb["family.speed_mps"]
    with pytest.raises(ConfigError, match=r"--seed: must be .*>= 0, got -1"):
        load_sweep(path, seed=-1)
