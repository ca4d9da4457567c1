"""Robot YAML schema (``robots/*.yaml``): parsing and structural validation.

This module checks the *shape* of the file (known keys, types, finite numbers, allowed
choices) and returns a frozen :class:`RobotConfig`. Names that can only be checked against the
URDF (joints, frames, links) are checked by :mod:`kssf_qp.robot.model`, which raises through
:func:`config_error` so that every message has the same form::

    robots/baxter.yaml: arms.left.ee_frame: unknown frame 'x'; known: left_gripper, ...

Schema (``?`` = optional, defaults in brackets)::

    name: str
    urdf: str                        # relative to example-robot-data's robots folder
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

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from kssf_qp.errors import ConfigError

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
    geometry: str = "visual"
    gamma: float = DEFAULT_GAMMA
    weighting: str = "triangle"
    link_sources: tuple[str, ...] | None = None
    merge: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    acting: Mapping[str, tuple[str, ...]] | None = None
    exclude_pairs: tuple[tuple[str, str], ...] = ()
    touch_margin_m: float = DEFAULT_TOUCH_MARGIN_M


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


class _Reader:
    """Typed accessors that raise :class:`ConfigError` naming ``source: key.path``."""

    def __init__(self, source: str):
        self.source = source

    def err(self, key: str, message: str) -> ConfigError:
        return config_error(self.source, key, message)

    def mapping(self, value: Any, key: str, allowed: tuple[str, ...] | None) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise self.err(key or "<top>", f"must be a mapping, got {type(value).__name__}")
        for k in value:
            if not isinstance(k, str):
                raise self.err(key or "<top>", f"keys must be strings, got {k!r}")
            if allowed is not None and k not in allowed:
                raise self.err(
                    f"{key}.{k}" if key else k,
                    f"unknown key; allowed: {', '.join(allowed)}",
                )
        return dict(value)

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.err(key, f"must be a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, key: str, *, lo: float | None = None, strict: bool = False):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.err(key, f"must be a number, got {value!r}")
        x = float(value)
        if not math.isfinite(x):
            raise self.err(key, f"must be finite, got {value!r}")
        if lo is not None and (x <= lo if strict else x < lo):
            raise self.err(key, f"must be {'>' if strict else '>='} {lo:g}, got {value!r}")
        return x

    def choice(self, value: Any, key: str, allowed: tuple[str, ...]) -> str:
        if value not in allowed:
            raise self.err(key, f"must be one of {', '.join(allowed)}, got {value!r}")
        return value

    def string_list(self, value: Any, key: str, *, unique: bool = True) -> tuple[str, ...]:
        if not isinstance(value, list | tuple):
            raise self.err(key, f"must be a list of names, got {type(value).__name__}")
        out = tuple(self.string(v, f"{key}[{i}]") for i, v in enumerate(value))
        if unique and len(set(out)) != len(out):
            dup = sorted({n for n in out if out.count(n) > 1})
            raise self.err(key, f"duplicate names: {', '.join(dup)}")
        return out

    def number_map(self, value: Any, key: str, **kw) -> dict[str, float]:
        m = self.mapping(value, key, None)
        return {k: self.number(v, f"{key}.{k}", **kw) for k, v in m.items()}


_TOP_KEYS = (
    "name",
    "urdf",
    "controlled_joints",
    "locked_joints",
    "q_neutral",
    "limits",
    "arms",
    "control_points",
    "link_sources",
    "self_collision",
)


def parse_robot_config(doc: Any, source: str = "<robot yaml>") -> RobotConfig:
    """Validate the structure of a loaded robot YAML document; see the module docstring."""
    r = _Reader(source)
    top = r.mapping(doc, "", _TOP_KEYS)
    for req in ("name", "urdf", "controlled_joints", "arms"):
        if req not in top:
            raise r.err(req, "required key missing")
    name = r.string(top["name"], "name")
    urdf = r.string(top["urdf"], "urdf")
    controlled = r.string_list(top["controlled_joints"], "controlled_joints")
    if not controlled:
        raise r.err("controlled_joints", "must list at least one joint")
    locked = r.number_map(top.get("locked_joints") or {}, "locked_joints")
    both = sorted(set(locked) & set(controlled))
    if both:
        raise r.err("locked_joints", f"joints both controlled and locked: {', '.join(both)}")
    q_neutral = r.number_map(top.get("q_neutral") or {}, "q_neutral")

    limits = r.mapping(top.get("limits") or {}, "limits", ("q_min", "q_max", "qdot_max"))
    q_min = r.number_map(limits.get("q_min") or {}, "limits.q_min")
    q_max = r.number_map(limits.get("q_max") or {}, "limits.q_max")
    qdot_max = r.number_map(limits.get("qdot_max") or {}, "limits.qdot_max", lo=0.0, strict=True)

    arms_doc = r.mapping(top["arms"], "arms", None)
    if not arms_doc:
        raise r.err("arms", "must define at least one arm")
    arms = []
    seen_joints: dict[str, str] = {}
    for arm_name, arm_doc in arms_doc.items():
        key = f"arms.{arm_name}"
        a = r.mapping(arm_doc, key, ("joints", "ee_frame"))
        for req in ("joints", "ee_frame"):
            if req not in a:
                raise r.err(f"{key}.{req}", "required key missing")
        joints = r.string_list(a["joints"], f"{key}.joints")
        if not joints:
            raise r.err(f"{key}.joints", "must list at least one joint")
        for i, j in enumerate(joints):
            if j not in controlled:
                raise r.err(
                    f"{key}.joints[{i}]",
                    f"{j!r} is not a controlled joint; controlled: {', '.join(controlled)}",
                )
            if j in seen_joints:
                raise r.err(f"{key}.joints[{i}]", f"{j!r} already belongs to arm {seen_joints[j]}")
            seen_joints[j] = arm_name
        arms.append(ArmConfig(arm_name, joints, r.string(a["ee_frame"], f"{key}.ee_frame")))

    cp_doc = r.mapping(top.get("control_points") or {}, "control_points", ("com", "points"))
    com = r.choice(cp_doc.get("com", "link"), "control_points.com", COM_KINDS)
    points = None
    if cp_doc.get("points") is not None:
        if not isinstance(cp_doc["points"], list):
            raise r.err("control_points.points", "must be a list or null")
        pts = []
        for i, p in enumerate(cp_doc["points"]):
            key = f"control_points.points[{i}]"
            d = r.mapping(p, key, ("name", "link", "frame", "offset"))
            nm = r.string(d["name"], f"{key}.name") if "name" in d else None
            if "link" in d:
                if "frame" in d or "offset" in d:
                    raise r.err(key, "give either 'link' (its COM) or 'frame' + 'offset', not both")
                pts.append(ControlPointConfig(nm, link=r.string(d["link"], f"{key}.link"), key=key))
            elif "frame" in d:
                off = d.get("offset", [0.0, 0.0, 0.0])
                if not isinstance(off, list | tuple) or len(off) != 3:
                    raise r.err(f"{key}.offset", f"must be a list of 3 numbers [m], got {off!r}")
                offset = tuple(r.number(x, f"{key}.offset[{k}]") for k, x in enumerate(off))
                if nm is None:
                    raise r.err(f"{key}.name", "required for a frame + offset point")
                pts.append(
                    ControlPointConfig(
                        nm, frame=r.string(d["frame"], f"{key}.frame"), offset=offset, key=key
                    )
                )
            else:
                raise r.err(key, "needs 'link' (its COM) or 'frame' (+ 'offset')")
        names = [p.name for p in pts if p.name]
        if len(set(names)) != len(names):
            raise r.err("control_points.points", "duplicate control point names")
        points = tuple(pts)

    ls_doc = r.mapping(
        top.get("link_sources") or {},
        "link_sources",
        ("geometry", "gamma", "weighting", "links", "merge"),
    )
    geometry = r.choice(ls_doc.get("geometry", "visual"), "link_sources.geometry", GEOMETRY_KINDS)
    gamma = r.number(ls_doc.get("gamma", DEFAULT_GAMMA), "link_sources.gamma", lo=0.0, strict=True)
    weighting = r.choice(ls_doc.get("weighting", "triangle"), "link_sources.weighting", WEIGHTINGS)
    links = None
    if ls_doc.get("links") is not None:
        links = r.string_list(ls_doc["links"], "link_sources.links")
    merge_doc = r.mapping(ls_doc.get("merge") or {}, "link_sources.merge", None)
    merge = {k: r.string_list(v, f"link_sources.merge.{k}") for k, v in merge_doc.items()}

    sc_doc = r.mapping(
        top.get("self_collision") or {},
        "self_collision",
        ("acting", "exclude_pairs", "touch_margin_m"),
    )
    acting = None
    if sc_doc.get("acting") is not None:
        ad = r.mapping(sc_doc["acting"], "self_collision.acting", None)
        arm_names = [a.name for a in arms]
        acting = {}
        for k, v in ad.items():
            if k not in arm_names:
                raise r.err(
                    f"self_collision.acting.{k}",
                    f"unknown arm; known: {', '.join(arm_names)}",
                )
            acting[k] = r.string_list(v, f"self_collision.acting.{k}")
    pairs = []
    ep = sc_doc.get("exclude_pairs") or []
    if not isinstance(ep, list):
        raise r.err("self_collision.exclude_pairs", "must be a list of [link, link] pairs")
    for i, p in enumerate(ep):
        key = f"self_collision.exclude_pairs[{i}]"
        if not isinstance(p, list | tuple) or len(p) != 2:
            raise r.err(key, f"must be a pair [link, link], got {p!r}")
        pairs.append((r.string(p[0], f"{key}[0]"), r.string(p[1], f"{key}[1]")))
    margin = r.number(
        sc_doc.get("touch_margin_m", DEFAULT_TOUCH_MARGIN_M),
        "self_collision.touch_margin_m",
        lo=0.0,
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
        geometry=geometry,
        gamma=gamma,
        weighting=weighting,
        link_sources=links,
        merge=merge,
        acting=acting,
        exclude_pairs=tuple(pairs),
        touch_margin_m=margin,
    )


def load_robot_config(path: str | Path, overrides: Mapping[str, Any] | None = None) -> RobotConfig:
    """Read and validate a robot YAML file; ``overrides`` is deep-merged over the file first.

    Errors name the file and the key path. A missing or unparsable file is a ConfigError too.
    """
    p = Path(path)
    source = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, f"cannot read robot file: {exc.strerror or exc}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, f"not valid YAML: {exc}") from exc
    if doc is None:
        raise ConfigError(source, "empty robot file")
    if overrides:
        if not isinstance(doc, Mapping):
            raise config_error(source, "<top>", "must be a mapping")
        if not isinstance(overrides, Mapping):
            raise ConfigError("overrides", f"must be a mapping, got {type(overrides).__name__}")
        doc = deep_merge(doc, overrides)
    return parse_robot_config(doc, source)
