"""Box bounds ``lower <= qdot <= upper`` and their intersection."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Box(NamedTuple):
    """``lower`` (n,), ``upper`` (n,) bounds on ``qdot`` [rad/s]."""

    lower: np.ndarray
    upper: np.ndarray


def intersect(velocity: Box, position: Box) -> Box:
    """Intersection of the velocity box (always containing 0) with the position box.

    The position box may lie outside the velocity box (a joint farther than one period
    of full speed inside its margin band); the result is then the velocity bound
    nearest to it, so the box is never empty: ``lower <= upper`` always holds.
    """
    lo = np.minimum(np.maximum(velocity.lower, position.lower), velocity.upper)
    hi = np.maximum(np.minimum(velocity.upper, position.upper), velocity.lower)
    hi = np.maximum(hi, lo)
    return Box(lo, hi)
