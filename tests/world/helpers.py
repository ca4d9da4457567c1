"""Shared test helpers: independent finite-difference twists (scipy rotations, not pinocchio)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def rotvec(R: np.ndarray) -> np.ndarray:
    """log of a rotation matrix via scipy (independent of the code under test)."""
    return Rotation.from_matrix(R).as_rotvec()


def fd_twist(pose_at, t: float, h: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """Central finite-difference twist of ``pose_at(t) -> (4,4)``: (v_o, omega) world."""
    Tm, Tp = pose_at(t - h), pose_at(t + h)
    v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
    omega = rotvec(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    return v, omega


def random_pose(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    """A random rigid transform (uniform rotation, position in a cube of half-side scale)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    T[:3, 3] = rng.uniform(-scale, scale, 3)
    return T


def is_rotation(R: np.ndarray, tol: float = 1e-9) -> bool:
    return bool(np.allclose(R.T @ R, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1) < tol)
