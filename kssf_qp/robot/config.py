"""Robot file schema (``kssf_qp/data/robots/*.yaml``, or any file): parsing and validation.

This module checks the *shape* of the file (known keys, types, finite numbers, allowed
choices) and returns a frozen :class:`RobotConfig`. Names that can only be checked against the
URDF (joints, frames, links) are checked by :mod:`kssf_qp.robot.model`, which raises through
:func:`config_error` so that every message has the same form::

    robots/baxter.yaml: arms.left.ee_frame: unknown frame 'x'; known: left_gripper, ...

Schema (``?`` = optional, defaults in brackets)::

    name: str
    urdf: str                        # the URDF: package://PKG/PATH (found in package_dirs),
                                     # or a path, relative to this robot file's folder
    package_dirs?: [str]             # folders that hold ROS packages (PKG/...), relative to
                                     # this file; example-robot-data's is always searched
    controlled_joints: [str]         # the q vector is these joints, in the URDF (model) order
    locked_joints?: {joint: float}   # values [rad|m] for joints held fixed; every other joint
                                     # that is not controlled is locked at its neutral value
    q_neutral?: {joint: float}       # neutral posture [rad]; unlisted joints: 0 clipped to limits
    limits?:
      q_min?: {joint: float}         # [rad] overrides of the URDF lower limits
      q_max?: {joint: float}         # [rad]
      qdot_max?: {joint: float}      # [rad/s] overrides of the URDF velocity limits (> 0)
    arms: {arm_name: {joints: [str], ee_frame: str}}
    control_points?:
      com?: link | joint             # [link] default points: COM of the link's own URDF
                                     # inertial, or of everything rigid with the joint
      points?: null | [ {name?: str, link: str} | {name: str, frame: str, offset: [x,y,z]} ]
      extra?: null | [ ...as points... ]   # added to the defaults (or to points)
    link_sources?:
      geometry?: visual | collision  # [visual] which URDF geometry becomes the field mesh
      gamma?: float > 0              # [2.75] eq. 2 / sec. 4.1
      weighting?: triangle | area    # [triangle] eq. 8
      links?: null | [str]           # [null = every moving arm link that has geometry]
      merge?: {link: [str]}          # extra links (rigid with the same joint) baked in
    self_collision?:
      acting?: {arm: [arm | link_source_name]}   # [dual arm: every other arm]
      exclude_pairs?: [[link, link]]             # ignored by the ground-truth self distance
      touch_margin_m?: float >= 0                # [0.001] pairs closer at q_neutral: excluded
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kssf_qp import config_reader as cr
from kssf_qp.errors import ConfigError
from kssf_qp.yaml_file import read_yaml

GEOMETRY_KINDS = ("visual", "collision")
WEIGHTINGS = ("triangle", "area")
COM_KINDS = ("link", "joint")
DEFAULT_GAMMA = 2.75
DEFAULT_TOUCH_MARGIN_M = 1e-3


@dataclass(frozen=True)
class ArmConfig:
    """One arm: its joints (names, a subset of the controlled joints) and EE frame name."""

    name: str
    joints: tuple[str, ...]
    ee_frame: str


@dataclass(frozen=True)
class ControlPointConfig:
    """A control point: the COM of ``link`` (``frame`` is None) or ``frame`` + ``offset`` [m]."""

    name: str | None
    link: str | None = None
    frame: str | None = None
    offset: tuple[float, float, float] | None = None
    key: str = ""  #: key path of this entry, for error messages


@dataclass(frozen=True)
class RobotConfig:
    """A validated robot YAML file. ``source`` is the file name used in error messages."""

    source: str
    name: str
    urdf: str
    controlled_joints: tuple[str, ...]
    locked_joints: Mapping[str, float]
    q_neutral: Mapping[str, float]
    q_min: Mapping[str, float]
    q_max: Mapping[str, float]
    qdot_max: Mapping[str, float]
    arms: tuple[ArmConfig, ...]
    com: str = "link"
    control_points: tuple[ControlPointConfig, ...] | None = None
    extra_points: tuple[ControlPointConfig, ...] = ()
    geometry: str = "visual"
    gamma: float = DEFAULT_GAMMA
    weighting: str = "triangle"
    link_sources: tuple[str, ...] | None = None
    merge: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    acting: Mapping[str, tuple[str, ...]] | None = None
    exclude_pairs: tuple[tuple[str, str], ...] = ()
    touch_margin_m: float = DEFAULT_TOUCH_MARGIN_M
    package_dirs: tuple[str, ...] = ()
    base_dir: Path | None = None  #: folder the relative paths are resolved against


def config_error(source: str, key: str, message: str) -> ConfigError:
    """A :class:`ConfigError` whose text reads ``<source>: <key>: <message>``."""
    return ConfigError(f"{source}: {key}" if source else key, message)


def deep_merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in: mappings merge recursively, other values replace."""
    out = dict(base)
    for k, v in overrides.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


#: The robot schema's message texts (errors are raised with key paths; the file name is put
#: in front by :func:`parse_robot_config`).
_R = cr.Reader(
    top="<top>",
    string_keys=True,
    missing_key="required key missing",
    shown="{raw!r}",
    choice_error="must be one of {allowed}, got {raw!r}",
    bad_entry=None,
)


def _string_list(value: Any, key: str, *, unique: bool = True) -> tuple[str, ...]:
    """A list of non-empty names (no duplicates if ``unique``)."""
    if not isinstance(value, list | tuple):
        raise ConfigError(key, f"must be a list of names, got {type(value).__name__}")
    out = tuple(_R.string(v, cr.join(key, i)) for i, v in enumerate(value))
    if unique and len(set(out)) != len(out):
        dup = sorted({n for n in out if out.count(n) > 1})
        raise ConfigError(key, f"duplicate names: {', '.join(dup)}")
    return out


def _number_map(value: Any, key: str, **bounds: float) -> dict[str, float]:
    """A mapping name -> finite number (with ``bounds`` as in :meth:`Reader.number`)."""
    m = _R.mapping(value, key)
    return {k: _R.number(v, cr.join(key, k), **bounds) for k, v in m.items()}


_TOP_KEYS = (
    "name",
    "urdf",
    "package_dirs",
    "controlled_joints",
    "locked_joints",
    "q_neutral",
    "limits",
    "arms",
    "control_points",
    "link_sources",
    "self_collision",
)


def parse_robot_config(
    doc: Any, source: str = "<robot yaml>", base_dir: str | Path | None = None
) -> RobotConfig:
    """Validate the structure of a loaded robot YAML document; see the module docstring.

    ``base_dir``: the folder relative ``urdf`` and ``package_dirs`` are resolved against
    (the robot file's; None: the working directory). Errors read
    ``<source>: <key path>: <message>`` (as :func:`config_error`'s)."""
    try:
        return _parse(doc, source, None if base_dir is None else Path(base_dir))
    except ConfigError as exc:
        raise config_error(source, exc.path, exc.message) from None



def _points(cp_doc: dict, which: str) -> tuple[ControlPointConfig, ...]:
    """The list ``control_points.<which>`` (``points`` or ``extra``) as point configs."""
    if not isinstance(cp_doc[which], list):
        raise ConfigError(f"control_points.{which}", "must be a list or null")
    pts = []
    for i, p in enumerate(cp_doc[which]):
        key = f"control_points.{which}[{i}]"
        d = _R.check_keys(p, key, ("name", "link", "frame", "offset"))
        nm = _R.string(d["name"], f"{key}.name") if "name" in d else None
        if "link" in d:
            if "frame" in d or "offset" in d:
                raise ConfigError(
                    key, "give either 'link' (its COM) or 'frame' + 'offset', not both"
                )
            link = _R.string(d["link"], f"{key}.link")
            pts.append(ControlPointConfig(nm, link=link, key=key))
        elif "frame" in d:
            off = d.get("offset", [0.0, 0.0, 0.0])
            offset = tuple(_R.vector(off, f"{key}.offset", 3, unit="m").tolist())
            if nm is None:
                raise ConfigError(f"{key}.name", "required for a frame + offset point")
            pts.append(
                ControlPointConfig(
                    nm, frame=_R.string(d["frame"], f"{key}.frame"), offset=offset, key=key
                )
            )
        else:
            raise ConfigError(key, "needs 'link' (its COM) or 'frame' (+ 'offset')")
    return tuple(pts)


def _parse(doc: Any, source: str, base_dir: Path | None) -> RobotConfig:
    top = _R.check_keys(doc, "", _TOP_KEYS, required=("name", "urdf", "controlled_joints", "arms"))
    name = _R.string(top["name"], "name")
    urdf = _R.string(top["urdf"], "urdf")
    package_dirs = _string_list(top.get("package_dirs") or [], "package_dirs")
    controlled = _string_list(top["controlled_joints"], "controlled_joints")
    if not controlled:
        raise ConfigError("controlled_joints", "must list at least one joint")
    locked = _number_map(top.get("locked_joints") or {}, "locked_joints")
    both = sorted(set(locked) & set(controlled))
    if both:
        raise ConfigError("locked_joints", f"joints both controlled and locked: {', '.join(both)}")
    q_neutral = _number_map(top.get("q_neutral") or {}, "q_neutral")

    limits = _R.check_keys(top.get("limits") or {}, "limits", ("q_min", "q_max", "qdot_max"))
    q_min = _number_map(limits.get("q_min") or {}, "limits.q_min")
    q_max = _number_map(limits.get("q_max") or {}, "limits.q_max")
    qdot_max = _number_map(limits.get("qdot_max") or {}, "limits.qdot_max", gt=0.0)

    arms_doc = _R.mapping(top["arms"], "arms")
    if not arms_doc:
        raise ConfigError("arms", "must define at least one arm")
    arms = []
    seen_joints: dict[str, str] = {}
    for arm_name, arm_doc in arms_doc.items():
        key = f"arms.{arm_name}"
        a = _R.check_keys(arm_doc, key, ("joints", "ee_frame"), required=("joints", "ee_frame"))
        joints = _string_list(a["joints"], f"{key}.joints")
        if not joints:
            raise ConfigError(f"{key}.joints", "must list at least one joint")
        for i, j in enumerate(joints):
            if j not in controlled:
                raise ConfigError(
                    f"{key}.joints[{i}]",
                    f"{j!r} is not a controlled joint; controlled: {', '.join(controlled)}",
                )
            if j in seen_joints:
                raise ConfigError(
                    f"{key}.joints[{i}]", f"{j!r} already belongs to arm {seen_joints[j]}"
                )
            seen_joints[j] = arm_name
        arms.append(ArmConfig(arm_name, joints, _R.string(a["ee_frame"], f"{key}.ee_frame")))

    cp_doc = _R.check_keys(top.get("control_points") or {}, "control_points",
                           ("com", "points", "extra"))
    com = _R.choice(cp_doc.get("com", "link"), "control_points.com", COM_KINDS)
    points = _points(cp_doc, "points") if cp_doc.get("points") is not None else None
    extra = _points(cp_doc, "extra") if cp_doc.get("extra") is not None else ()
    names = [p.name for p in (*(points or ()), *extra) if p.name]
    if len(set(names)) != len(names):
        raise ConfigError("control_points", "duplicate control point names")

    ls_doc = _R.check_keys(
        top.get("link_sources") or {},
        "link_sources",
        ("geometry", "gamma", "weighting", "links", "merge"),
    )
    geometry = _R.choice(ls_doc.get("geometry", "visual"), "link_sources.geometry", GEOMETRY_KINDS)
    gamma = _R.number(ls_doc.get("gamma", DEFAULT_GAMMA), "link_sources.gamma", gt=0.0)
    weighting = _R.choice(ls_doc.get("weighting", "triangle"), "link_sources.weighting", WEIGHTINGS)
    links = None
    if ls_doc.get("links") is not None:
        links = _string_list(ls_doc["links"], "link_sources.links")
    merge_doc = _R.mapping(ls_doc.get("merge") or {}, "link_sources.merge")
    merge = {k: _string_list(v, f"link_sources.merge.{k}") for k, v in merge_doc.items()}

    sc_doc = _R.check_keys(
        top.get("self_collision") or {},
        "self_collision",
        ("acting", "exclude_pairs", "touch_margin_m"),
    )
    acting = None
    if sc_doc.get("acting") is not None:
        ad = _R.mapping(sc_doc["acting"], "self_collision.acting")
        arm_names = [a.name for a in arms]
        acting = {}
        for k, v in ad.items():
            if k not in arm_names:
                raise ConfigError(
                    f"self_collision.acting.{k}",
                    f"unknown arm; known: {', '.join(arm_names)}",
                )
            acting[k] = _string_list(v, f"self_collision.acting.{k}")
    pairs = []
    ep = sc_doc.get("exclude_pairs") or []
    if not isinstance(ep, list):
        raise ConfigError("self_collision.exclude_pairs", "must be a list of [link, link] pairs")
    for i, p in enumerate(ep):
        key = f"self_collision.exclude_pairs[{i}]"
        if not isinstance(p, list | tuple) or len(p) != 2:
            raise ConfigError(key, f"must be a pair [link, link], got {p!r}")
        pairs.append((_R.string(p[0], f"{key}[0]"), _R.string(p[1], f"{key}[1]")))
    margin = _R.number(
        sc_doc.get("touch_margin_m", DEFAULT_TOUCH_MARGIN_M),
        "self_collision.touch_margin_m",
        ge=0.0,
    )

    return RobotConfig(
        source=source,
        name=name,
        urdf=urdf,
        controlled_joints=controlled,
        locked_joints=locked,
        q_neutral=q_neutral,
        q_min=q_min,
        q_max=q_max,
        qdot_max=qdot_max,
        arms=tuple(arms),
        com=com,
        control_points=points,
        extra_points=extra,
        geometry=geometry,
        gamma=gamma,
        weighting=weighting,
        link_sources=links,
        merge=merge,
        acting=acting,
        exclude_pairs=tuple(pairs),
        touch_margin_m=margin,
        package_dirs=package_dirs,
        base_dir=base_dir,
    )


def load_robot_config(path: str | Path, overrides: Mapping[str, Any] | None = None) -> RobotConfig:
    """Read and validate a robot YAML file; ``overrides`` is deep-merged over the file first.

    Errors name the file and the key path. A missing or unparsable file is a ConfigError too.
    """
    source = str(path)
    doc = read_yaml(path, "robot file")  # (an empty file is refused there)
    if overrides:
        if not isinstance(doc, Mapping):
            raise config_error(source, "<top>", "must be a mapping")
        if not isinstance(overrides, Mapping):
            raise ConfigError("overrides", f"must be a mapping, got {type(overrides).__name__}")
        doc = deep_merge(doc, overrides)
    return parse_robot_config(doc, source, Path(path).resolve().parent)
