"""The README's quick start: CI runs its test command exactly as written, and the package
works installed (shipped robots and tasks found from any working directory)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from kssf_qp import data

REPO = Path(__file__).resolve().parents[1]


def _quick_start() -> list[str]:
    text = (REPO / "README.md").read_text()
    m = re.search(r"## Quick start\s+```bash\n(.*?)```", text, re.S)
    assert m, "README.md has no Quick start bash block"
    return [line.strip() for line in m.group(1).splitlines() if line.strip()]


def test_ci_runs_the_readme_test_command_as_written():
    _, second = _quick_start()
    assert second == 'pip install -e ".[dev]" && pytest'
    ci = [ln.strip() for ln in (REPO / ".ci" / "run").read_text().splitlines()
          if ln.strip() and not ln.lstrip().startswith("#")]
    commands = [ln for ln in ci if not ln.startswith(("set ", "cd "))]
    assert commands == [second]


def test_the_readme_task_is_shipped_and_the_repo_links_the_shipped_data():
    first, _ = _quick_start()
    task = re.search(r"tasks/(\w+)\.yaml", first).group(1)
    assert task in data.task_names()
    for name in ("tasks", "robots"):
        link = REPO / name
        assert link.is_symlink() and link.resolve() == (data.DATA_DIR / name)


def test_shipped_robot_and_task_found_from_another_directory(tmp_path):
    """A fresh interpreter in an empty folder, with the repository off sys.path except for
    the package itself: `robot: panda` and a task given by name both resolve."""
    code = (
        "from kssf_qp.scenario.task import load_task\n"
        "from kssf_qp.robot.config import load_robot_config\n"
        "spec = load_task('panda_reach')\n"
        "print(spec.robot_yaml)\n"
        "print(load_robot_config(spec.robot_yaml).urdf)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    robot_yaml, urdf = r.stdout.split()
    assert Path(robot_yaml) == data.ROBOTS_DIR / "panda.yaml"
    assert urdf.startswith("package://example-robot-data/robots/panda_description/")


def _set_examples() -> list[tuple[str, str]]:
    """(task, KEY=VALUE) of the README's ``--set`` example and of ``--set``'s help text."""
    import argparse

    from kssf_qp.cli.run_cmd import task_args

    text = (REPO / "README.md").read_text()
    out = re.findall(r"`kssf-qp validate (\w+) --set (\S+)`", text)
    p = argparse.ArgumentParser()
    task_args(p)
    helps = " ".join(a.help for a in p._actions if "--set" in a.option_strings)
    out += [(task, item) for item, task in re.findall(r"e\.g\. (\S+) \(on (\w+)\)", helps)]
    return out


def test_the_set_examples_name_a_key_their_task_has():
    """The ``--set`` example of the README and of the help text: the key path exists in
    the shipped task it names, and the task validates with it (as kssf-qp validate does)."""
    from kssf_qp.scenario.build import build_simulation
    from kssf_qp.scenario.keypath import get_path, parse_assignment
    from kssf_qp.scenario.task import load_task

    examples = _set_examples()
    assert len(examples) == 2, examples
    for task, item in examples:
        key, value = parse_assignment(item)
        assert get_path(load_task(task).raw, key) is not None, (task, key)
        spec = load_task(task, sets=[(key, value)])
        build_simulation(spec, duration_s=0.1, ground_truth=False)
