"""A rigid danger source: a safety field carried by a known rigid motion.

The one mechanism behind :class:`~kssf_qp.world.box.BoxSource` and
:class:`~kssf_qp.world.mesh_source.MeshSource`: ``state(t)`` and ``true_pose(t)`` come from
``motion.sample(t)`` (exact pose and twist, so the state is always valid and the true pose
is the state's), memoised for the last instant asked (the state and the ground truth of
one tick share it; a motion that hands back the same sample object, at rest, keeps the same
state object).
"""

from __future__ import annotations

import math

import numpy as np

from kssf_qp.config_reader import boolean
from kssf_qp.errors import ConfigError
from kssf_qp.field import SafetyField
from kssf_qp.world._checks import SOURCE_KINDS, as_float, as_str
from kssf_qp.world.motion import Motion
from kssf_qp.world.source import SourceState, state_factory

_isfinite = math.isfinite


class RigidSource:
    """Source ``name`` of ``kind`` ("obstacle" | "human" | "self") with ``field`` moving
    along ``motion``; ``kinetic`` False asks for the static field (eq. 7)."""

    def __init__(self, name: str, kind: str, field: SafetyField, motion: Motion,
                 kinetic: bool = True):
        self.name = as_str(name, "name")
        self.kind = as_str(kind, "kind", SOURCE_KINDS)
        if not isinstance(field, SafetyField):
            raise ConfigError("field", f"must be a kssf_qp.field.SafetyField, got {field!r}")
        if not isinstance(motion, Motion):
            raise ConfigError("motion", f"must be a Motion with sample(t), got {motion!r}")
        self.field = field
        self.motion = motion
        self.kinetic = boolean(kinetic, "kinetic")
        self._make_state = state_factory(self.name, self.kind, self.field, self.kinetic)
        self._t: float | None = None
        self._sample = None
        self._state: SourceState | None = None

    def state(self, t: float) -> SourceState:
        """Pose, twist and field at ``t`` [s] (always valid: the motion is known exactly).

        ``t`` must be a finite real number (ConfigError naming ``t`` otherwise); a finite
        Python float, what the simulator passes, takes a check-free path."""
        if t.__class__ is not float or not _isfinite(t):
            t = as_float(t, "t")
        if t != self._t:
            s = self.motion.sample(t)
            if s is not self._sample:
                self._state = self._make_state(s.T_wl, s.v_o, s.omega)
                self._sample = s
            self._t = t
        return self._state

    def true_pose(self, t: float) -> np.ndarray:
        """The true world pose ``T_wl`` (4,4) at ``t`` [s] (same as ``state(t).T_wl``)."""
        return self.state(t).T_wl
