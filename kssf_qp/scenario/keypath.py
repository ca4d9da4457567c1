"""Key paths into a parsed task file: ``sources[0].motion.v_max``, ``controllers.hqp.evasion.k_v``.

A key path is dotted mapping keys with ``[i]`` list indices, the same notation every
configuration error uses. :func:`set_path` writes one value into a copy of the parsed YAML
(creating missing mappings on the way, never missing list entries), which is how
``--set KEY=VALUE`` and a sweep's randomized parameters change a task before it is
validated: the task schema then checks the result as if the file had said it.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from typing import Any

import yaml

from kssf_qp.errors import ConfigError
from kssf_qp.yaml_file import yaml_error

_KEY = r"[^.\[\]\s=]+"
_FULL = re.compile(rf"{_KEY}(?:\.{_KEY}|\[\d+\])*")
_PART = re.compile(rf"({_KEY})|\[(\d+)\]")


def parse_path(path: str, where: str = "key path") -> list[str | int]:
    """``"sources[0].motion.v_max"`` -> ``["sources", 0, "motion", "v_max"]``."""
    if not isinstance(path, str) or _FULL.fullmatch(path) is None:
        raise ConfigError(where, f"not a key path: {path!r} (keys.with.dots and list[0] "
                                 "indices, e.g. sources[0].motion.v_max)")
    return [m.group(1) if m.group(1) is not None else int(m.group(2))
            for m in _PART.finditer(path)]


def format_path(parts: list[str | int]) -> str:
    """The inverse of :func:`parse_path`."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def set_path(raw: Mapping[str, Any], path: str, value: Any, where: str | None = None) -> dict:
    """A deep copy of ``raw`` with ``value`` at key path ``path``.

    Missing mapping keys are created; a list index must exist. Errors name ``where``
    (default: the path itself) and say which part of the path does not fit.
    """
    where = where or path
    parts = parse_path(path, where)
    out = copy.deepcopy(dict(raw))
    node: Any = out
    for i, key in enumerate(parts):
        last = i == len(parts) - 1
        done = format_path(parts[:i]) or "the top level"
        if isinstance(key, int):
            if not isinstance(node, list):
                raise ConfigError(where, f"{done} is not a list, cannot index it with [{key}]")
            if key >= len(node):
                raise ConfigError(where, f"{done} has {len(node)} entries, no [{key}]")
        elif not isinstance(node, dict):
            raise ConfigError(where, f"{done} is not a mapping, cannot set key {key!r}")
        if last:
            node[key] = value
        else:
            nxt = node[key] if (isinstance(key, int) or key in node) else None
            if nxt is None:
                nxt = {}
                node[key] = nxt
            node = nxt
    return out


def get_path(raw: Any, path: str) -> Any:
    """The value at ``path`` in ``raw``, or None where the path does not exist."""
    node = raw
    for key in parse_path(path):
        if isinstance(key, int):
            if not isinstance(node, list) or key >= len(node):
                return None
        elif not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def parse_assignment(text: str, where: str = "--set") -> tuple[str, Any]:
    """``"sources[0].motion.v_max=1.5"`` -> ``("sources[0].motion.v_max", 1.5)``.

    The value is read as YAML (``1.5``, ``true``, ``[0, 0.1, 0]``, ``{k_v: 0.2}``, text).
    """
    key, sep, value = str(text).partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(where, f"must be KEY=VALUE (e.g. sources[0].motion.v_max=1.5), "
                                 f"got {text!r}")
    parse_path(key, f"{where} {key}")
    try:
        return key, yaml.safe_load(value) if value.strip() else ""
    except yaml.YAMLError as exc:
        err = yaml_error(f"{where} {key}", exc, marks=False)
        raise ConfigError(err.path, f"value {value!r} is {err.message}") from None


def apply_sets(raw: Mapping[str, Any], sets: list[tuple[str, Any]],
               where: str = "--set") -> dict:
    """``raw`` with every ``(key path, value)`` of ``sets`` applied in order."""
    out = dict(raw)
    for key, value in sets:
        out = set_path(out, key, value, f"{where} {key}")
    return out
