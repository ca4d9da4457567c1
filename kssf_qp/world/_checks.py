"""Input checks shared by the world layer (sources, motions, human).

Every check raises :class:`~kssf_qp.errors.ConfigError` whose ``path`` names the offending
argument (constructor parameter or YAML key) and whose message says what is allowed.
Constructors use their parameter names as paths; ``from_config`` constructors prefix the
YAML key path with :func:`rewrap`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from kssf_qp.errors import ConfigError

#: Allowed values of ``SourceState.kind``.
SOURCE_KINDS = ("obstacle", "human", "self")
#: Allowed values of the field weighting (see ``kssf_qp.field``).
WEIGHTINGS = ("triangle", "area")


def join(path: str, key: str | int) -> str:
    """Dotted key path: ``join("sources.box", "size") == "sources.box.size"``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def rewrap(exc: ConfigError, prefix: str, rename: Mapping[str, str] | None = None) -> ConfigError:
    """Re-anchor a constructor's ConfigError (path = parameter name) under a YAML path."""
    head, sep, tail = exc.path.partition(".")
    head = (rename or {}).get(head, head)
    return ConfigError(join(prefix, head + sep + tail), exc.message)


def as_float(x: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite real number; ``positive`` requires > 0, ``nonneg`` requires >= 0."""
    if isinstance(x, bool) or not isinstance(x, int | float | np.integer | np.floating):
        raise ConfigError(where, f"must be a number, got {x!r} ({type(x).__name__})")
    v = float(x)
    if not math.isfinite(v):
        raise ConfigError(where, f"must be finite, got {v}")
    if positive and v <= 0.0:
        raise ConfigError(where, f"must be > 0, got {v}")
    if nonneg and v < 0.0:
        raise ConfigError(where, f"must be >= 0, got {v}")
    return v


def as_bool(x: Any, where: str) -> bool:
    """A true boolean (not 0/1, not a string)."""
    if not isinstance(x, bool | np.bool_):
        raise ConfigError(where, f"must be true or false, got {x!r}")
    return bool(x)


def as_str(x: Any, where: str, choices: Iterable[str] | None = None) -> str:
    """A non-empty string, optionally one of ``choices``."""
    if not isinstance(x, str) or not x:
        raise ConfigError(where, f"must be a non-empty string, got {x!r}")
    if choices is not None:
        choices = tuple(choices)
        if x not in choices:
            raise ConfigError(where, f"must be one of {', '.join(choices)}; got {x!r}")
    return x


def as_array(x: Any, shape: tuple[int | None, ...], where: str) -> np.ndarray:
    """A finite float array of the given shape (``None`` = any length along that axis)."""
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(where, f"must be numeric with shape {_fmt(shape)}, got {x!r}") from None
    dims = zip(shape, a.shape, strict=False)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in dims):
        raise ConfigError(where, f"must have shape {_fmt(shape)}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(where, f"must be finite, got {a.tolist()}")
    return a


def as_vec3(x: Any, where: str, *, positive: bool = False) -> np.ndarray:
    """A finite (3,) float vector; ``positive`` requires every entry > 0."""
    a = as_array(x, (3,), where)
    if positive and np.any(a <= 0.0):
        raise ConfigError(where, f"every entry must be > 0, got {a.tolist()}")
    return a


def as_pose(T: Any, where: str, tol: float = 1e-6) -> np.ndarray:
    """A (4,4) homogeneous transform with a proper rotation (R^T R = I, det R = +1)."""
    a = as_array(T, (4, 4), where)
    if not np.allclose(a[3], [0.0, 0.0, 0.0, 1.0], atol=tol):
        raise ConfigError(where, f"last row must be [0, 0, 0, 1], got {a[3].tolist()}")
    R = a[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=tol) or np.linalg.det(R) <= 0.0:
        raise ConfigError(where, "rotation block must be orthonormal with det +1")
    return a


def check_keys(
    cfg: Any, where: str, allowed: Iterable[str], required: Iterable[str] = ()
) -> Mapping[str, Any]:
    """``cfg`` must be a mapping with only ``allowed`` keys and all ``required`` keys."""
    allowed = tuple(allowed)
    if not isinstance(cfg, Mapping):
        raise ConfigError(where, f"must be a mapping with keys {', '.join(allowed)}; got {cfg!r}")
    for key in cfg:
        if key not in allowed:
            raise ConfigError(
                join(where, str(key)), f"unknown key; allowed keys: {', '.join(allowed)}"
            )
    for key in required:
        if key not in cfg:
            raise ConfigError(join(where, key), "required key is missing")
    return cfg


def pose_from_config(cfg: Any, where: str) -> np.ndarray:
    """``{position: [x, y, z] (m), rpy: [roll, pitch, yaw] (rad)}`` -> (4,4) ``T``.

    Both keys are optional (default 0). ``rpy`` follows the URDF convention
    ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
    """
    check_keys(cfg, where, ("position", "rpy"))
    T = np.eye(4)
    T[:3, 3] = as_vec3(cfg.get("position", [0.0, 0.0, 0.0]), join(where, "position"))
    rpy = as_vec3(cfg.get("rpy", [0.0, 0.0, 0.0]), join(where, "rpy"))
    T[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
    return T


def readonly(a: np.ndarray) -> np.ndarray:
    """Mark an array read-only and return it (arrays handed out by sources are views)."""
    a.setflags(write=False)
    return a


def _fmt(shape: tuple[int | None, ...]) -> str:
    inner = ", ".join("N" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"
