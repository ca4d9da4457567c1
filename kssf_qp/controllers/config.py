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


@dataclass(frozen=True)
class EvasionConfig:
    """Evasive displacement settings (``evasion.py``).

    ``k_v`` gain of ``qdot0 = sum_S k_v J_{S,v}^T dp0`` (eq. 12 divided by the period),
    [rad/s per (1/field unit) per m] -- with ``|dp0| = 1/CSF``; ``self_kinetic``: link
    sources use the kinetostatic field (eq. 6) if True, the static one (eq. 7) if False;
    ``sf_sources``: ``"all"`` sums every source into SF, ``"human"`` only human sources
    (exp. 4 of the task files); ``csf_floor`` > 0 floors CSF in eq. 11.
    """

    k_v: float = 0.05
    self_kinetic: bool = True
    sf_sources: str = "all"
    csf_floor: float = 1e-6

    @classmethod
    def from_config(cls, d: dict | None, path: str = "evasion") -> EvasionConfig:
        d = _mapping(d, path)
        _check_keys(d, {"k_v", "self_kinetic", "sf_sources", "csf_floor"}, path)
        return cls(
            k_v=_positive(d, "k_v", path, 0.05),
            self_kinetic=_boolean(d, "self_kinetic", path, True),
            sf_sources=_choice(d, "sf_sources", path, "all", ("all", "human")),
            csf_floor=_positive(d, "csf_floor", path, 1e-6),
        )


@dataclass(frozen=True)
class RelaxationConfig:
    """m(SF) of figs. 9-10 (``relaxation.py``): ``delta`` > 0 (Delta, same unit as SF),
    ``eps`` in (0, 1); ``enabled`` False keeps m = 1."""

    enabled: bool = True
    delta: float = 2.0
    eps: float = 0.2

    @classmethod
    def from_config(cls, d: dict | None, path: str = "relaxation") -> RelaxationConfig:
        d = _mapping(d, path)
        _check_keys(d, {"enabled", "delta", "eps"}, path)
        eps = 0.2
        if "eps" in d:
            eps = _number(d["eps"], _join(path, "eps"))
            if not 0.0 < eps < 1.0:
                raise ConfigError(_join(path, "eps"), f"must be in (0, 1), got {d['eps']!r}")
        return cls(_boolean(d, "enabled", path, True), _positive(d, "delta", path, 2.0), eps)


@dataclass(frozen=True)
class RecoveryConfig:
    """On-line trajectory generation of the EE reference (ruckig, fig. 12; ``recovery.py``).

    Limits per axis of the position [m/s, m/s^2, m/s^3] and of the rotation vector
    [rad/s, rad/s^2, rad/s^3]. ``enabled`` False: the reference is the target itself.
    """

    enabled: bool = True
    max_linear_velocity: float = 0.25  # ISO 10218 TCP speed quoted in sec. 4.1
    max_linear_acceleration: float = 1.0
    max_linear_jerk: float = 10.0
    max_angular_velocity: float = 1.0
    max_angular_acceleration: float = 4.0
    max_angular_jerk: float = 40.0

    @classmethod
    def from_config(cls, d: dict | None, path: str = "recovery") -> RecoveryConfig:
        d = _mapping(d, path)
        keys = [f.name for f in cls.__dataclass_fields__.values() if f.name != "enabled"]
        _check_keys(d, {"enabled", *keys}, path)
        vals = {k: _positive(d, k, path, getattr(cls, k)) for k in keys}
        return cls(enabled=_boolean(d, "enabled", path, True), **vals)


@dataclass(frozen=True)
class PinvConfig:
    """The paper's controller (eq. 13 with m): see ``pinv.py``.

    ``period_s`` [s]; ``ee_gain`` (6,) K_e diagonal [1/s]; ``damping`` of ``J^+``
    (0: plain pseudo-inverse, the paper's).
    """

    period_s: float = 0.004
    ee_gain: tuple[float, ...] = DEFAULT_EE_GAIN
    damping: float = 0.0
    evasion: EvasionConfig = field(default_factory=EvasionConfig)
    relaxation: RelaxationConfig = field(default_factory=RelaxationConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    failsafe: FailSafeConfig = field(default_factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> PinvConfig:
        d = _mapping(d, path)
        _check_keys(d, {"type", "period_s", "ee_gain", "damping", "evasion", "relaxation",
                        "recovery", "failsafe"}, path)
        return cls(
            period_s=_positive(d, "period_s", path, 0.004),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            damping=_nonnegative(d, "damping", path, 0.0),
            evasion=EvasionConfig.from_config(d.get("evasion"), _join(path, "evasion")),
            relaxation=RelaxationConfig.from_config(d.get("relaxation"),
                                                    _join(path, "relaxation")),
            recovery=RecoveryConfig.from_config(d.get("recovery"), _join(path, "recovery")),
            failsafe=FailSafeConfig.from_config(d.get("failsafe"), _join(path, "failsafe")),
        )


TASK_TYPES = ("ee_pose", "repulsion_cartesian", "repulsion_joint", "posture", "damping")
REPULSION_TYPES = ("repulsion_cartesian", "repulsion_joint")


@dataclass(frozen=True)
class TaskSpec:
    """One task of one HQP level.

    ``type`` in :data:`TASK_TYPES`; ``weight`` > 0 within its level; ``gain`` [1/s]: the
    posture gain, or ``k`` of the Cartesian repulsion target ``k dp0`` [m^2/s per 1/CSF
    unit]; ``arms``: arms of an ``ee_pose`` task (None: all arms); ``target``: posture
    target, ``"neutral"`` or a joint vector [rad].
    """

    type: str
    weight: float = 1.0
    gain: float = 1.0
    arms: tuple[str, ...] | None = None
    target: str | tuple[float, ...] = "neutral"

    @classmethod
    def from_config(cls, d: Any, path: str) -> TaskSpec:
        if isinstance(d, str):
            d = {"type": d}
        d = _mapping(d, path)
        _check_keys(d, {"type", "weight", "gain", "arms", "target"}, path)
        if "type" not in d:
            raise ConfigError(_join(path, "type"), f"missing; one of {', '.join(TASK_TYPES)}")
        typ = _choice(d, "type", path, "", TASK_TYPES)
        arms = None
        if d.get("arms") is not None:
            a = d["arms"]
            if isinstance(a, str):
                a = [a]
            if not isinstance(a, list) or not all(isinstance(x, str) for x in a) or not a:
                raise ConfigError(_join(path, "arms"), f"must be a list of arm names, got {a!r}")
            arms = tuple(a)
        target: str | tuple[float, ...] = "neutral"
        if "target" in d:
            t = d["target"]
            if isinstance(t, list):
                target = tuple(_number(x, _join(_join(path, "target"), i)) for i, x in enumerate(t))
            elif t != "neutral":
                raise ConfigError(_join(path, "target"),
                                  f"must be 'neutral' or a list of joint values, got {t!r}")
        default_gain = 1.0 if typ != "repulsion_cartesian" else 0.05
        return cls(typ, _positive(d, "weight", path, 1.0), _positive(d, "gain", path, default_gain),
                   arms, target)


DEFAULT_LEVELS: tuple[tuple[TaskSpec, ...], ...] = (
    (TaskSpec("ee_pose"),),
    (TaskSpec("repulsion_joint"), TaskSpec("posture", weight=0.01)),
)


def _levels(v: Any, path: str) -> tuple[tuple[TaskSpec, ...], ...]:
    if not isinstance(v, list) or not v:
        raise ConfigError(path, f"must be a non-empty list of levels (lists of tasks), got {v!r}")
    levels = []
    for i, lv in enumerate(v):
        p = _join(path, i)
        if isinstance(lv, (dict, str)):
            lv = [lv]
        if not isinstance(lv, list) or not lv:
            raise ConfigError(p, f"a level must be a non-empty list of tasks, got {lv!r}")
        levels.append(tuple(TaskSpec.from_config(t, _join(p, j)) for j, t in enumerate(lv)))
    # strict dominance of EE tasks over repulsion: every ee_pose above every repulsion
    ee_levels = [i for i, lv in enumerate(levels) for t in lv if t.type == "ee_pose"]
    rep_levels = [i for i, lv in enumerate(levels) for t in lv if t.type in REPULSION_TYPES]
    if ee_levels and rep_levels and max(ee_levels) >= min(rep_levels):
        raise ConfigError(path, f"every ee_pose task must be on a level above every repulsion "
                          f"task (ee_pose on levels {ee_levels}, repulsion on {rep_levels})")
    seen: set[str] = set()
    for i, lv in enumerate(levels):
        for j, t in enumerate(lv):
            if t.type == "ee_pose":
                key = ",".join(t.arms) if t.arms else "*"
                if key in seen or (seen and (key == "*" or "*" in seen)):
                    raise ConfigError(_join(_join(path, i), j),
                                      "each arm may have only one ee_pose task")
                seen.add(key)
    return tuple(levels)


@dataclass(frozen=True)
class HqpConfig:
    """The task-priority QP controller (``hqp.py``).

    ``levels``: priority levels, highest first, each a tuple of :class:`TaskSpec`;
    ``backend``: a name of ``backends.registry.available_backends()``;
    ``position_margin`` [rad] kept from the joint position limits; ``position_gain`` in
    (0, 1]: fraction of the remaining distance to the limit allowed per period;
    ``velocity_scale`` in (0, 1]: fraction of ``robot.qdot_max`` used as the bound;
    ``regularization`` >= 0: ``lam |qdot|^2`` added to every level (keeps Hessians PD);
    ``eps_abs`` solver tolerance; ``max_iter`` iteration cap; ``shortcut``: skip the
    solver when a level's unconstrained minimiser is feasible, and solve levels with
    <= 2 free variables by exact active-set enumeration (both exact; see ``hqp.py``).
    """

    period_s: float = 0.004
    ee_gain: tuple[float, ...] = DEFAULT_EE_GAIN
    levels: tuple[tuple[TaskSpec, ...], ...] = DEFAULT_LEVELS
    backend: str = "proxsuite"
    position_margin: float = 0.01
    position_gain: float = 1.0
    velocity_scale: float = 1.0
    regularization: float = 1e-9
    eps_abs: float = 1e-7
    max_iter: int = 200
    shortcut: bool = True
    evasion: EvasionConfig = field(default_factory=EvasionConfig)
    relaxation: RelaxationConfig = field(default_factory=RelaxationConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    failsafe: FailSafeConfig = field(default_factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> HqpConfig:
        from kssf_qp.controllers.backends.registry import available_backends

        d = _mapping(d, path)
        _check_keys(d, {"type", "period_s", "ee_gain", "levels", "backend", "position_margin",
                        "position_gain", "velocity_scale", "regularization", "eps_abs",
                        "max_iter", "shortcut", "evasion", "relaxation", "recovery",
                        "failsafe"}, path)
        backend = d.get("backend", "proxsuite")
        names = available_backends()
        if backend not in names:
            raise ConfigError(_join(path, "backend"),
                              f"unknown or unavailable backend {backend!r}; available: "
                              f"{', '.join(names)}")
        for k in ("position_gain", "velocity_scale"):
            if k in d:
                x = _number(d[k], _join(path, k))
                if not 0.0 < x <= 1.0:
                    raise ConfigError(_join(path, k), f"must be in (0, 1], got {d[k]!r}")
        max_iter = d.get("max_iter", 200)
        if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
            raise ConfigError(_join(path, "max_iter"), f"must be an integer >= 1, got {max_iter!r}")
        levels = _levels(d["levels"], _join(path, "levels")) if "levels" in d else DEFAULT_LEVELS
        return cls(
            period_s=_positive(d, "period_s", path, 0.004),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            levels=levels,
            backend=backend,
            position_margin=_nonnegative(d, "position_margin", path, 0.01),
            position_gain=float(d.get("position_gain", 1.0)),
            velocity_scale=float(d.get("velocity_scale", 1.0)),
            regularization=_nonnegative(d, "regularization", path, 1e-9),
            eps_abs=_positive(d, "eps_abs", path, 1e-7),
            max_iter=max_iter,
            shortcut=_boolean(d, "shortcut", path, True),
            evasion=EvasionConfig.from_config(d.get("evasion"), _join(path, "evasion")),
            relaxation=RelaxationConfig.from_config(d.get("relaxation"),
                                                    _join(path, "relaxation")),
            recovery=RecoveryConfig.from_config(d.get("recovery"), _join(path, "recovery")),
            failsafe=FailSafeConfig.from_config(d.get("failsafe"), _join(path, "failsafe")),
        )
