"""What every danger source hands the controller: its state at an instant, and its shape.

Contract (docs/ARCHITECTURE.md, ``kssf_qp.world``): a source is a rigid body with body
frame l. At time t it reports ``T_wl`` (4,4) mapping l to the world w, the world-frame
velocity ``v_o`` (3,) [m/s] of the origin of l and its angular velocity ``omega`` (3,)
[rad/s] in w. These are the quantities of the paper's eqs. 3-4 (the source's local
position and velocity of a point P). ``kinetic`` False asks for the static field (eq. 7,
v = 0), the true kinetostatic one (eq. 6) otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from kssf_qp.field import SafetyField


@dataclass(frozen=True)
class SourceState:
    """One danger source at one instant, world frame.

    ``kind`` is "obstacle" | "human" | "self". ``valid`` False means the data behind the
    state is stale or was non-finite (tracker dropout, see ``kssf_qp.world.human.tracker``);
    the pose then is the last one held and must not be trusted (fail-safe).
    """

    name: str
    kind: str
    field: SafetyField
    T_wl: np.ndarray  # (4,4)
    v_o: np.ndarray  # (3,) [m/s], origin of l, world frame
    omega: np.ndarray  # (3,) [rad/s], world frame
    kinetic: bool  # False -> static field, eq. 7
    valid: bool = True


_new = object.__new__


def state_factory(name: str, kind: str, field: SafetyField, kinetic: bool):
    """A function ``make(T_wl, v_o, omega, valid=True) -> SourceState`` for one source's
    per-tick states: ``SourceState(name, kind, field, T_wl, v_o, omega, kinetic, valid)``,
    the same frozen object, built without the eight ``object.__setattr__`` calls of the
    frozen dataclass ``__init__`` (most of its cost). No checks: the sources pass their own
    validated, read-only arrays."""
    template = {"name": name, "kind": kind, "field": field, "T_wl": None, "v_o": None,
                "omega": None, "kinetic": kinetic, "valid": True}  # fmt: skip

    def make(T_wl: np.ndarray, v_o: np.ndarray, omega: np.ndarray, valid: bool = True):
        s = _new(SourceState)
        d = s.__dict__
        d.update(template)
        d["T_wl"] = T_wl
        d["v_o"] = v_o
        d["omega"] = omega
        if not valid:
            d["valid"] = False
        return s

    return make


class BoxGeometry(NamedTuple):
    """A box centred on the origin of its body frame; unpacks as ``("box", size)``."""

    kind: str  # always "box"
    size: np.ndarray  # (3,) full edge lengths along x, y, z of l [m]


class MeshGeometry(NamedTuple):
    """A triangle mesh in the body frame; unpacks as ``("mesh", vertices, faces)``."""

    kind: str  # always "mesh"
    vertices: np.ndarray  # (V,3) [m], frame l
    faces: np.ndarray  # (F,3) int


@runtime_checkable
class Source(Protocol):
    """A danger source: ``state(t)`` per tick and ``geometry()`` for coal and viz."""

    name: str
    kind: str

    def state(self, t: float) -> SourceState:
        """Pose, twist and field of the source at time ``t`` [s]."""
        ...

    def geometry(self) -> BoxGeometry | MeshGeometry:
        """Shape in the body frame: ``("box", size)`` or ``("mesh", V, F)``."""
        ...
