"""Controller parameters: small validated dataclasses built from task-file dicts.

Each record has ``from_config(d: dict | None, path: str)``: ``d`` is the already parsed
YAML mapping (the lead's scenario layer parses the file), ``path`` the dotted key path
of ``d`` in the file, used in every :class:`~kssf_qp.errors.ConfigError`
(``controller.relaxation.eps: must be in (0, 1), got 1.5``). Unknown keys are rejected
with the list of allowed ones. Units are SI and stated per field.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError

# --------------------------------------------------------------------------- helpers

#: The controller schema's message texts.
_R = cr.Reader(
    unknown_key="unknown key; allowed keys are {allowed}",
    shown="{raw!r}",
    intervals=True,
    not_integer="must be an integer >= {ge}, got {raw!r}",
    integer_low="must be an integer >= {ge}, got {raw!r}",
    choice_error="must be one of {allowed}, got {raw!r}",
)


def _mapping(d: Any, path: str, allowed: tuple[str, ...]) -> Mapping[str, Any]:
    """``d`` (None: empty) as a mapping with only ``allowed`` keys."""
    return _R.check_keys({} if d is None else d, path, allowed)


def _gain6(d: Mapping[str, Any], key: str, path: str,
           default: tuple[float, ...]) -> tuple[float, ...]:
    """A positive gain: one number (all 6 axes), ``[k_pos, k_rot]`` or 6 numbers."""
    if key not in d:
        return default
    v = d[key]
    p = cr.join(path, key)
    vals = [v] if not isinstance(v, (list, tuple)) else list(v)
    if len(vals) not in (1, 2, 6):
        raise ConfigError(p, f"must be a number, [k_pos, k_rot] or 6 numbers, got {v!r}")
    xs = [_R.number(x, cr.join(p, i)) for i, x in enumerate(vals)]
    for i, x in enumerate(xs):
        if x <= 0.0:
            raise ConfigError(cr.join(p, i), f"must be > 0, got {x!r}")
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
        d = _mapping(d, path, ("tracking_timeout_s", "max_tick_s"))
        mt = d.get("max_tick_s")
        if mt is not None:
            mt = _R.number(mt, cr.join(path, "max_tick_s"), gt=0.0)
        return cls(_R.get_float(d, "tracking_timeout_s", path, 0.1, gt=0.0), mt)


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
        d = _mapping(d, path, ("type", "period_s", "ee_gain", "damping", "failsafe"))
        return cls(
            period_s=_R.get_float(d, "period_s", path, 0.004, gt=0.0),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            damping=_R.get_float(d, "damping", path, 0.0, ge=0.0),
            failsafe=FailSafeConfig.from_config(d.get("failsafe"), cr.join(path, "failsafe")),
        )


@dataclass(frozen=True)
class EvasionConfig:
    """Evasive displacement settings (``evasion.py``).

    ``k_v`` gain of ``qdot0 = sum_S k_v J_{S,v}^T dp0`` (eq. 12 divided by the period),
    [rad/s per (1/field unit) per m] -- with ``|dp0| = 1/CSF``; ``self_kinetic``: link
    sources use the kinetostatic field (eq. 6) if True, the static one (eq. 7) if False;
    ``sf_sources``: ``"all"`` sums every source into SF, ``"human"`` only human sources
    (exp. 4 of the task files); ``csf_floor`` > 0 floors CSF in eq. 11;
    ``gradient_guard``: replace a kinetostatic gradient that points toward the source by
    the static one; ``self_range_m`` [m]: ignore link sources farther than this (None:
    all, the paper's). Both off by default (``evasion.py``).
    """

    k_v: float = 0.05
    self_kinetic: bool = True
    sf_sources: str = "all"
    csf_floor: float = 1e-6
    gradient_guard: bool = False
    self_range_m: float | None = None

    @classmethod
    def from_config(cls, d: dict | None, path: str = "evasion") -> EvasionConfig:
        d = _mapping(d, path, ("k_v", "self_kinetic", "sf_sources", "csf_floor",
                               "gradient_guard", "self_range_m"))
        sr = d.get("self_range_m")
        if sr is not None:
            sr = _R.number(sr, cr.join(path, "self_range_m"), gt=0.0)
        return cls(
            k_v=_R.get_float(d, "k_v", path, 0.05, gt=0.0),
            self_kinetic=_R.get_bool(d, "self_kinetic", path, True),
            sf_sources=_R.get_choice(d, "sf_sources", path, ("all", "human"), "all"),
            csf_floor=_R.get_float(d, "csf_floor", path, 1e-6, gt=0.0),
            gradient_guard=_R.get_bool(d, "gradient_guard", path, False),
            self_range_m=sr,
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
        d = _mapping(d, path, ("enabled", "delta", "eps"))
        eps = _R.get_float(d, "eps", path, 0.2, gt=0.0, lt=1.0)
        enabled = _R.get_bool(d, "enabled", path, True)
        return cls(enabled, _R.get_float(d, "delta", path, 2.0, gt=0.0), eps)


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
        keys = [f.name for f in cls.__dataclass_fields__.values() if f.name != "enabled"]
        d = _mapping(d, path, ("enabled", *keys))
        vals = {k: _R.get_float(d, k, path, getattr(cls, k), gt=0.0) for k in keys}
        return cls(enabled=_R.get_bool(d, "enabled", path, True), **vals)


#: The records nested in pinv's and hqp's parameters, by key.
_NESTED = {"evasion": EvasionConfig, "relaxation": RelaxationConfig, "recovery": RecoveryConfig,
           "failsafe": FailSafeConfig}


def _nested(d: Mapping[str, Any], path: str) -> dict[str, Any]:
    """The nested records of ``d``, each from its own key (absent or None: defaults)."""
    return {k: rec.from_config(d.get(k), cr.join(path, k)) for k, rec in _NESTED.items()}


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
        d = _mapping(d, path, ("type", "period_s", "ee_gain", "damping", *_NESTED))
        return cls(
            period_s=_R.get_float(d, "period_s", path, 0.004, gt=0.0),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            damping=_R.get_float(d, "damping", path, 0.0, ge=0.0),
            **_nested(d, path),
        )


SOURCE_KINDS = ("obstacle", "human", "self")


def _kinds(d: Mapping[str, Any], key: str, path: str, default: tuple[str, ...],
           allowed: tuple[str, ...] = SOURCE_KINDS) -> tuple[str, ...]:
    """A list of source kinds (a subset of ``allowed``, no repeats)."""
    if key not in d:
        return default
    v = d[key]
    p = cr.join(path, key)
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not v:
        raise ConfigError(p, f"must be a non-empty list of source kinds ({', '.join(allowed)}), "
                             f"got {v!r}")
    out = tuple(_R.choice(x, cr.join(p, i), allowed) for i, x in enumerate(v))
    if len(set(out)) != len(out):
        raise ConfigError(p, f"lists a source kind twice: {v!r}")
    return out


@dataclass(frozen=True)
class DistanceConstraintConfig:
    """Velocity-damper distance constraints (``limits/distance.py``): for every pair of a
    robot capsule and a source (box, or the other arm's capsule) closer than ``d_i`` [m],
    the row ``n^T (J_w qdot - v_s) >= -xi (d - d_s) / (d_i - d_s)``: the distance ``d``
    may shrink at most at ``xi`` [m/s] at the edge of the influence zone, linearly less
    closer in, and not at all at the safety distance ``d_s`` [m] (0 < d_s < d_i). ``v_s``
    is the source's velocity at its witness point from its tracked twist. ``sources``:
    which kinds (obstacle, human, self = the other arm). ``slack_weight`` > 0: the cost of
    softening a row no command can meet (source faster than the arm can escape)."""

    enabled: bool = True
    d_s: float = 0.05
    d_i: float = 0.30
    xi: float = 1.0
    sources: tuple[str, ...] = SOURCE_KINDS
    slack_weight: float = 1e4

    @classmethod
    def from_config(cls, d: dict | None, path: str = "distance") -> DistanceConstraintConfig:
        d = _mapping(d, path, ("enabled", "d_s", "d_i", "xi", "sources", "slack_weight"))
        d_s = _R.get_float(d, "d_s", path, cls.d_s, ge=0.0)
        d_i = _R.get_float(d, "d_i", path, cls.d_i, gt=0.0)
        if not d_i > d_s:
            raise ConfigError(cr.join(path, "d_i"), f"must be > d_s ({d_s:g}), got {d_i:g}")
        return cls(
            enabled=_R.get_bool(d, "enabled", path, True),
            d_s=d_s, d_i=d_i,
            xi=_R.get_float(d, "xi", path, cls.xi, gt=0.0),
            sources=_kinds(d, "sources", path, SOURCE_KINDS),
            slack_weight=_R.get_float(d, "slack_weight", path, cls.slack_weight, gt=0.0),
        )


@dataclass(frozen=True)
class FieldBarrierConfig:
    """A control barrier on the safety field at the control points
    (``limits/field_barrier.py``): ``h = CSF - c >= 0`` kept by ``dh/dt >= -alpha h``
    [1/s], with ``c = gamma (radius_m^2 + tr Cov)`` per source, so that for the static
    field ``h >= 0`` is exactly ``|r - m1| >= radius_m`` (the control point stays
    ``radius_m`` [m] from the source's centroid). Rows only for pairs whose control point
    is within ``radius_m + influence_m`` [m] of the centroid. ``sources``: obstacle,
    human. ``kinetic``: barrier on eq. 6's field instead of the static one (eq. 7; its
    gradient can point toward a fast source, so off by default)."""

    enabled: bool = False
    radius_m: float = 0.25
    alpha: float = 5.0
    influence_m: float = 0.4
    sources: tuple[str, ...] = ("obstacle", "human")
    slack_weight: float = 1e4
    kinetic: bool = False

    @classmethod
    def from_config(cls, d: dict | None, path: str = "field_barrier") -> FieldBarrierConfig:
        d = _mapping(d, path, ("enabled", "radius_m", "alpha", "influence_m", "sources",
                               "slack_weight", "kinetic"))
        return cls(
            enabled=_R.get_bool(d, "enabled", path, cls.enabled),
            radius_m=_R.get_float(d, "radius_m", path, cls.radius_m, gt=0.0),
            alpha=_R.get_float(d, "alpha", path, cls.alpha, gt=0.0),
            influence_m=_R.get_float(d, "influence_m", path, cls.influence_m, gt=0.0),
            sources=_kinds(d, "sources", path, cls.sources, ("obstacle", "human")),
            slack_weight=_R.get_float(d, "slack_weight", path, cls.slack_weight, gt=0.0),
            kinetic=_R.get_bool(d, "kinetic", path, cls.kinetic),
        )


#: constraint types of hqp's ``constraints:`` block: key -> config record (the classes
#: that build the rows are registered in ``limits/registry.py``)
CONSTRAINT_CONFIGS = {"distance": DistanceConstraintConfig, "field_barrier": FieldBarrierConfig}


@dataclass(frozen=True)
class ConstraintsConfig:
    """hqp's hard safety constraints (rows on every level, ``limits/``): one record per
    type of :data:`CONSTRAINT_CONFIGS`; ``solver``: the QP backend of the levels that carry
    rows (default ``daqp``, an active-set method; see ``backends/daqp_backend.py``)."""

    distance: DistanceConstraintConfig = field(default_factory=DistanceConstraintConfig)
    field_barrier: FieldBarrierConfig = field(default_factory=FieldBarrierConfig)
    solver: str = "daqp"

    @classmethod
    def from_config(cls, d: dict | None, path: str = "constraints") -> ConstraintsConfig:
        from kssf_qp.controllers.backends.registry import available_backends

        d = _mapping(d, path, (*CONSTRAINT_CONFIGS, "solver"))
        solver = d.get("solver", "daqp")
        names = available_backends()
        if solver not in names:
            raise ConfigError(cr.join(path, "solver"),
                              f"unknown or unavailable backend {solver!r}; available: "
                              f"{', '.join(names)}")
        recs = {k: rec.from_config(d.get(k), cr.join(path, k))
                for k, rec in CONSTRAINT_CONFIGS.items()}
        return cls(solver=solver, **recs)

    def enabled(self) -> list[tuple[str, Any]]:
        """``(type, config)`` of every enabled constraint type."""
        return [(k, getattr(self, k)) for k in CONSTRAINT_CONFIGS if getattr(self, k).enabled]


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
        d = _mapping(d, path, ("type", "weight", "gain", "arms", "target"))
        if "type" not in d:
            raise ConfigError(cr.join(path, "type"), f"missing; one of {', '.join(TASK_TYPES)}")
        typ = _R.choice(d["type"], cr.join(path, "type"), TASK_TYPES)
        arms = None
        if d.get("arms") is not None:
            a = d["arms"]
            if isinstance(a, str):
                a = [a]
            if not isinstance(a, list) or not all(isinstance(x, str) for x in a) or not a:
                raise ConfigError(cr.join(path, "arms"), f"must be a list of arm names, got {a!r}")
            arms = tuple(a)
        target: str | tuple[float, ...] = "neutral"
        if "target" in d:
            t = d["target"]
            if isinstance(t, list):
                tp = cr.join(path, "target")
                target = tuple(_R.number(x, cr.join(tp, i)) for i, x in enumerate(t))
            elif t != "neutral":
                raise ConfigError(cr.join(path, "target"),
                                  f"must be 'neutral' or a list of joint values, got {t!r}")
        default_gain = 1.0 if typ != "repulsion_cartesian" else 0.05
        weight = _R.get_float(d, "weight", path, 1.0, gt=0.0)
        return cls(typ, weight, _R.get_float(d, "gain", path, default_gain, gt=0.0), arms, target)


DEFAULT_LEVELS: tuple[tuple[TaskSpec, ...], ...] = (
    (TaskSpec("ee_pose"),),
    (TaskSpec("repulsion_joint"), TaskSpec("posture", weight=0.01)),
)


def _levels(v: Any, path: str) -> tuple[tuple[TaskSpec, ...], ...]:
    if not isinstance(v, list) or not v:
        raise ConfigError(path, f"must be a non-empty list of levels (lists of tasks), got {v!r}")
    levels = []
    for i, lv in enumerate(v):
        p = cr.join(path, i)
        if isinstance(lv, (dict, str)):
            lv = [lv]
        if not isinstance(lv, list) or not lv:
            raise ConfigError(p, f"a level must be a non-empty list of tasks, got {lv!r}")
        levels.append(tuple(TaskSpec.from_config(t, cr.join(p, j)) for j, t in enumerate(lv)))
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
                    raise ConfigError(cr.join(cr.join(path, i), j),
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
    <= 2 free variables by exact active-set enumeration (both exact; see ``hqp.py``);
    ``constraints``: the hard safety rows (:class:`ConstraintsConfig`).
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
    constraints: ConstraintsConfig = field(default_factory=ConstraintsConfig)
    evasion: EvasionConfig = field(default_factory=EvasionConfig)
    relaxation: RelaxationConfig = field(default_factory=RelaxationConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    failsafe: FailSafeConfig = field(default_factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> HqpConfig:
        from kssf_qp.controllers.backends.registry import available_backends

        d = _mapping(d, path, ("type", "period_s", "ee_gain", "levels", "backend",
                               "position_margin", "position_gain", "velocity_scale",
                               "regularization", "eps_abs", "max_iter", "shortcut",
                               "constraints", *_NESTED))
        backend = d.get("backend", "proxsuite")
        names = available_backends()
        if backend not in names:
            raise ConfigError(cr.join(path, "backend"),
                              f"unknown or unavailable backend {backend!r}; available: "
                              f"{', '.join(names)}")
        position_gain = _R.get_float(d, "position_gain", path, 1.0, gt=0.0, le=1.0)
        velocity_scale = _R.get_float(d, "velocity_scale", path, 1.0, gt=0.0, le=1.0)
        max_iter = _R.get_int(d, "max_iter", path, 200, ge=1)
        levels = _levels(d["levels"], cr.join(path, "levels")) if "levels" in d else DEFAULT_LEVELS
        return cls(
            period_s=_R.get_float(d, "period_s", path, 0.004, gt=0.0),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            levels=levels,
            backend=backend,
            position_margin=_R.get_float(d, "position_margin", path, 0.01, ge=0.0),
            position_gain=position_gain,
            velocity_scale=velocity_scale,
            regularization=_R.get_float(d, "regularization", path, 1e-9, ge=0.0),
            eps_abs=_R.get_float(d, "eps_abs", path, 1e-7, gt=0.0),
            max_iter=max_iter,
            shortcut=_R.get_bool(d, "shortcut", path, True),
            constraints=ConstraintsConfig.from_config(d.get("constraints"),
                                                      cr.join(path, "constraints")),
            **_nested(d, path),
        )
