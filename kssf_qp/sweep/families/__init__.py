"""Built-in scenario families: encounters drawn against the frozen robot.

``approach`` (a human-kind box flying at a link), ``reach`` (a standing human reaching a
point of the arm) and ``obstacle`` (a box sweeping through the arm). Adding a family is
one module with a :class:`~kssf_qp.sweep.families.base.Family` subclass and one line in
:data:`FAMILIES`.
"""

from __future__ import annotations

from typing import Any

from kssf_qp import config_reader as cr
from kssf_qp.sweep.families.approach import ApproachFamily
from kssf_qp.sweep.families.base import Draw, Family
from kssf_qp.sweep.families.obstacle import ObstacleFamily
from kssf_qp.sweep.families.reach import ReachFamily

FAMILIES: dict[str, type[Family]] = {
    "approach": ApproachFamily,
    "reach": ReachFamily,
    "obstacle": ObstacleFamily,
}


def family_from_config(raw: Any, path: str) -> Family:
    """The family of a sweep file's ``family`` mapping (``type`` names it)."""
    d = cr.mapping(raw, path)
    typ = cr.get_str(d, "type", path, choices=tuple(FAMILIES))
    return FAMILIES[typ](d, path)


__all__ = ["FAMILIES", "Draw", "Family", "family_from_config"]
