"""The URDF a robot file names, found and loaded as Pinocchio models.

Where things are looked up (errors name the robot file and its key):

* ``urdf: package://PKG/PATH`` is ``<dir>/PKG/PATH`` for the first of the package dirs
  that has it; ``urdf: some/file.urdf`` is relative to the robot file's folder (an
  absolute path is taken as it is).
* The package dirs are, in order: the URDF's own folder (so that a mesh the URDF names by
  a relative path is found next to it), the robot file's ``package_dirs`` (relative to the
  robot file), and example-robot-data's ``share`` folder when that wheel is installed (so
  ``package://example-robot-data/robots/...`` works). Pinocchio also searches
  ``$ROS_PACKAGE_PATH``.

Continuous joints (URDF ``type="continuous"``) are read as revolute joints with the
limits [-2 pi, 2 pi] rad: Pinocchio would represent an unbounded joint by (cos, sin), two
configuration numbers for one velocity, while the controllers work on one angle per joint
and need finite bounds. The window allows two full turns, so every angle is reachable
from either direction; the robot file's ``limits`` override it like any URDF limit.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import pinocchio as pin

from kssf_qp.errors import ConfigError, RobotDataError
from kssf_qp.robot import data as robot_data
from kssf_qp.robot.config import RobotConfig, config_error

#: Limits [rad] a continuous joint gets (see the module docstring).
CONTINUOUS_LIMIT = 2.0 * math.pi

_PACKAGE = "package://"
_ERD_PACKAGE = "example-robot-data"


class UrdfModels(NamedTuple):
    """The full (unreduced) Pinocchio models of a robot file's URDF.

    ``path`` the URDF file; ``package_dirs`` the dirs its meshes were looked up in;
    ``continuous`` the names of the joints read as revolute with [-2 pi, 2 pi] limits."""

    path: Path
    package_dirs: tuple[str, ...]
    model: pin.Model
    collision: pin.GeometryModel
    visual: pin.GeometryModel
    continuous: tuple[str, ...]


def _base(cfg: RobotConfig) -> Path:
    return cfg.base_dir if cfg.base_dir is not None else Path.cwd()


def _erd_share() -> str | None:
    """example-robot-data's share folder, or None when the wheel is not installed."""
    try:
        return robot_data.package_dirs()[0]
    except RobotDataError:
        return None


def robot_package_dirs(cfg: RobotConfig) -> list[str]:
    """The robot file's ``package_dirs`` (absolute) followed by example-robot-data's."""
    src, base = cfg.source, _base(cfg)
    dirs = []
    for i, d in enumerate(cfg.package_dirs):
        p = Path(d).expanduser()
        p = p if p.is_absolute() else base / p
        if not p.is_dir():
            raise config_error(src, f"package_dirs[{i}]", f"no such folder: {p}")
        dirs.append(str(p.resolve()))
    share = _erd_share()
    if share is not None:
        dirs.append(share)
    return dirs


def resolve_urdf(cfg: RobotConfig, package_dirs: list[str]) -> Path:
    """The URDF file of ``cfg`` (see the module docstring); ConfigError at ``urdf``."""
    src, value = cfg.source, cfg.urdf
    if value.startswith(_PACKAGE):
        rest = value[len(_PACKAGE):]
        pkg = rest.split("/", 1)[0]
        for d in package_dirs:
            cand = Path(d) / rest
            if cand.is_file():
                return cand
        if pkg == _ERD_PACKAGE and _erd_share() is None:
            robot_data.robots_dir()  # raises the RobotDataError that says what to install
        raise config_error(
            src, "urdf", f"{value} not found: no folder {pkg}/ with it in the package dirs "
            f"({', '.join(package_dirs) or 'none'}); list the folder that holds {pkg}/ in "
            "package_dirs"
        )
    p = Path(value).expanduser()
    path = p if p.is_absolute() else _base(cfg) / p
    if path.is_file():
        return path
    hint = ""
    share = _erd_share()
    if share is not None and not p.is_absolute():
        erd = Path(share) / _ERD_PACKAGE / "robots" / p
        if erd.is_file():
            hint = (f"; example-robot-data has it: write "
                    f"urdf: {_PACKAGE}{_ERD_PACKAGE}/robots/{p.as_posix()}")
    raise config_error(src, "urdf", f"no such file: {path} (relative paths are relative to "
                                    f"the robot file's folder){hint}")


def _unbounded_to_revolute(xml: str, source: str) -> tuple[str, tuple[str, ...]]:
    """``xml`` with every continuous joint made revolute with [-2 pi, 2 pi] limits."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ConfigError(f"{source}: urdf", f"not valid URDF XML: {exc}") from None
    names = []
    for joint in root.iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", repr(-CONTINUOUS_LIMIT))
        limit.set("upper", repr(CONTINUOUS_LIMIT))
        names.append(joint.get("name", ""))
    if not names:
        return xml, ()
    return ET.tostring(root, encoding="unicode"), tuple(names)


_MISSING_MESH = re.compile(r"Mesh (\S+) could not be found")


def load_urdf(cfg: RobotConfig) -> UrdfModels:
    """Find and load the URDF of ``cfg`` with its collision and visual geometry."""
    src = cfg.source
    extra = robot_package_dirs(cfg)
    path = resolve_urdf(cfg, extra)
    dirs = [str(path.parent), *extra]
    try:
        xml = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise config_error(src, "urdf", f"cannot read {path}: {exc}") from None
    xml, continuous = _unbounded_to_revolute(xml, src)
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise config_error(src, "urdf", f"{path} is not a URDF Pinocchio can read: {msg}") from None
    try:
        coll = pin.buildGeomFromUrdfString(model, xml, pin.COLLISION, package_dirs=dirs)
        vis = pin.buildGeomFromUrdfString(model, xml, pin.VISUAL, package_dirs=dirs)
    except (RuntimeError, ValueError, OSError) as exc:
        msg = " ".join(str(exc).split())
        m = _MISSING_MESH.search(msg)
        if m:
            raise config_error(
                src, "package_dirs", f"mesh {m.group(1)} of {path.name} not found in the "
                f"package dirs ({', '.join(dirs)}); a relative mesh path is relative to the "
                "URDF's folder, package://PKG/... needs the folder holding PKG/ listed here"
            ) from None
        raise config_error(src, "urdf", f"cannot load the geometry of {path}: {msg}") from None
    return UrdfModels(path, tuple(dirs), model, coll, vis, continuous)
