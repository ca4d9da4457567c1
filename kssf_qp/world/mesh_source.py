"""A danger source of any shape: the safety field of a triangle-mesh file, with a motion.

The field is ``SafetyField.from_file(file, gamma, scale, weighting)`` (eqs. 6-8 over the
mesh's triangles), built once; the mesh is expressed in the body frame l whose pose and
twist come from a :class:`~kssf_qp.world.motion.Motion`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from kssf_qp.config_reader import join, rewrap
from kssf_qp.errors import ConfigError, KssfWarning, MeshError
from kssf_qp.field import SafetyField
from kssf_qp.field.mesh_topology import edge_topology
from kssf_qp.world._checks import WEIGHTINGS, as_float, as_str, check_keys
from kssf_qp.world.motion import Motion, Static, motion_from_config
from kssf_qp.world.rigid_source import RigidSource
from kssf_qp.world.source import MeshGeometry

#: Keys of a mesh source's YAML mapping.
MESH_KEYS = ("type", "name", "kind", "file", "scale", "motion", "kinetic")


class MeshSource(RigidSource):
    """Mesh source ``name`` of ``kind`` with a prebuilt ``field`` (a ``SafetyField``).
    State and true pose: :class:`RigidSource`."""

    def __init__(
        self, name: str, kind: str, field: SafetyField, motion: Motion, kinetic: bool = True
    ):
        super().__init__(name, kind, field, motion, kinetic)
        self._geometry = MeshGeometry("mesh", field.vertices, field.faces)

    @classmethod
    def from_file(
        cls,
        name: str,
        file: str | Path,
        gamma: float,
        motion: Motion,
        kind: str = "obstacle",
        scale: float = 1.0,
        weighting: str = "triangle",
        kinetic: bool = True,
    ) -> MeshSource:
        """Build the field from a mesh file (any format trimesh reads) scaled by ``scale``
        (file units -> m). Raises ``MeshFileError``/``MeshError`` from the field layer."""
        gamma = as_float(gamma, "gamma", positive=True)
        scale = as_float(scale, "scale", positive=True)
        weighting = as_str(weighting, "weighting", WEIGHTINGS)
        field = SafetyField.from_file(str(file), gamma, scale=scale, weighting=weighting)
        return cls(name, kind, field, motion, kinetic)

    def geometry(self) -> MeshGeometry:
        """``("mesh", vertices (V,3) m, faces (F,3))``: the mesh kept by the field."""
        return self._geometry

    @classmethod
    def from_config(
        cls,
        cfg: Mapping[str, Any],
        path: str,
        gamma: float,
        weighting: str = "triangle",
        kinetic: bool = True,
        base_dir: str | Path | None = None,
    ) -> MeshSource:
        """From ``{type: mesh, name, kind: obstacle, file: PATH, scale: 1.0, motion: MOTION,
        kinetic: bool}``; a relative ``file`` is resolved against ``base_dir`` (the task
        file's folder). Errors name ``path.<key>``; a missing file names ``path.file``."""
        check_keys(cfg, path, MESH_KEYS, required=("name", "file"))
        if cfg.get("type", "mesh") != "mesh":
            raise ConfigError(join(path, "type"), f"must be 'mesh' here, got {cfg['type']!r}")
        file = Path(as_str(cfg["file"], join(path, "file")))
        if not file.is_absolute() and base_dir is not None:
            file = Path(base_dir) / file
        if not file.is_file():
            raise ConfigError(join(path, "file"), f"no such mesh file: {file}")
        motion = (
            motion_from_config(cfg["motion"], join(path, "motion"))
            if "motion" in cfg
            else Static(np.eye(4))
        )
        try:
            source = cls.from_file(
                cfg["name"], file, gamma, motion, cfg.get("kind", "obstacle"),
                cfg.get("scale", 1.0), weighting, cfg.get("kinetic", kinetic),
            )  # fmt: skip
        except ConfigError as exc:
            raise rewrap(exc, path) from None
        except MeshError as exc:
            msg = str(exc)
            raise ConfigError(join(path, "file"),
                              msg if file.name in msg else f"{file.name}: {msg}") from None
        warn_if_open(source.field, join(path, "file"), file.name)
        return source


def warn_if_open(field: SafetyField, key: str, name: str) -> None:
    """A :class:`KssfWarning` at ``key`` when the field's mesh is not a closed manifold.

    The field is the sum of its triangles' fields (eqs. 6-8): where a surface has holes it
    is weaker than the solid's, and doubled triangles count twice."""
    t = edge_topology(field.vertices, field.faces)
    if t.closed and t.manifold:
        return
    what = []
    if not t.closed:
        what.append(f"open: {t.open_edges} of {t.edges} edges border one triangle only")
    if not t.manifold:
        what.append(f"non-manifold: {t.nonmanifold_edges} edges shared by 3+ triangles")
    warnings.warn(KssfWarning(
        f"{key}: mesh {name} is not a closed surface ({'; '.join(what)}); its field sums "
        "the triangles it has, so it is weaker at holes and counts doubled faces twice"),
        stacklevel=2)
