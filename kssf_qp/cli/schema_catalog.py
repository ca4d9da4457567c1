"""The package's two user-facing schemas by name, and where their reference pages live.

``task``: the task file (:func:`kssf_qp.scenario.task_schema.task_schema`); ``robot``: the
robot file (:data:`kssf_qp.robot.schema.ROBOT`). :func:`markdown` and :func:`json_schema`
are what ``kssf-qp schema NAME [--markdown]`` prints; ``docs/TASKS.md`` and
``docs/ROBOTS.md`` are :func:`markdown`'s output, checked by ``tests/test_schema.py``.
"""

from __future__ import annotations

from kssf_qp.errors import ConfigError
from kssf_qp.schema import json_schema as _json
from kssf_qp.schema import markdown as _md
from kssf_qp.schema.keys import Block

NAMES = ("task", "robot")
#: schema name -> its reference page, relative to the repository root
DOC_FILES = {"task": "docs/TASKS.md", "robot": "docs/ROBOTS.md"}

_INTRO = {
    "task": "The reference of the task-file schema (`tasks/*.yaml`): every key, its type, "
            "default, unit and allowed values. `kssf-qp validate TASK` checks a file and "
            "diagnoses its scene; `kssf-qp schema task` prints a JSON Schema for editors. "
            "How to choose the main parameters: [GUIDE.md](GUIDE.md).",
    "robot": "The reference of the robot-file schema (`robots/*.yaml`): every key, its type, "
             "default, unit and allowed values. `kssf-qp schema robot` prints a JSON Schema "
             "for editors.",
}
_HEADING = {"task": "Task files", "robot": "Robot files"}


def schema(name: str) -> Block:
    """The :class:`Block` tree of schema ``name`` (one of :data:`NAMES`)."""
    if name == "task":
        from kssf_qp.scenario.task_schema import task_schema

        return task_schema()
    if name == "robot":
        from kssf_qp.robot.schema import ROBOT

        return ROBOT
    raise ConfigError("schema", f"unknown schema {name!r}; one of {', '.join(NAMES)}")


def markdown(name: str) -> str:
    """The reference page of schema ``name`` (the content of :data:`DOC_FILES`)."""
    return _md.render(schema(name), heading=_HEADING[name], intro=_INTRO[name],
                      generated_by=f"kssf-qp schema {name} --markdown > {DOC_FILES[name]}")


def json_schema(name: str) -> dict:
    """The JSON Schema of schema ``name``."""
    return _json.render(schema(name), f"https://kssf-qp.invalid/schema/{name}.json")
