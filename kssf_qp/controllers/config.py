"""Controller parameters: small validated dataclasses built from task-file dicts.

Each record has ``from_config(d: dict | None, path: str)``: ``d`` is the already parsed
YAML mapping (the lead's scenario layer parses the file), ``path`` the dotted key path
of ``d`` in the file, used in every :class:`~kssf_qp.errors.ConfigError`
(``controller.relaxation.eps: must be in (0, 1), got 1.5``). Unknown keys are rejected
with the list of allowed ones. Units are SI.

Every field is written with :func:`~kssf_qp.schema.keys.key` (default, description, unit,
bounds): the reference ``docs/TASKS.md`` and the JSON Schema are generated from these
fields, and ``tests/test_schema.py`` checks them against ``from_config``. A new key is a
new field written the same way (then ``kssf-qp schema task --markdown > docs/TASKS.md``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from kssf_qp import config_reader as cr
from kssf_qp.controllers.tasks import TASK_TYPES, Task
from kssf_qp.errors import ConfigError
from kssf_qp.schema.keys import key

# --------------------------------------------------------------------------- helpers

#: The controller schema's message texts.
_R = cr.Reader(
    shown="{raw!r}",
    intervals=True,
    not_integer="must be an integer >= {ge}, got {raw!r}",
    integer_low="must be an integer >= {ge}, got {raw!r}",
    choice_error="must be one of {allowed}, got {raw!r}",
)


def _mapping(d: Any, path: str, allowed: tuple[str, ...],
             unlisted: tuple[str, ...] = ()) -> Mapping[str, Any]:
    """``d`` (None: empty) as a mapping with only ``allowed`` (and ``unlisted``) keys."""
    return _R.check_keys({} if d is None else d, path, allowed, unlisted=unlisted)


#: a controller block's key that the task fills in from its period_s (a task file's block
#: may not set it): accepted, but not listed among the allowed keys of an unknown key
_PERIOD = ("period_s",)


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


def _ee_gain_key() -> Any:
    return key(DEFAULT_EE_GAIN, "K_e, the gain of the end-effector pose error "
               "(xdot = xdot_d + K_e e): one number (all six axes), [k_pos, k_rot] or six "
               "numbers [x, y, z, rx, ry, rz]", type="number|vector2|vector6", unit="1/s",
               gt=0, default_doc="10")


def _period_key() -> Any:
    return key(0.004, "control period; in a task file it is the task's period_s",
               unit="s", gt=0)


def _damping_key() -> Any:
    return key(0.0, "damping of the pseudo-inverse J^+ (0: the plain pseudo-inverse)",
               ge=0)

# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class FailSafeConfig:
    """Protective-stop settings shared by all controllers (see ``failsafe.py``)."""

    tracking_timeout_s: float = key(
        0.1, "a source whose data is non-finite keeps its last valid state this long, then "
        "the robot stops until fresh data returns", unit="s", gt=0)
    max_tick_s: float | None = key(
        None, "tick budget: a tick whose compute time exceeds it ends in a protective stop "
        "(qdot = 0); raise it on a loaded machine or when embedding in a slower loop",
        unit="s", gt=0, default_doc="the task's tick_budget_s (itself the control period)")

    @classmethod
    def from_config(cls, d: dict | None, path: str = "failsafe") -> FailSafeConfig:
        d = _mapping(d, path, ("tracking_timeout_s", "max_tick_s"))
        mt = d.get("max_tick_s")
        if mt is not None:
            mt = _R.number(mt, cr.join(path, "max_tick_s"), gt=0.0)
        return cls(_R.get_float(d, "tracking_timeout_s", path, 0.1, gt=0.0), mt)


@dataclass(frozen=True)
class NoneConfig:
    """The task-only CLIK baseline ``none``: ``qdot = J^+ (xdot_d + K_e e)``, no safety
    field (the reference every other controller is compared with)."""

    period_s: float = _period_key()
    ee_gain: tuple[float, ...] = _ee_gain_key()
    damping: float = _damping_key()
    failsafe: FailSafeConfig = key(doc="protective stops", factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> NoneConfig:
        d = _mapping(d, path, ("type", "ee_gain", "damping", "failsafe"), _PERIOD)
        return cls(
            period_s=_R.get_float(d, "period_s", path, 0.004, gt=0.0),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            damping=_R.get_float(d, "damping", path, 0.0, ge=0.0),
            failsafe=FailSafeConfig.from_config(d.get("failsafe"), cr.join(path, "failsafe")),
        )


@dataclass(frozen=True)
class EvasionConfig:
    """Evasive displacements (eqs. 11-12, ``evasion.py``): every control point moves away
    from every source along the field's gradient, ``qdot0 = sum_S k_v J_{S,v}^T dp0``."""

    k_v: float = key(
        0.05, "gain of the evasive joint velocity qdot0 = sum_S k_v J_S^T dp0 (eq. 12 divided "
        "by the period), with |dp0| = 1/CSF: larger k_v moves away sooner and harder",
        unit="rad/s per (m * 1/field unit)", gt=0)
    self_kinetic: bool = key(
        True, "the robot's own link sources use the kinetostatic field (eq. 6); false: the "
        "static field (eq. 7)")
    sf_sources: str = key(
        "all", "which sources count in SF, the level that drives the relaxation m: all, or "
        "only the human's parts (evasion always uses every source)", allowed=("all", "human"))
    csf_floor: float = key(1e-6, "floor of CSF in eq. 11 (keeps |dp0| = 1/CSF finite)", gt=0)
    gradient_guard: bool = key(
        False, "replace a kinetostatic gradient that points toward the source by the static "
        "one (off: the paper's field)")
    self_range_m: float | None = key(
        None, "ignore the robot's link sources farther than this from a control point "
        "(null: all, the paper's)", unit="m", gt=0, default_doc="null (all)")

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
    """Task relaxation m(SF) of figs. 9-10 (``relaxation.py``): m = 1 (the end-effector task
    is executed) while SF <= (1 - eps) delta, m = 0 (the task is suspended, the arm only
    evades) from SF >= (1 + eps) delta, a linear ramp between."""

    enabled: bool = key(True, "false: m = 1 always (the task is never relaxed)")
    delta: float | str = key(
        "auto", "the threshold Delta, in the unit of SF; auto: per arm, 2 x the arm's SF at "
        "the first tick after reset (t = 0 of a run), at least 2, so the task is kept at rest "
        "and relaxed once SF has grown by 1.6 x (eps 0.2)", type="number|string",
        allowed=("auto",), gt=0)
    eps: float = key(0.2, "half width of the ramp, relative to delta", gt=0, lt=1)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "relaxation") -> RelaxationConfig:
        d = _mapping(d, path, ("enabled", "delta", "eps"))
        eps = _R.get_float(d, "eps", path, 0.2, gt=0.0, lt=1.0)
        enabled = _R.get_bool(d, "enabled", path, True)
        delta = d.get("delta", "auto")
        if isinstance(delta, str):
            if delta != "auto":
                raise ConfigError(cr.join(path, "delta"),
                                  f"must be a number > 0 or 'auto', got {delta!r}")
        else:
            delta = _R.number(delta, cr.join(path, "delta"), gt=0.0)
        return cls(enabled, delta, eps)


@dataclass(frozen=True)
class RecoveryConfig:
    """Task recovery after a relaxation (ruckig on-line trajectory generation, fig. 12;
    ``recovery.py``): the end-effector reference returns to the target under these limits
    per axis of the position and of the rotation vector."""

    enabled: bool = key(True, "false: the reference is the target itself")
    max_linear_velocity: float = key(
        0.25, "velocity limit of the reference's position (the ISO 10218 TCP speed quoted "
        "in sec. 4.1)", unit="m/s", gt=0)
    max_linear_acceleration: float = key(1.0, "acceleration limit of the reference's position",
                                          unit="m/s^2", gt=0)
    max_linear_jerk: float = key(10.0, "jerk limit of the reference's position",
                                  unit="m/s^3", gt=0)
    max_angular_velocity: float = key(1.0, "velocity limit of the reference's rotation vector",
                                       unit="rad/s", gt=0)
    max_angular_acceleration: float = key(4.0, "acceleration limit of the reference's "
                                          "rotation vector", unit="rad/s^2", gt=0)
    max_angular_jerk: float = key(40.0, "jerk limit of the reference's rotation vector",
                                   unit="rad/s^3", gt=0)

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
    """The paper's controller, eq. 13 with the relaxation m:
    ``qdot = J^+ m (xdot_d + K_e e) + (I - J^+ J) qdot0`` (``pinv.py``)."""

    period_s: float = _period_key()
    ee_gain: tuple[float, ...] = _ee_gain_key()
    damping: float = _damping_key()
    evasion: EvasionConfig = key(doc="evasive displacements", factory=EvasionConfig)
    relaxation: RelaxationConfig = key(doc="task relaxation m(SF)", factory=RelaxationConfig)
    recovery: RecoveryConfig = key(doc="task recovery", factory=RecoveryConfig)
    failsafe: FailSafeConfig = key(doc="protective stops", factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> PinvConfig:
        d = _mapping(d, path, ("type", "ee_gain", "damping", *_NESTED), _PERIOD)
        return cls(
            period_s=_R.get_float(d, "period_s", path, 0.004, gt=0.0),
            ee_gain=_gain6(d, "ee_gain", path, DEFAULT_EE_GAIN),
            damping=_R.get_float(d, "damping", path, 0.0, ge=0.0),
            **_nested(d, path),
        )


SOURCE_KINDS = ("obstacle", "human", "self")


def _backend(d: Mapping[str, Any], key: str, path: str, default: str) -> str:
    """A QP backend name of ``backends.registry.available_backends()``."""
    from kssf_qp.controllers.backends.registry import available_backends

    name = d.get(key, default)
    names = available_backends()
    if name not in names:
        raise ConfigError(cr.join(path, key), f"unknown or unavailable backend {name!r}; "
                                              f"available: {', '.join(names)}")
    return name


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
    closer in, and not at all at the safety distance ``d_s`` [m] (0 <= d_s < d_i). ``v_s``
    is the source's velocity at its witness point from its tracked twist. ``sources``:
    which kinds (obstacle, human, self = the other arm). ``slack_weight`` > 0: the cost of
    softening a row no command can meet (source faster than the arm can escape).
    ``lookahead_s`` [s]: a tracked human is seen late (tracker latency plus up to one
    frame: 0.05 + 0.033 s in the shipped files), so its distance is taken as the one
    after approaching that long at its tracked velocity."""

    enabled: bool = key(True, "false: no distance rows")
    d_s: float = key(0.05, "safety distance: a pair this close may not come closer", unit="m",
                     ge=0)
    d_i: float = key(0.40, "influence distance (> d_s): pairs farther apart get no row",
                     unit="m", gt=0)
    xi: float = key(1.0, "the speed at which a pair may close at the edge of the influence "
                    "zone (linearly less closer in)", unit="m/s", gt=0)
    sources: tuple[str, ...] = key(SOURCE_KINDS, "which kinds of source get rows (self: the "
                                   "other arm's capsules)", type="string|names",
                                   allowed=SOURCE_KINDS)
    slack_weight: float = key(1e4, "cost of softening a row no command can meet (a source "
                              "faster than the arm can escape)", gt=0)
    lookahead_s: float = key(0.1, "a tracked human's distance is taken as the one after "
                             "approaching this long at its tracked velocity (tracker latency "
                             "plus one frame)", unit="s", ge=0)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "distance") -> DistanceConstraintConfig:
        d = _mapping(d, path, ("enabled", "d_s", "d_i", "xi", "sources", "slack_weight",
                               "lookahead_s"))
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
            lookahead_s=_R.get_float(d, "lookahead_s", path, cls.lookahead_s, ge=0.0),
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

    enabled: bool = key(False, "true: field-barrier rows")
    radius_m: float = key(0.25, "the distance from a source's centroid that a control point "
                          "keeps (for the static field, h >= 0 is exactly that)", unit="m",
                          gt=0)
    alpha: float = key(5.0, "barrier rate: dh/dt >= -alpha h", unit="1/s", gt=0)
    influence_m: float = key(0.4, "rows only for control points within radius_m + "
                             "influence_m of a source's centroid", unit="m", gt=0)
    sources: tuple[str, ...] = key(("obstacle", "human"), "which kinds of source get rows",
                                   type="string|names", allowed=("obstacle", "human"))
    slack_weight: float = key(1e4, "cost of softening a row no command can meet", gt=0)
    kinetic: bool = key(False, "barrier on the kinetostatic field (eq. 6) instead of the "
                        "static one (eq. 7; the kinetic gradient can point toward a fast "
                        "source)")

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


@dataclass(frozen=True)
class EscapeConfig:
    """The escape planner (``safety/escape.py``): while a source moves faster than
    ``min_speed_mps`` and the distance rows cannot cope (they need slack, or the command,
    held, is predicted to touch the capsule cover sooner than the rows' horizon ``(d_i -
    d_s)/xi``), whole constant-velocity motions are scored against the sources predicted
    with their twists held constant for ``horizon_s`` (every ``step_s``), and the one
    keeping the most clearance (if every one is predicted to touch: the one touched last,
    then the shallowest) is sent, for ``hold_ticks`` ticks, when its score beats the
    command's by ``margin_m``. The score is the predicted clearance [m] of a motion that
    does not touch, and ``max(d, -0.5) - (S - s)`` of one that first touches at the s-th of
    the S instants (0-based), below every clearance: a motion touched later beats one
    touched sooner by more than any margin, one clear beats one that touches.
    ``candidates`` motions (fixed, from ``seed``) are scored ``candidates_per_tick`` per
    tick, so a tick's cost is bounded."""

    enabled: bool = key(False, "true: the planner may replace the command while a moving "
                        "source is predicted to reach the robot")
    horizon_s: float = key(1.0, "how far ahead the sources are predicted", unit="s", gt=0)
    step_s: float = key(0.05, "spacing of the predicted instants", unit="s", gt=0)
    candidates: int = key(64, "fixed joint-velocity motions scored per plan (half at the "
                          "speed box's vertices)", ge=1, le=4096)
    candidates_per_tick: int = key(22, "motions scored per tick (bounds the tick's cost)",
                                   ge=1, le=4096)
    hold_ticks: int = key(10, "ticks a chosen motion is sent before the next plan", ge=1,
                          le=10_000)
    trigger_m: float = key(0.0, "plan only when the command's predicted clearance to the "
                           "capsule cover (over the rows' horizon, or any while the rows "
                           "need slack) is below this (0: when it is predicted to touch)",
                           unit="m", ge=0)
    margin_m: float = key(0.01, "send a motion only if its score beats the command's by "
                          "this much: the predicted clearance while both keep clear (one "
                          "clear always beats one that touches, and one touched later one "
                          "touched sooner)", unit="m", ge=0)
    min_speed_mps: float = key(0.1, "sources slower than this are left to the rows",
                               unit="m/s", ge=0)
    seed: int = key(0, "seed of the fixed candidate motions", ge=0, le=2**32 - 1)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "escape") -> EscapeConfig:
        d = _mapping(d, path, ("enabled", "horizon_s", "step_s", "candidates",
                               "candidates_per_tick", "hold_ticks", "trigger_m", "margin_m",
                               "min_speed_mps", "seed"))
        horizon = _R.get_float(d, "horizon_s", path, cls.horizon_s, gt=0.0)
        step = _R.get_float(d, "step_s", path, cls.step_s, gt=0.0)
        if step > horizon:
            raise ConfigError(cr.join(path, "step_s"),
                              f"must be <= horizon_s ({horizon:g}), got {step:g}")
        return cls(
            enabled=_R.get_bool(d, "enabled", path, cls.enabled),
            horizon_s=horizon, step_s=step,
            candidates=_R.get_int(d, "candidates", path, cls.candidates, ge=1, le=4096),
            candidates_per_tick=_R.get_int(d, "candidates_per_tick", path,
                                           cls.candidates_per_tick, ge=1, le=4096),
            hold_ticks=_R.get_int(d, "hold_ticks", path, cls.hold_ticks, ge=1, le=10_000),
            trigger_m=_R.get_float(d, "trigger_m", path, cls.trigger_m, ge=0.0),
            margin_m=_R.get_float(d, "margin_m", path, cls.margin_m, ge=0.0),
            min_speed_mps=_R.get_float(d, "min_speed_mps", path, cls.min_speed_mps, ge=0.0),
            seed=_R.get_int(d, "seed", path, cls.seed, ge=0, le=2**32 - 1),
        )


#: constraint types of hqp's ``constraints:`` block: key -> config record (the classes
#: that build the rows are registered in ``limits/registry.py``)
CONSTRAINT_CONFIGS = {"distance": DistanceConstraintConfig, "field_barrier": FieldBarrierConfig}


@dataclass(frozen=True)
class ConstraintsConfig:
    """hqp's hard safety constraints (rows on every level, ``limits/``): one record per
    type of :data:`CONSTRAINT_CONFIGS`; ``solver``: the QP backend of the levels that carry
    rows (default ``daqp``, an active-set method; see ``backends/daqp_backend.py``)."""

    distance: DistanceConstraintConfig = key(doc="distance rows between robot capsules and "
                                             "sources", factory=DistanceConstraintConfig)
    field_barrier: FieldBarrierConfig = key(doc="field-barrier rows at the control points",
                                            factory=FieldBarrierConfig)
    solver: str = key("daqp", "QP backend of the levels that carry rows (daqp, an active-set "
                      "method, or another backend name as for backend)")

    @classmethod
    def from_config(cls, d: dict | None, path: str = "constraints") -> ConstraintsConfig:
        d = _mapping(d, path, (*CONSTRAINT_CONFIGS, "solver"))
        solver = _backend(d, "solver", path, "daqp")
        recs = {k: rec.from_config(d.get(k), cr.join(path, k))
                for k, rec in CONSTRAINT_CONFIGS.items()}
        return cls(solver=solver, **recs)

    def enabled(self) -> list[tuple[str, Any]]:
        """``(type, config)`` of every enabled constraint type."""
        return [(k, getattr(self, k)) for k in CONSTRAINT_CONFIGS if getattr(self, k).enabled]


def _type_doc() -> str:
    return "; ".join(f"{name}: {cls.summary}" for name, cls in TASK_TYPES.items())


def _gain_default_doc() -> str:
    other = [f"{name}: {cls.defaults['gain']:g}" for name, cls in TASK_TYPES.items()
             if "gain" in cls.defaults]
    return "1" + (f" ({', '.join(other)})" if other else "")


#: the keys of a level entry (``TaskSpec``'s fields, in order); a task type reads its own
#: ``config_keys`` of them
TASK_KEYS = ("type", "weight", "gain", "arms", "target")


def task_class(name: Any, path: str) -> type[Task]:
    """The registered task class of type ``name`` (``tasks.TASK_TYPES``); ``path``: the
    key path of the entry's ``type``, named by the ConfigError of an unknown type."""
    return TASK_TYPES[_R.choice(name, path, tuple(TASK_TYPES))]


@dataclass(frozen=True)
class TaskSpec:
    """One task of an hqp priority level (a level may also be written as one task, and a
    task as its type alone: ``levels: [ee_pose, [repulsion_joint, posture]]``)."""

    # the types, and which of these keys each reads, are those of ``tasks.TASK_TYPES``

    type: str = key(doc=_type_doc(), allowed=tuple(TASK_TYPES), example="posture")
    weight: float = key(1.0, "weight of this task among the tasks of its level", gt=0)
    gain: float = key(
        1.0, "posture: the gain [1/s]; repulsion_cartesian: k of the target velocity k dp0 "
        "[m^2/s per 1/CSF unit]; unused by the other types", gt=0,
        default_doc=_gain_default_doc())
    arms: tuple[str, ...] | None = key(
        None, "the arms of an ee_pose task (one name or a list)", type="string|names|null",
        default_doc="every arm")
    target: str | tuple[float, ...] = key(
        "neutral", "posture target: neutral (the robot file's q_neutral) or one value per "
        "controlled joint", type="string|vector", allowed=("neutral",), unit="rad")

    @classmethod
    def from_config(cls, d: Any, path: str) -> TaskSpec:
        if isinstance(d, str):
            d = {"type": d}
        d = _mapping(d, path, TASK_KEYS)
        if "type" not in d:
            raise ConfigError(cr.join(path, "type"), f"missing; one of {', '.join(TASK_TYPES)}")
        typ = d["type"]
        defaults = task_class(typ, cr.join(path, "type")).defaults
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
        default_gain = float(defaults.get("gain", 1.0))
        weight = _R.get_float(d, "weight", path, 1.0, gt=0.0)
        return cls(typ, weight, _R.get_float(d, "gain", path, default_gain, gt=0.0), arms, target)

    @property
    def role(self) -> str:
        """The type's role in the level rules (``Task.role``: ``"ee"``, ``"repulsion"``, "")."""
        cls = TASK_TYPES.get(self.type)
        return "" if cls is None else cls.role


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
    ee_levels = [i for i, lv in enumerate(levels) for t in lv if t.role == "ee"]
    rep_levels = [i for i, lv in enumerate(levels) for t in lv if t.role == "repulsion"]
    if ee_levels and rep_levels and max(ee_levels) >= min(rep_levels):
        raise ConfigError(path, f"every ee_pose task must be on a level above every repulsion "
                          f"task (ee_pose on levels {ee_levels}, repulsion on {rep_levels})")
    seen: set[str] = set()
    for i, lv in enumerate(levels):
        for j, t in enumerate(lv):
            if t.role == "ee":
                key = ",".join(t.arms) if t.arms else "*"
                if key in seen or (seen and (key == "*" or "*" in seen)):
                    raise ConfigError(cr.join(cr.join(path, i), j),
                                      "each arm may have only one ee_pose task")
                seen.add(key)
    return tuple(levels)


@dataclass(frozen=True)
class HqpConfig:
    """The task-priority QP controller (``hqp.py``): one QP per priority level, each solved
    in the null space of the levels above, with hard joint position and velocity limits and
    the safety constraints (``constraints``) at every level."""

    period_s: float = _period_key()
    ee_gain: tuple[float, ...] = _ee_gain_key()
    levels: tuple[tuple[TaskSpec, ...], ...] = key(
        DEFAULT_LEVELS, "priority levels, highest first; each a list of tasks (or one task); "
        "every ee_pose task on a level above every repulsion task, one ee_pose task per arm",
        type="list", default_doc="[[ee_pose], [repulsion_joint, {type: posture, weight: "
        "0.01}]]")
    backend: str = key("proxsuite", "QP solver of the levels: proxsuite, daqp, or "
                       "qpsolvers-<solver> for a solver qpsolvers finds installed "
                       "(qpsolvers-osqp, ...)")
    position_margin: float = key(0.01, "margin kept from the joint position limits",
                                 unit="rad", ge=0)
    position_gain: float = key(1.0, "fraction of the remaining distance to a position limit "
                               "that one period may cover", gt=0, le=1)
    velocity_scale: float = key(1.0, "fraction of the robot's qdot_max used as the velocity "
                                "bound", gt=0, le=1)
    regularization: float = key(1e-9, "lambda of lambda |qdot|^2 added to every level (keeps "
                                "its Hessian positive definite)", ge=0)
    eps_abs: float = key(1e-7, "absolute tolerance of the QP solver", gt=0)
    max_iter: int = key(200, "iteration cap of the QP solver per level", ge=1, le=1_000_000)
    shortcut: bool = key(True, "skip the solver when a level's unconstrained minimiser is "
                         "feasible, and solve levels with <= 2 free variables by exact "
                         "active-set enumeration (both exact)")
    constraints: ConstraintsConfig = key(doc="hard safety constraints: rows G qdot <= h on "
                                         "every level", factory=ConstraintsConfig)
    escape: EscapeConfig = key(doc="escape planner for fast sources", factory=EscapeConfig)
    evasion: EvasionConfig = key(doc="evasive displacements", factory=EvasionConfig)
    relaxation: RelaxationConfig = key(doc="task relaxation m(SF)", factory=RelaxationConfig)
    recovery: RecoveryConfig = key(doc="task recovery", factory=RecoveryConfig)
    failsafe: FailSafeConfig = key(doc="protective stops", factory=FailSafeConfig)

    @classmethod
    def from_config(cls, d: dict | None, path: str = "controller") -> HqpConfig:

        d = _mapping(d, path, ("type", "ee_gain", "levels", "backend",
                               "position_margin", "position_gain", "velocity_scale",
                               "regularization", "eps_abs", "max_iter", "shortcut",
                               "constraints", "escape", *_NESTED), _PERIOD)
        backend = _backend(d, "backend", path, "proxsuite")
        position_gain = _R.get_float(d, "position_gain", path, 1.0, gt=0.0, le=1.0)
        velocity_scale = _R.get_float(d, "velocity_scale", path, 1.0, gt=0.0, le=1.0)
        # (<= 10^6: the solvers take a C int, and a tick cannot use more)
        max_iter = _R.get_int(d, "max_iter", path, 200, ge=1, le=1_000_000)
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
            escape=EscapeConfig.from_config(d.get("escape"), cr.join(path, "escape")),
            **_nested(d, path),
        )
