"""General inequality rows on ``qdot``: the second kind of hard limit, next to :class:`Box`.

A :class:`Constraint` is a set of rows ``G qdot <= h`` (``G`` (m, n), ``h`` (m,)) that the
cascade of ``cascade.py`` stacks on every level, as mink's ``Limit.compute_qp_inequalities``
does. ``slack_weight`` (m,) >= 0 says which rows may be softened when no command satisfies
them all (a source faster than the arm can escape): a row with weight w > 0 may become
``G_i qdot <= h_i + s_i`` with ``s_i >= 0`` at cost ``w s_i^2``; weight 0 is a hard row.
The cascade finds the least-violating command first and then holds every lower level to
that minimal slack.

A constraint type is a class with ``name`` and
``compute_qp_inequalities(tick) -> Constraint``, where ``tick`` is the controller's tick
record (:class:`ConstraintTick`); it returns rows for the tick's state (zero rows is
fine). Units: ``qdot`` [rad/s], rows in the constraint's own unit (m/s for distance
rates, field units per s for the field barrier).
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


class Constraint(NamedTuple):
    """Rows ``G qdot <= h``: ``G`` (m, n), ``h`` (m,), ``slack_weight`` (m,) >= 0 (0: hard)."""

    G: np.ndarray
    h: np.ndarray
    slack_weight: np.ndarray

    @staticmethod
    def empty(n: int) -> Constraint:
        """No rows (one shared read-only record per n)."""
        c = _EMPTY.get(n)
        if c is None:
            arrs = (np.zeros((0, n)), np.zeros(0), np.zeros(0))
            for a in arrs:
                a.setflags(write=False)
            c = _EMPTY[n] = Constraint(*arrs)
        return c

    @property
    def m(self) -> int:
        return int(self.h.shape[0])


_EMPTY: dict[int, Constraint] = {}


def stack(constraints: list[Constraint], n: int) -> Constraint:
    """One :class:`Constraint` holding the rows of all of ``constraints`` in order."""
    cs = [c for c in constraints if c.m]
    if not cs:
        return Constraint.empty(n)
    if len(cs) == 1:
        return cs[0]
    return Constraint(np.concatenate([c.G for c in cs], axis=0),
                      np.concatenate([c.h for c in cs]),
                      np.concatenate([c.slack_weight for c in cs]))


class ConstraintTick(NamedTuple):
    """What a constraint reads at one tick: ``kin`` (Kinematics of the robot), ``q`` (n,)
    [rad], ``sources`` (the tick's :class:`~kssf_qp.world.SourceState` list, already
    screened by the fail-safe), ``period_s`` [s], ``stacked`` the sources' ``(T_wl
    (E,4,4), v_o (E,3), omega (E,3))`` in the same order, or None."""

    kin: Any
    q: np.ndarray
    sources: list
    period_s: float
    stacked: tuple | None = None


@runtime_checkable
class ConstraintLimit(Protocol):
    """A constraint type: rows for the tick, see the module docstring."""

    name: str

    def compute_qp_inequalities(self, tick: ConstraintTick) -> Constraint: ...
