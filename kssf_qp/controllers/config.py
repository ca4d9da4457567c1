"""Controller parameters: small validated dataclasses built from task-file dicts.

Each record has ``from_config(d: dict | None, path: str)``: ``d`` is the already parsed
YAML mapping (the lead's scenario layer parses the file), ``path`` the dotted key path
of ``d`` in the file, used in every :class:`~kssf_qp.errors.ConfigError`
(``controller.relaxation.eps: must be in (0, 1), got 1.5``). Unknown keys are rejected
with the list of allowed ones. Units are SI and stated per field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kssf_qp.errors import ConfigError

# --------------------------------------------------------------------------- helpers


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _mapping(d: Any, path: str) -> dict:
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise ConfigError(path, f"must be a mapping, got {type(d).__name__}")
    return d


def _check_keys(d: dict, allowed: set[str], path: str) -> None:
    unknown = sorted(str(k) for k in d if k not in allowed)
    if unknown:
        raise ConfigError(
            _join(path, unknown[0]),
            f"unknown key; allowed keys are {', '.join(sorted(allowed))}",
        )


def _number(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(path, f"must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(path, f"must be finite, got {value!r}")
    return x


def _positive(d: dict, key: str, path: str, default: float) -> float:
    if key not in d:
        return default
    x = _number(d[key], _join(path, key))
    if x <= 0.0:
        raise ConfigError(_join(path, key), f"must be > 0, got {d[key]!r}")
    return x


def _nonnegative(d: dict, key: str, path: str, default: float) -> float:
    if key not in d:
        return default
    x = _number(d[key], _join(path, key))
    if x < 0.0:
        raise ConfigError(_join(path, key), f"must be >= 0, got {d[key]!r}")
    return x


def _boolean(d: dict, key: str, path: str, default: bool) -> bool:
    if key not in d:
        return default
    if not isinstance(d[key], bool):
        raise ConfigError(_join(path, key), f"must be true or false, got {d[key]!r}")
    return d[key]


def _choice(d: dict, key: str, path: str, default: str, allowed: tuple[str, ...]) -> str:
    if key not in d:
        return default
    if d[key] not in allowed:
        raise ConfigError(
            _join(path, key), f"must be one of {', '.join(allowed)}, got {d[key]!r}"
        )
    return d[key]


def _gain6(d: dict, key: str, path: str, default: tuple[float, ...]) -> tuple[float, ...]:
    """A positive gain: one number (all 6 axes), ``[k_pos, k_rot]`` or 6 numbers."""
    if key not in d:
        return default
    v = d[key]
    p = _join(path, key)
    vals = [v] if not isinstance(v, (list, tuple)) else list(v)
    if len(vals) not in (1, 2, 6):
        raise ConfigError(p, f"must be a number, [k_pos, k_rot] or 6 numbers, got {v!r}")
    xs = [_number(x, _join(p, i)) for i, x in enumerate(vals)]
    for i, x in enumerate(xs):
        if x <= 0.0:
            raise ConfigError(_join(p, i), f"must be > 0, got {x!r}")
    if len(xs) == 1:
        xs = xs * 6
    elif len(xs) == 2:
        xs = [xs[0]] * 3 + [xs[1]] * 3
    return tuple(xs)


DEFAULT_EE_GAIN = (10.0, 10.0, 10.0, 10.0, 10.0, 10.0)  # [1/s]

# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class FailSafeConfig:
    """Protective-stop settings shared by all controllers (see ``failsafe.py``).

    ``tracking_timeout_s`` [s]: a source whose data is non-finite keeps its last valid
    state this long, then the robot stops until fresh data returns. ``max_tick_s`` [s]:
    tick budget; ``None`` means the control period.
    """

    tracking_timeout_s: float = 0.1
    max_tick_s: float | None = None

    @classmethod
    def from_config(cls, d: dict | None, path: str = "failsafe") -> FailSafeConfig:
        d = _mapping(d, path)
        _check_keys(d, {"tracking_timeout_s", "max_tick_s"}, path)
        mt = None
        if d.get("max_tick_s") is not None:
            mt = _positive(d, "max_tick_s", path, 0.0)
        return cls(_positive(d, "tracking_timeout_s", path, 0.1), mt)


@dataclass(frozen=True)
class NoneConfig:
    """The task-only CLIK baseline ``none``: ``qdot = J^+ (xdot_d + K_e e)``.

    ``period_s`` [s] control period; ``ee_gain`` (6,) ``K_e`` diagonal [1/s];
    ``damping`` [-] of the damped pseudo-inverse (0: the plain ``J^+``).
    """

    period_s: float = 0.004
    ee_gain: tuple[float, ...] = DEFAULT_EE_GAIN
    damping: float = 0.0
    failsafe: FailSafeConfig = field(default_factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> NoneConfig:
        d = _mapping(d, path)
        _check_keys(d, {"type", "period_s", "ee_gain", "damping", "failsafe"}, path)
        return cls(
            period_s=_positive(d, "period_s", path, 0.004),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            damping=_nonnegative(d, "damping", path, 0.0),
            failsafe=FailSafeConfig.from_config(d.get("failsafe"), _join(path, "failsafe")),
        )
