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

from kssf_qp.errors import ConfigError
from kssf_qp.field import SafetyField
from kssf_qp.world._checks import (
    SOURCE_KINDS,
    WEIGHTINGS,
    as_bool,
    as_float,
    as_str,
    as_vec3,
    check_keys,
    join,
    readonly,
    rewrap,
)
from kssf_qp.world.motion import Motion, Static, motion_from_config
from kssf_qp.world.source import BoxGeometry, SourceState

#: Keys of a box source's YAML mapping.
BOX_KEYS = ("type", "name", "kind", "size", "motion", "kinetic")


class BoxSource:
    """Box source ``name`` of ``kind`` ("obstacle" | "human" | "self").

    ``size`` (3,) [m] > 0, ``motion`` a Motion (e.g. ``Static(T)``), ``gamma`` [m^2/s] the
    field's gamma (eq. 1, > 0), ``weighting`` "triangle" (eq. 8) | "area", ``kinetic``
    False to use the static field (eq. 7).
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
        self.name = as_str(name, "name")
        self.kind = as_str(kind, "kind", SOURCE_KINDS)
        self.size = readonly(as_vec3(size, "size", positive=True))
        if not isinstance(motion, Motion):
            raise ConfigError("motion", f"must be a Motion with sample(t), got {motion!r}")
        self.motion = motion
        self.gamma = as_float(gamma, "gamma", positive=True)
        self.weighting = as_str(weighting, "weighting", WEIGHTINGS)
        self.kinetic = as_bool(kinetic, "kinetic")
        self.field = SafetyField.box(self.size, self.gamma, self.weighting)
        self._geometry = BoxGeometry("box", self.size)
        # memo of the last instant asked (state and true_pose of one tick share it); a
        # motion that hands back the same sample (at rest) keeps the same state object
        self._t: float | None = None
        self._sample = None
        self._state: SourceState | None = None

    def _at(self, t: float) -> SourceState:
        t = as_float(t, "t")
        if t != self._t:
            s = self.motion.sample(t)
            if s is not self._sample:
                self._state = SourceState(
                    self.name, self.kind, self.field, s.T_wl, s.v_o, s.omega, self.kinetic
                )
                self._sample = s
            self._t = t
        return self._state

    def state(self, t: float) -> SourceState:
        """Pose, twist and field at ``t`` [s] (always valid: the motion is known exactly)."""
        return self._at(t)

    def true_pose(self, t: float) -> np.ndarray:
        """The true world pose ``T_wl`` (4,4) at ``t`` [s] (same as ``state(t).T_wl``)."""
        return self._at(t).T_wl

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
