"""The robot files, example task files and example sweep files shipped inside the package.

``kssf_qp/data/robots/<name>.yaml`` are the robot files that a task's ``robot: <name>``
and :meth:`kssf_qp.robot.RobotModel.from_name` find; ``kssf_qp/data/tasks/<name>.yaml``
are the example tasks and ``kssf_qp/data/sweeps/<name>.yaml`` the example sweeps (a
checkout links them as ``tasks/``, ``robots/`` and ``sweeps/`` at its root).
Both are package data, so they are found the same way from a wheel, an editable install
or a checkout, whatever the working directory.
"""

from __future__ import annotations

from pathlib import Path

from kssf_qp.errors import ConfigError

DATA_DIR = Path(__file__).resolve().parent
ROBOTS_DIR = DATA_DIR / "robots"
TASKS_DIR = DATA_DIR / "tasks"
SWEEPS_DIR = DATA_DIR / "sweeps"


def robot_names() -> list[str]:
    """The names of the shipped robot files, sorted (``["baxter", "panda", ...]``)."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))


def task_names() -> list[str]:
    """The names of the shipped example tasks, sorted."""
    return sorted(p.stem for p in TASKS_DIR.glob("*.yaml"))


def robot_file(name: str, key: str = "robot") -> Path:
    """The shipped robot file called ``name``; a ConfigError at ``key`` listing the names
    otherwise."""
    p = ROBOTS_DIR / f"{name}.yaml"
    if isinstance(name, str) and name and "/" not in name and p.is_file():
        return p
    raise ConfigError(key, f"unknown robot {name!r}; shipped robots: {', '.join(robot_names())}")


def task_file(name: str, key: str = "task") -> Path:
    """The shipped example task called ``name``; a ConfigError at ``key`` otherwise."""
    p = TASKS_DIR / f"{name}.yaml"
    if isinstance(name, str) and name and "/" not in name and p.is_file():
        return p
    raise ConfigError(key, f"unknown task {name!r}; shipped tasks: {', '.join(task_names())}")
