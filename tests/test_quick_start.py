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
