"""The ``meta`` JSON of a run file: what each source, arm and control point is.

A run file (:mod:`kssf_qp.sim.run_file`) carries, next to its arrays, a JSON object
``meta`` whose entries ``sources``, ``arms`` and ``control_points`` name the columns of
``source_T`` / ``d_source``, of ``m`` and of ``cp_pos`` / ``dp0``. This module turns them
into typed records. It accepts the simulator's forms (names, ``"geometry": "box"``) as
well as full objects, and raises :class:`~kssf_qp.errors.ConfigError` whose path names the
entry (``run.meta.sources[1].geometry``) for anything malformed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kssf_qp.errors import ConfigError


@dataclass(frozen=True)
class SourceGeometry:
    """Geometry of one danger source in its body frame l [m].

    ``kind`` is ``"box"`` (``size`` (3,) full edge lengths, centred at the origin) or
    ``"mesh"`` (``vertices`` (V,3), ``faces`` (F,3) int).
    """

    kind: str
    size: np.ndarray | None = None
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class SourceMeta:
    """One danger source of a run: name, kind (``obstacle|human|self``) and geometry."""

    name: str
    kind: str
    geometry: SourceGeometry | None


@dataclass(frozen=True)
class ArmMeta:
    """One arm: its name, end-effector frame and (when known) the indices of its joints in q."""

    name: str
    ee_frame: str | None = None
    joint_idx: tuple[int, ...] = ()


@dataclass(frozen=True)
class ControlPointMeta:
    """One control point: its name and the index of its arm in ``RunData.arms`` (-1: none)."""

    name: str
    arm_index: int = -1


def parse_geometry(g: Any, where: str) -> SourceGeometry | None:
    """Parse a source geometry given as any of

    ``{"type": "box", "size": [sx, sy, sz]}``, ``{"box": [sx, sy, sz]}``,
    ``["box", [sx, sy, sz]]``, ``{"type": "mesh", "vertices": [[x,y,z],...],
    "faces": [[i,j,k],...]}``, ``["mesh", vertices, faces]`` or
    ``{"type": "mesh", "path": FILE, "scale": s}`` (read with trimesh). ``None`` -> None.
    """
    if g is None:
        return None
    if isinstance(g, list | tuple) and g:
        if g[0] == "box" and len(g) == 2:
            g = {"type": "box", "size": g[1]}
        elif g[0] == "mesh" and len(g) == 3:
            g = {"type": "mesh", "vertices": g[1], "faces": g[2]}
    if isinstance(g, dict) and "type" not in g and "box" in g:
        g = {"type": "box", "size": g["box"]}
    if not isinstance(g, dict) or g.get("type") not in ("box", "mesh"):
        raise ConfigError(
            where,
            "must be a box {'type': 'box', 'size': [sx, sy, sz]} or a mesh "
            "{'type': 'mesh', 'vertices': ..., 'faces': ...} / {'type': 'mesh', 'path': ...}, "
            f"got {str(g)[:80]}",
        )
    if g["type"] == "box":
        size = np.asarray(g.get("size", g.get("size_xyz")), dtype=float).reshape(-1)
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
            raise ConfigError(f"{where}.size", f"must be 3 finite numbers > 0 [m], got {size}")
        return SourceGeometry("box", size=size)
    if "path" in g:
        import trimesh

        try:
            mesh = trimesh.load(g["path"], force="mesh")
        except Exception as exc:  # trimesh raises many kinds
            raise ConfigError(f"{where}.path", f"cannot read mesh {g['path']!r}: {exc}") from exc
        vertices = np.asarray(mesh.vertices, dtype=float) * float(g.get("scale", 1.0))
        faces = np.asarray(mesh.faces, dtype=np.int64)
    else:
        vertices = np.asarray(g.get("vertices"), dtype=float)
        faces = np.asarray(g.get("faces"), dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.all(np.isfinite(vertices)):
        raise ConfigError(f"{where}.vertices", f"must be (V,3) finite, got {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.size == 0:
        raise ConfigError(f"{where}.faces", f"must be (F,3) with F >= 1, got {faces.shape}")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ConfigError(f"{where}.faces", f"indices must be in [0, {len(vertices)})")
    return SourceGeometry("mesh", vertices=vertices, faces=faces)


def parse_sources(items: Any, n_sources: int) -> list[SourceMeta]:
    """Parse ``meta["sources"]``: one entry per column of ``source_T`` (S entries)."""
    if not isinstance(items, list) or len(items) != n_sources:
        raise ConfigError(
            "run.meta.sources",
            f"must be a list of {n_sources} entries (one per source_T column), got "
            f"{len(items) if isinstance(items, list) else type(items).__name__}",
        )
    out = []
    for i, s in enumerate(items):
        where = f"run.meta.sources[{i}]"
        if not isinstance(s, dict) or "name" not in s:
            raise ConfigError(where, "must be an object with 'name', 'kind', 'geometry'")
        kind = str(s.get("kind", "obstacle"))
        if kind not in ("obstacle", "human", "self"):
            raise ConfigError(f"{where}.kind", f"must be obstacle|human|self, got {kind!r}")
        geo = s.get("geometry")
        if isinstance(geo, str):  # {"geometry": "box", "size": [...]} (simulator's form)
            geo = {**{k: v for k, v in s.items() if k not in ("name", "kind")}, "type": geo}
            if geo["type"] == "mesh" and "vertices" not in geo and "path" not in geo:
                geo = None  # mesh data not in the run file: drawn as a small marker
        out.append(SourceMeta(str(s["name"]), kind, parse_geometry(geo, f"{where}.geometry")))
    return out


def parse_arms(items: Any, n_arms: int) -> list[ArmMeta]:
    """Parse ``meta["arms"]``: names or objects ``{name, ee_frame, joint_idx}`` (A entries)."""
    if not isinstance(items, list) or len(items) != n_arms:
        raise ConfigError("run.meta.arms", f"must be a list of {n_arms} arms (one per column of m)")
    out = []
    for i, a in enumerate(items):
        if isinstance(a, str):
            out.append(ArmMeta(a))
        elif isinstance(a, dict) and "name" in a:
            idx = a.get("joint_idx", ())
            try:
                joint_idx = tuple(int(j) for j in idx)
            except (TypeError, ValueError) as exc:
                raise ConfigError(
                    f"run.meta.arms[{i}].joint_idx", f"must be a list of ints, got {idx}"
                ) from exc
            out.append(ArmMeta(str(a["name"]), a.get("ee_frame"), joint_idx))
        else:
            raise ConfigError(f"run.meta.arms[{i}]", "must be a name or {'name': ...}")
    return out


def parse_control_points(items: Any, n_points: int, arms: list[ArmMeta]) -> list[ControlPointMeta]:
    """Parse ``meta["control_points"]``: names or objects ``{name, arm}`` (P entries)."""
    if not isinstance(items, list) or len(items) != n_points:
        raise ConfigError(
            "run.meta.control_points",
            f"must be a list of {n_points} entries (one per cp_pos column)",
        )
    names = [a.name for a in arms]
    out = []
    for i, c in enumerate(items):
        if isinstance(c, str):
            # a bare name: the single arm, or the one arm whose name appears in it
            hits = [k for k, name in enumerate(names) if name and name in c]
            out.append(
                ControlPointMeta(c, 0 if len(arms) == 1 else (hits[0] if len(hits) == 1 else -1))
            )
        elif isinstance(c, dict) and "name" in c:
            arm = c.get("arm")
            if arm is None:
                idx = 0 if len(arms) == 1 else -1
            elif arm in names:
                idx = names.index(arm)
            else:
                raise ConfigError(
                    f"run.meta.control_points[{i}].arm", f"must be one of {names}, got {arm!r}"
                )
            out.append(ControlPointMeta(str(c["name"]), idx))
        else:
            raise ConfigError(f"run.meta.control_points[{i}]", "must be a name or {'name': ...}")
    return out


