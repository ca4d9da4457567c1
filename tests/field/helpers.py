"""Shared helpers for the field tests: seeded random meshes, robot meshes, rotations."""

from __future__ import annotations

import glob
import site
import sys
from pathlib import Path

import numpy as np
import pytest


def robots_dir() -> Path | None:
    """example-robot-data's ``robots`` folder, found without the project's robot layer."""
    for root in [*site.getsitepackages(), *sys.path]:
        hits = glob.glob(f"{root}/cmeel.prefix/share/example-robot-data/robots")
        if hits:
            return Path(hits[0])
    return None


def robot_mesh(relative: str) -> Path:
    d = robots_dir()
    if d is None or not (d / relative).is_file():
        pytest.skip(f"example-robot-data mesh {relative} not installed")
    return d / relative


def random_mesh(rng, n_vertices=40, n_faces=60, offset=(0.0, 0.0, 0.0), scale=1.0):
    """Random triangle soup (no repeated indices within a face), vertices (V,3), faces (F,3)."""
    v = rng.normal(size=(n_vertices, 3)) * scale + np.asarray(offset)
    faces = np.array([rng.choice(n_vertices, 3, replace=False) for _ in range(n_faces)])
    return v, faces


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_pose(rng, spread=2.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.normal(size=3) * spread
    return T


def rel_err(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))
