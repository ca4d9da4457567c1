"""The constraint types of hqp's ``constraints:`` block, one line each: type name -> the
function building its :class:`~kssf_qp.controllers.limits.ConstraintLimit` from the robot
and the type's config record (``controllers/config.py``, ``CONSTRAINT_CONFIGS``).

Adding a constraint type: one file in ``limits/`` with a class that has ``name`` and
``compute_qp_inequalities(tick) -> Constraint``, its config record in
``CONSTRAINT_CONFIGS``, and one line here.
"""

from __future__ import annotations

from typing import Any


def _distance(robot: Any, cfg: Any):
    from kssf_qp.controllers.limits.distance import DistanceLimit
    from kssf_qp.errors import RobotDataError

    if getattr(robot, "capsules", None) is None:
        raise RobotDataError(f"{getattr(robot, 'name', 'robot')}: no capsule geometry for the "
                             "distance constraints (constraints.distance.enabled: false to "
                             "run without them)")
    return DistanceLimit(robot, cfg.d_s, cfg.d_i, cfg.xi, cfg.sources, cfg.slack_weight,
                         lookahead_s=cfg.lookahead_s)


def _field_barrier(robot: Any, cfg: Any):
    from kssf_qp.controllers.limits.field_barrier import FieldBarrierLimit

    return FieldBarrierLimit(robot, cfg.radius_m, cfg.alpha, cfg.influence_m, cfg.sources,
                             cfg.slack_weight, cfg.kinetic)


CONSTRAINT_TYPES = {"distance": _distance, "field_barrier": _field_barrier}


def build_constraints(robot: Any, constraints_cfg: Any) -> list:
    """The enabled constraint types of a ``ConstraintsConfig``, built for ``robot``."""
    return [CONSTRAINT_TYPES[name](robot, cfg) for name, cfg in constraints_cfg.enabled()]
