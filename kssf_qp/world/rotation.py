"""Rotation helpers on SO(3): exponential and logarithm maps (rad).

Thin wrappers over Pinocchio's ``exp3``/``log3`` so the world layer has one place that
turns rotation vectors into matrices and back.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def exp_so3(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix (3,3) of the rotation vector ``phi`` (3,) [rad] (Rodrigues)."""
    return np.asarray(pin.exp3(np.asarray(phi, dtype=float)))


def log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) [rad], ``|phi| <= pi``, with ``exp_so3(phi) == R``."""
    return np.asarray(pin.log3(np.asarray(R, dtype=float)))
