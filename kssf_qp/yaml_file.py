"""Reading a YAML file (task, robot, any other) with one-line errors that name the file.

PyYAML's own messages span several lines and name the text ``"<unicode string>"``, not the
file; here a syntax error reads ``path:LINE:COLUMN: not valid YAML: <problem> (<context>)``
(the form editors jump to), as a :class:`~kssf_qp.errors.ConfigError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from kssf_qp.errors import ConfigError


def yaml_error(source: str, exc: yaml.YAMLError, *, marks: bool = True) -> ConfigError:
    """The one-line ConfigError of a PyYAML error raised while parsing ``source``;
    ``marks`` False leaves out the line and column (a one-line text, e.g. a ``--set``
    value)."""
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        problem = " ".join(str(exc.problem or "syntax error").split())
        context = ""
        if exc.context:
            context = " ".join(str(exc.context).split())
            cm = exc.context_mark
            if marks and cm is not None and cm is not mark:
                context += f" at line {cm.line + 1}, column {cm.column + 1}"
            context = f" ({context})"
        where = source
        if marks and mark is not None:
            where = f"{source}:{mark.line + 1}:{mark.column + 1}"
        return ConfigError(where, f"not valid YAML: {problem}{context}")
    return ConfigError(source, f"not valid YAML: {' '.join(str(exc).split())}")


def read_yaml_bytes(path: str | Path, what: str = "file") -> tuple[Any, bytes]:
    """The document of the YAML file ``path`` and the file's bytes (for hashing). ``what``
    names the file in the messages (``task file not found``). Raises :class:`ConfigError`
    whose path is the file name, also for a file with no document (empty, or only
    comments): every file of the project is a mapping of keys."""
    source = str(path)
    p = Path(path)
    if not p.is_file():
        raise ConfigError(source, f"{what} not found")
    try:
        raw = p.read_bytes()
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(source, f"not a text file (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise ConfigError(source, f"cannot read {what}: {exc.strerror or exc}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise yaml_error(source, exc) from None
    if doc is None:
        raise ConfigError(source, f"the {what} is empty (nothing but blanks or comments); "
                                  "it must be a mapping of keys")
    return doc, raw


def read_yaml(path: str | Path, what: str = "file") -> Any:
    """The document of the YAML file ``path``, as :func:`read_yaml_bytes` reads it."""
    return read_yaml_bytes(path, what)[0]
