"""Input checks of the world layer (sources, motions, human), in the world's wording.

Built on :mod:`kssf_qp.config_reader` (key paths, :func:`~kssf_qp.config_reader.rewrap`,
:func:`~kssf_qp.config_reader.array`, :func:`~kssf_qp.config_reader.boolean` are used from
there directly). Every check raises :class:`~kssf_qp.errors.ConfigError` whose ``path``
names the offending argument (constructor parameter or YAML key) and whose message says what
is allowed. Constructors use their parameter names as paths; ``from_config`` constructors
prefix the YAML key path with :func:`~kssf_qp.config_reader.rewrap`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from kssf_qp.config_reader import Reader, array, join
from kssf_qp.errors import ConfigError

#: Allowed values of ``SourceState.kind``.
SOURCE_KINDS = ("obstacle", "human", "self")
#: Allowed values of the field weighting (see ``kssf_qp.field``).
WEIGHTINGS = ("triangle", "area")

#: The world layer's message texts.
READER = Reader(
    not_mapping="must be a mapping with keys {allowed}; got {raw!r}",
    missing_key="required key is missing",
    not_number="must be a number, got {raw!r} ({type})",
    shown="{value}",
)


def as_float(x: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite real number; ``positive`` requires > 0, ``nonneg`` requires >= 0."""
    return READER.number(x, where, gt=0.0 if positive else None, ge=0.0 if nonneg else None)


def as_str(x: Any, where: str, choices: Iterable[str] | None = None) -> str:
    """A non-empty string, optionally one of ``choices``."""
    return READER.string(x, where, choices=choices)


def as_vec3(x: Any, where: str, *, positive: bool = False) -> np.ndarray:
    """A finite (3,) float vector; ``positive`` requires every entry > 0."""
    a = array(x, (3,), where)
    if positive and np.any(a <= 0.0):
        raise ConfigError(where, f"every entry must be > 0, got {a.tolist()}")
    return a


def as_pose(T: Any, where: str, tol: float = 1e-6) -> np.ndarray:
    """A (4,4) homogeneous transform with a proper rotation (R^T R = I, det R = +1)."""
    a = array(T, (4, 4), where)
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
    return READER.check_keys(cfg, where, allowed, required)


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
