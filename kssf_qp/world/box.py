"""A box-shaped danger source (an obstacle, or the paper's virtual forearm of experiment #2).

The box is centred on the origin of its body frame l with edge lengths ``size`` (3,) [m]
along x, y, z of l. Its field is ``SafetyField.box(size, gamma, weighting)`` (eqs. 6-8 on
the box's 12-triangle mesh), built once at construction; the pose and twist come from a
:class:`~kssf_qp.world.motion.Motion`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from kssf_qp.config_reader import join, rewrap
from kssf_qp.errors import ConfigError
from kssf_qp.field import SafetyField
from kssf_qp.world._checks import WEIGHTINGS, as_float, as_str, as_vec3, check_keys, readonly
from kssf_qp.world.motion import Motion, Static, motion_from_config
from kssf_qp.world.rigid_source import RigidSource
from kssf_qp.world.source import BoxGeometry

#: Keys of a box source's YAML mapping.
BOX_KEYS = ("type", "name", "kind", "size", "motion", "kinetic")


class BoxSource(RigidSource):
    """Box source ``name`` of ``kind`` ("obstacle" | "human" | "self").

    ``size`` (3,) [m] > 0, ``motion`` a Motion (e.g. ``Static(T)``), ``gamma`` [m^2/s] the
    field's gamma (eq. 1, > 0), ``weighting`` "triangle" (eq. 8) | "area", ``kinetic``
    False to use the static field (eq. 7). State and true pose: :class:`RigidSource`.
    """

    def __init__(
        self,
        name: str,
        kind: str,
        size: Any,
        motion: Motion,
        gamma: float,
        weighting: str = "triangle",
        kinetic: bool = True,
    ):
        self.size = readonly(as_vec3(size, "size", positive=True))
        self.gamma = as_float(gamma, "gamma", positive=True)
        self.weighting = as_str(weighting, "weighting", WEIGHTINGS)
        super().__init__(name, kind, SafetyField.box(self.size, self.gamma, self.weighting),
                         motion, kinetic)
        self._geometry = BoxGeometry("box", self.size)

    def geometry(self) -> BoxGeometry:
        """``("box", size)``: the box centred on the body-frame origin."""
        return self._geometry

    @classmethod
    def from_config(
        cls,
        cfg: Mapping[str, Any],
        path: str,
        gamma: float,
        weighting: str = "triangle",
        kinetic: bool = True,
    ) -> BoxSource:
        """From a YAML mapping ``{type: box, name, kind: obstacle, size: [3] m, motion:
        MOTION, kinetic: bool}`` (``motion`` default: static at the world origin, see
        :func:`~kssf_qp.world.motion.motion_from_config`; ``kind`` default "obstacle";
        ``kinetic`` default the ``kinetic`` argument). Errors name ``path.<key>``."""
        check_keys(cfg, path, BOX_KEYS, required=("name", "size"))
        if cfg.get("type", "box") != "box":
            raise ConfigError(join(path, "type"), f"must be 'box' here, got {cfg['type']!r}")
        motion = (
            motion_from_config(cfg["motion"], join(path, "motion"))
            if "motion" in cfg
            else Static(np.eye(4))
        )
        try:
            return cls(
                cfg["name"], cfg.get("kind", "obstacle"), cfg["size"], motion, gamma, weighting,
                cfg.get("kinetic", kinetic),
            )  # fmt: skip
        except ConfigError as exc:
            raise rewrap(exc, path) from None
