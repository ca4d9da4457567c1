"""Typed readers for configuration mappings (what YAML gives) that name the key path.

Every reader takes the mapping, the key and the dotted path of the mapping in the file,
and raises :class:`~kssf_qp.errors.ConfigError` with the full key path and what is
allowed: ``tasks/exp1.yaml: field.gamma: must be > 0, got -1``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from kssf_qp.errors import ConfigError

_MISSING = object()


def join(path: str, key: str | int) -> str:
    """The dotted path of ``key`` below ``path`` (list items as ``path[i]``)."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def mapping(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(path, f"must be a mapping, got {type(value).__name__}")
    return value


def _lookup(cfg: Mapping[str, Any], key: str, path: str, default: Any):
    """``(key path, value, found)``: the value at ``key``, or ``default`` (found False);
    a missing key without a default is a ConfigError."""
    p = join(path, key)
    if key in cfg:
        return p, cfg[key], True
    if default is _MISSING:
        raise ConfigError(p, "is required")
    return p, default, False


def check_keys(
    cfg: Mapping[str, Any],
    path: str,
    allowed: Sequence[str],
    required: Sequence[str] = (),
) -> None:
    """Reject unknown keys (listing the allowed ones) and missing required ones."""
    mapping(cfg, path)
    for key in cfg:
        if key not in allowed:
            raise ConfigError(
                join(path, str(key)), f"unknown key; allowed: {', '.join(sorted(allowed))}"
            )
    for key in required:
        if key not in cfg:
            raise ConfigError(join(path, key), "is required")


def get_float(
    cfg: Mapping[str, Any],
    key: str,
    path: str,
    default: Any = _MISSING,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> float:
    """A finite real number, optionally bounded."""
    p, value, found = _lookup(cfg, key, path, default)
    if not found:
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(p, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(p, f"must be finite, got {value!r}")
    if gt is not None and not value > gt:
        raise ConfigError(p, f"must be > {gt:g}, got {value:g}")
    if ge is not None and not value >= ge:
        raise ConfigError(p, f"must be >= {ge:g}, got {value:g}")
    if lt is not None and not value < lt:
        raise ConfigError(p, f"must be < {lt:g}, got {value:g}")
    if le is not None and not value <= le:
        raise ConfigError(p, f"must be <= {le:g}, got {value:g}")
    return value


def get_int(cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING,
            *, ge: int | None = None) -> int:
    p, value, found = _lookup(cfg, key, path, default)
    if not found:
        return value
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(p, f"must be an integer, got {value!r}")
    if ge is not None and value < ge:
        raise ConfigError(p, f"must be >= {ge}, got {value}")
    return value


def get_bool(cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING) -> bool:
    p, value, found = _lookup(cfg, key, path, default)
    if not found:
        return value
    if not isinstance(value, bool):
        raise ConfigError(p, f"must be true or false, got {value!r}")
    return value


def get_str(cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING,
            *, choices: Sequence[str] | None = None) -> str:
    p, value, found = _lookup(cfg, key, path, default)
    if not found:
        return value
    if not isinstance(value, str):
        raise ConfigError(p, f"must be a string, got {value!r}")
    if choices is not None and value not in choices:
        raise ConfigError(p, f"must be one of {', '.join(choices)}; got {value!r}")
    return value


def get_vector(cfg: Mapping[str, Any], key: str, path: str, length: int,
               default: Any = _MISSING) -> np.ndarray:
    """A list of ``length`` finite numbers, as a float array."""
    p, value, found = _lookup(cfg, key, path, default)
    if not found:
        return None if value is None else np.asarray(value, dtype=float)
    return vector(value, p, length)


def vector(value: Any, path: str, length: int) -> np.ndarray:
    if not isinstance(value, list | tuple) or len(value) != length:
        raise ConfigError(path, f"must be a list of {length} numbers, got {value!r}")
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise ConfigError(join(path, i), f"must be a finite number, got {x!r}")
    return np.asarray(value, dtype=float)


def get_list(cfg: Mapping[str, Any], key: str, path: str, default: Any = _MISSING) -> list:
    p, value, found = _lookup(cfg, key, path, default)
    if not found:
        return value
    if not isinstance(value, list):
        raise ConfigError(p, f"must be a list, got {type(value).__name__}")
    return value
