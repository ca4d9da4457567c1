"""Malformed or suspicious input beyond the schema: YAML syntax, mesh files, poses/times,
a missing URDF, output paths, and the warnings (open mesh, overlap at t = 0, an arm without
redundancy). Every error is one line naming the file and key (or CLI option)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from kssf_qp.cli.main import main
from kssf_qp.errors import ConfigError, KssfWarning
from kssf_qp.reproduce.exp2 import read_task
from kssf_qp.scenario import build
from kssf_qp.scenario.build import build_simulation
from kssf_qp.scenario.task import load_task

HOLD = {"robot": "panda", "duration_s": 0.1, "targets": {"arm": "hold"}}
FAR = {"type": "static", "pose": {"position": [1.5, 0.0, 0.5]}}


_ROBOTS: dict = {}


@pytest.fixture(autouse=True)
def _robot_once(monkeypatch):
    """Build each robot once for the whole module (the tests are about the task's input)."""
    real = build.build_robot

    def cached(spec):
        key = (str(spec.robot_yaml), spec.self_collision, spec.field)
        if key not in _ROBOTS:
            _ROBOTS[key] = real(spec)
        return _ROBOTS[key]

    monkeypatch.setattr(build, "build_robot", cached)


def _task(tmp_path: Path, cfg, name="task.yaml") -> Path:
    p = tmp_path / name
    p.write_text(cfg if isinstance(cfg, str) else yaml.safe_dump(cfg))
    return p


def _error(path: Path, controller="none") -> str:
    with pytest.raises(ConfigError) as ei:
        build_simulation(load_task(path), controller, ground_truth=False)
    msg = str(ei.value)
    assert "\n" not in msg and "array(" not in msg, msg
    return msg


def _kssf_warnings(path: Path, **kw) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build_simulation(load_task(path), "none", **kw)
    out = [str(w.message) for w in caught if issubclass(w.category, KssfWarning)]
    assert all("\n" not in m for m in out)
    return out


# ---------------------------------------------------------------- YAML syntax
def test_yaml_syntax_error_in_a_task_names_file_line_and_column(tmp_path):
    p = _task(tmp_path, "robot: panda\nduration_s: [0.1\ntargets: {arm: hold}\n")
    with pytest.raises(ConfigError) as ei:
        load_task(p)
    assert str(ei.value) == (f"{p}:3:8: not valid YAML: expected ',' or ']', but got ':' "
                             "(while parsing a flow sequence at line 2, column 13)")


@pytest.mark.parametrize("text", ["", "# only a comment\n", "\n\n"])
def test_an_empty_file_is_said_to_be_empty(tmp_path, text):
    p = _task(tmp_path, text)
    assert _error(p) == (f"{p}: the task file is empty (nothing but blanks or comments); "
                         "it must be a mapping of keys")


def test_a_misspelled_hold_target_says_what_is_allowed(tmp_path):
    p = _task(tmp_path, {**HOLD, "targets": {"arm": "holds"}})
    assert _error(p) == (f"{p}: targets.arm: must be hold or a mapping "
                         "{waypoints: [...]}, got 'holds'")


def test_yaml_syntax_error_in_a_robot_file_names_the_robot_file(tmp_path):
    (tmp_path / "bot.yaml").write_text("name: bot\nurdf: [x\n")
    p = _task(tmp_path, {**HOLD, "robot": "bot.yaml"})
    msg = _error(p)
    assert msg.startswith(f"{tmp_path / 'bot.yaml'}:3:1: not valid YAML: ")
    assert "unicode string" not in msg and str(p) not in msg


def test_yaml_syntax_error_in_another_yaml_file(tmp_path):
    p = _task(tmp_path, "sources:\n\t- x\n")
    with pytest.raises(ConfigError, match=rf"^{p}:2:1: not valid YAML: found character"):
        read_task(p)


# ---------------------------------------------------------------- sources
def test_poses_times_mismatch_is_one_line_without_arrays(tmp_path):
    motion = {"type": "waypoints", "poses": [{"position": [1, 0, 0]}, {"position": [1, 1, 0]}],
              "times": [1.0]}
    p = _task(tmp_path, {**HOLD, "sources": [
        {"type": "box", "name": "b", "size": [0.1, 0.1, 0.1], "motion": motion}]})
    assert _error(p) == (f"{p}: sources[0].motion.poses: must be a list of 1 poses (one per "
                         "entry of times), got 2")


def _mesh_task(tmp_path, name: str):
    return _task(tmp_path, {**HOLD, "sources": [
        {"type": "mesh", "name": "m", "file": name, "motion": FAR}]})


@pytest.mark.parametrize("content,what", [
    (b"", "holds no triangles"),
    (b"hello, this is not a mesh\n", "holds no triangles"),
])
def test_unusable_stl_names_the_task_file_and_key(tmp_path, content, what):
    (tmp_path / "m.stl").write_bytes(content)
    msg = _error(_mesh_task(tmp_path, "m.stl"))
    assert msg.startswith(f"{tmp_path / 'task.yaml'}: sources[0].file: ")
    assert f"m.stl {what}" in msg


def test_zero_area_mesh_names_the_task_file_and_key(tmp_path):
    V = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    trimesh.Trimesh(V, [[0, 1, 2]], process=False).export(tmp_path / "flat.stl")
    msg = _error(_mesh_task(tmp_path, "flat.stl"))
    assert msg.startswith(f"{tmp_path / 'task.yaml'}: sources[0].file: flat.stl: all 1 "
                          "triangles are degenerate")


def test_open_and_non_manifold_meshes_warn(tmp_path):
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    trimesh.Trimesh(box.vertices, box.faces[:-2], process=False).export(tmp_path / "open.stl")
    p = _mesh_task(tmp_path, "open.stl")
    assert _kssf_warnings(p, ground_truth=False) == [
        f"{p}: sources[0].file: mesh open.stl is not a closed surface (open: 4 of 17 edges "
        "border one triangle only); its field sums the triangles it has, so it is weaker at "
        "holes and counts doubled faces twice"]
    doubled = trimesh.Trimesh(np.vstack([box.vertices, box.vertices + np.array([0.2, 0, 0])]),
                              np.vstack([box.faces, box.faces + 8]), process=False)
    doubled.export(tmp_path / "two.stl")   # two boxes sharing a face: 4 edges of 4 triangles
    (w,) = _kssf_warnings(_mesh_task(tmp_path, "two.stl"), ground_truth=False)
    assert "non-manifold: 4 edges shared by 3+ triangles" in w
    box.export(tmp_path / "closed.stl")
    assert _kssf_warnings(_mesh_task(tmp_path, "closed.stl"), ground_truth=False) == []


def test_box_overlapping_the_robot_at_t0_warns(tmp_path):
    def boxed(position):
        return _task(tmp_path, {**HOLD, "sources": [
            {"type": "box", "name": "far", "size": [0.1, 0.1, 0.1], "motion": FAR},
            {"type": "box", "name": "b", "size": [0.3, 0.3, 0.3],
             "motion": {"type": "static", "pose": {"position": position}}}]})

    p = boxed([0.3, 0.0, 0.5])
    (w,) = _kssf_warnings(p)
    assert w.startswith(f"{p}: sources[1]: source 'b' overlaps the robot at t = 0 (distance -")
    assert w.endswith(" m): the run starts in collision")
    assert _kssf_warnings(boxed([0.3, 0.8, 0.5])) == []


# ---------------------------------------------------------------- robots
def test_missing_urdf_in_a_task_names_the_robot_file_and_key(tmp_path):
    bot = tmp_path / "bot.yaml"
    bot.write_text("name: bot\nurdf: urdf/bot.urdf\ncontrolled_joints: [j]\n"
                   "arms: {arm: {joints: [j], ee_frame: f}}\n")
    assert _error(_task(tmp_path, {**HOLD, "robot": "bot.yaml"})) == (
        f"{bot}: urdf: no such file: {tmp_path / 'urdf' / 'bot.urdf'} (relative paths are "
        "relative to the robot file's folder)")


def test_an_arm_without_redundancy_warns(tmp_path):
    joints = [f"j2s6s200_joint_{i}" for i in range(1, 7)]
    (tmp_path / "kinova.yaml").write_text(yaml.safe_dump({
        "name": "kinova",
        "urdf": "package://example-robot-data/robots/kinova_description/robots/kinova.urdf",
        "controlled_joints": joints,
        "q_neutral": {"j2s6s200_joint_2": 2.618, "j2s6s200_joint_3": 1.5707,
                      "j2s6s200_joint_5": 2.618},
        "arms": {"arm": {"joints": joints, "ee_frame": "j2s6s200_end_effector"}}}))
    p = _task(tmp_path, {**HOLD, "robot": "kinova.yaml"})
    assert _kssf_warnings(p, ground_truth=False) == [
        f"{p}: targets.arm: arm 'arm' of robot 'kinova' has 6 joints for a 6-D pose target, "
        "no redundancy: the safety field can act only by relaxing (giving up) the target"]
    assert _kssf_warnings(_task(tmp_path, HOLD, "panda.yaml"), ground_truth=False) == []


def test_shipped_robot_from_another_directory_holds_its_pose(tmp_path, monkeypatch):
    """`robot: xarm7` in a task outside the repository; the `none` controller holds the
    flange pose exactly (q does not move)."""
    monkeypatch.chdir(tmp_path)
    p = _task(tmp_path, {**HOLD, "robot": "xarm7", "duration_s": 0.2})
    sim = build_simulation(load_task(p), "none", ground_truth=False)
    res = sim.run()
    assert sim.robot.name == "xarm7" and sim.robot.n == 7
    assert res.metrics["ticks"] == 50
    np.testing.assert_allclose(res.arrays["q"], np.broadcast_to(sim.q0, res.arrays["q"].shape),
                               atol=1e-12)
    assert res.metrics["ee_position_error_max_m"] < 1e-9


# ---------------------------------------------------------------- CLI
@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if a command gets as far as building a simulation."""
    def refuse(*a, **k):
        raise AssertionError("the simulation was built before the output path was checked")
    monkeypatch.setattr(build, "build_simulation", refuse)


def test_out_path_that_is_a_file_fails_before_the_run(tmp_path, capsys, no_simulation):
    p = _task(tmp_path, HOLD)
    (tmp_path / "taken").write_text("x")
    assert main(["run", str(p), "--out", str(tmp_path / "taken")]) == 2
    err = capsys.readouterr().err
    assert err == (f"kssf-qp: error: --out: {tmp_path / 'taken'} exists and is not a folder; "
                   "give a folder (existing or new) for the outputs\n")
    assert main(["compare", str(p), "--out", str(tmp_path / "taken")]) == 2


@pytest.mark.parametrize("option", ["--record", "--json"])
def test_bad_output_file_fails_before_the_run(tmp_path, capsys, no_simulation, option):
    p = _task(tmp_path, HOLD)
    (tmp_path / "afile").write_text("x")
    assert main(["run", str(p), option, str(tmp_path / "afile" / "x.html")]) == 2
    assert capsys.readouterr().err == (
        f"kssf-qp: error: {option}: cannot create {tmp_path / 'afile' / 'x.html'}: "
        f"{tmp_path / 'afile'} is a file, not a folder\n")
    assert main(["run", str(p), option, str(tmp_path)]) == 2
    assert capsys.readouterr().err == (
        f"kssf-qp: error: {option}: {tmp_path} is a folder; give a file name\n")


def test_version(capsys):
    from kssf_qp import __version__

    with pytest.raises(SystemExit) as ei:
        main(["--version"])
    assert ei.value.code == 0
    assert capsys.readouterr().out == f"kssf-qp {__version__}\n"


def test_warnings_print_as_one_line(tmp_path, capsys):
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    trimesh.Trimesh(box.vertices, box.faces[:-2], process=False).export(tmp_path / "open.stl")
    p = _mesh_task(tmp_path, "open.stl")
    text = f"{p}: sources[0].file: mesh open.stl is not a closed surface"
    with warnings.catch_warnings():
        assert main(["validate", str(p)]) == 0     # validate lists it among its warnings
        cap = capsys.readouterr()
        assert f"  warning: {text}" in cap.out and cap.err == ""
        # a comparison builds the task once per controller: the warning is printed once
        assert main(["compare", str(p), "--controllers", "none,pinv", "--duration",
                     "0.008"]) == 0
        err = capsys.readouterr().err
        assert err.count("kssf-qp: warning: ") == 1
        line = next(ln for ln in err.splitlines() if ln.startswith("kssf-qp: warning: "))
        assert line.startswith(f"kssf-qp: warning: {text} (open: 4 of 17 edges")


def test_sweep_only_checks_every_controller_before_printing(capsys):
    """A bad --set on a controller is one error line with nothing printed before it (the
    scenario's line used to come first, then the error)."""
    from kssf_qp.data import SWEEPS_DIR

    code = main(["sweep", str(SWEEPS_DIR / "panda_approach.yaml"), "--only", "3",
                 "--controllers", "hqp", "--set", "controllers.hqp.evasion.kv=0.1"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [
        "kssf-qp: error: --set controllers.hqp.evasion.kv (on panda_moving_obstacle.yaml): "
        "unknown key; did you mean 'k_v'? allowed: k_v, self_kinetic, sf_sources, csf_floor, "
        "gradient_guard, self_range_m"]


def test_a_written_file_names_the_folder_its_writing_created(tmp_path, capsys):
    from kssf_qp.data import TASKS_DIR

    rec, js = tmp_path / "new" / "sub" / "r.html", tmp_path / "new" / "m.json"
    assert main(["run", str(TASKS_DIR / "panda_reach.yaml"), "--controller", "none",
                 "--duration", "0.1", "--record", str(rec), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert f"wrote {rec} (created the folder {rec.parent})" in out
    assert f"wrote {js}\n" in out and rec.is_file() and js.is_file()  # new/ existed by then


def test_a_folder_that_only_looks_writable_fails_before_the_run(tmp_path, capsys,
                                                                no_simulation, monkeypatch):
    """A permission test passes for root on folders nobody can create files in (/proc):
    the check creates and removes a file, so such a folder fails before the run too, and
    leaves nothing behind in a folder that is writable."""
    import tempfile

    p = _task(tmp_path, HOLD)
    blocked = tmp_path / "looks_writable"
    blocked.mkdir()
    real = tempfile.mkstemp

    def mkstemp(*a, dir=None, **k):
        if dir is not None and Path(dir) == blocked:
            raise PermissionError(13, "Permission denied")
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    assert main(["run", str(p), "--out", str(blocked)]) == 2
    assert capsys.readouterr().err == f"kssf-qp: error: --out: folder {blocked} is not writable\n"
    assert main(["run", str(p), "--json", str(blocked / "new" / "m.json")]) == 2
    assert capsys.readouterr().err == (
        f"kssf-qp: error: --json: cannot create {blocked / 'new' / 'm.json'}: folder "
        f"{blocked} is not writable\n")
    assert list(blocked.iterdir()) == []
    from kssf_qp.cli.out_paths import check_out_dir, check_out_file

    fine = tmp_path / "fine"
    fine.mkdir()
    check_out_dir(fine, "--out")  # a real probe file, created and removed
    check_out_file(fine / "new" / "x.json", "--json")
    assert list(fine.iterdir()) == []


def test_an_existing_file_that_only_looks_writable_fails_before_the_run(
        tmp_path, capsys, no_simulation, monkeypatch):
    """The same for an existing output file: it is opened for writing (not truncated)."""
    import os

    p = _task(tmp_path, HOLD)
    target = tmp_path / "m.json"
    target.write_text("keep")
    real = os.open

    def fake_open(path, flags, *a, **k):
        if Path(path) == target and flags & os.O_WRONLY:
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, flags, *a, **k)

    monkeypatch.setattr(os, "open", fake_open)
    assert main(["run", str(p), "--json", str(target)]) == 2
    assert capsys.readouterr().err == f"kssf-qp: error: --json: file {target} is not writable\n"
    monkeypatch.setattr(os, "open", real)
    from kssf_qp.cli.out_paths import check_out_file

    check_out_file(target, "--json")
    assert target.read_text() == "keep"


def test_a_write_that_fails_after_the_checks_is_one_line(monkeypatch, capsys):
    """A write that fails after the checks (a full disk, a folder removed meanwhile) ends
    the command with one line naming the file, not a traceback."""
    from kssf_qp.cli import main as cli
    from kssf_qp.cli import run_cmd

    def full(args):
        raise OSError(28, "No space left on device", "/data/runs/metrics.json")

    monkeypatch.setattr(cli, "cache_is_cold", lambda: False)
    monkeypatch.setattr(run_cmd, "cmd_validate", full)  # the parser is built per call
    assert cli.main(["validate", "panda_reach"]) == 1
    assert capsys.readouterr().err == ("kssf-qp: error: cannot write or read "
                                       "/data/runs/metrics.json: No space left on device\n")

    def timeout(args):  # not about a file (a scheduler that does not answer): not reworded
        raise OSError("Timed out trying to connect to tcp://10.0.0.1:8786")

    monkeypatch.setattr(run_cmd, "cmd_validate", timeout)
    with pytest.raises(OSError, match="Timed out"):
        cli.main(["validate", "panda_reach"])


def test_sweep_output_paths_fail_before_the_sweep(tmp_path, capsys):
    from kssf_qp.data import SWEEPS_DIR

    (tmp_path / "afile").write_text("x")
    spec = str(SWEEPS_DIR / "panda_approach.yaml")
    assert main(["sweep", spec, "--only", "2", "--record", str(tmp_path / "afile" / "x.html")]
                ) == 2
    assert "--record: cannot create" in capsys.readouterr().err
    assert main(["sweep", spec, "--task-out", str(tmp_path / "t.yaml")]) == 2
    assert capsys.readouterr().err.strip() == (
        "kssf-qp: error: --task-out: needs --only INDEX (one scenario)")
    assert main(["sweep", spec, "--out", str(tmp_path / "afile")]) == 2
    assert "--out: " in capsys.readouterr().err


def test_a_closed_pipe_ends_the_command_quietly():
    """``kssf-qp validate TASK | head -1``: the reader closes the pipe before the command
    writes; the command stops without a traceback."""
    import subprocess
    import sys

    task = Path(__file__).resolve().parents[2] / "tasks" / "panda_reach.yaml"
    p = subprocess.Popen([sys.executable, "-m", "kssf_qp", "validate", str(task)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # the reader is gone before anything is written
    err = p.stderr.read().decode()
    p.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert p.returncode == 1


def test_a_cold_kernel_cache_is_announced_on_stderr(monkeypatch, capsys):
    """The first run after an install compiles the kernels for minutes: the command says
    so before it starts (and not otherwise)."""
    import kssf_qp.cli.main as cli

    task = str(Path(__file__).resolve().parents[2] / "tasks" / "panda_reach.yaml")
    for cold in (True, False):
        monkeypatch.setattr(cli, "cache_is_cold", lambda c=cold: c)
        assert main(["validate", task]) == 0
        err = capsys.readouterr().err
        assert ("kssf-qp: compiling the numba kernels for this install" in err) is cold, err


def test_a_sweep_file_given_as_a_task_and_a_task_as_a_sweep_say_so(capsys):
    from kssf_qp.data import SWEEPS_DIR, TASKS_DIR

    sweep, task = SWEEPS_DIR / "panda_approach.yaml", TASKS_DIR / "panda_reach.yaml"
    for cmd in ("validate", "run"):
        assert main([cmd, str(sweep)]) == 2
        assert capsys.readouterr().err == (
            f"kssf-qp: error: {sweep}: this is a sweep file (it has family, task or grid, no "
            "targets); kssf-qp run, compare and validate take a task file, kssf-qp sweep "
            "takes a sweep file\n")
    assert main(["sweep", str(task)]) == 2
    assert capsys.readouterr().err == (
        f"kssf-qp: error: {task}: this is a task file (it has targets, no family, task or "
        "grid); kssf-qp sweep takes a sweep file (docs/SWEEPS.md), kssf-qp run or compare "
        "takes a task file\n")


def test_validate_takes_set_overrides(capsys):
    assert main(["validate", "panda_reach", "--set", "duration_s=0.5"]) == 0
    assert "duration    0.5 s at 250 Hz (125 ticks)" in capsys.readouterr().out
    assert main(["validate", "panda_reach", "--set", "duration_s=-1"]) == 2
    assert capsys.readouterr().err == (
        "kssf-qp: error: --set duration_s (on panda_reach.yaml): must be > 0, got -1\n")


def test_a_source_of_kind_self_warns_that_it_gets_no_distance_rows(tmp_path):
    box = {"type": "box", "name": "b", "size": [0.1, 0.1, 0.1], "motion": FAR}
    p = _task(tmp_path, {**HOLD, "sources": [{**box, "kind": "obstacle"},
                                              {**box, "name": "c", "kind": "self"}]})
    assert _kssf_warnings(p, ground_truth=False) == [
        f"{p}: sources[1].kind: self declares the source a part of the robot: hqp's distance "
        "constraints give it no rows (only its field repels the arm) and no distance metric "
        "counts it; obstacle or human for anything the robot must keep clear of"]
