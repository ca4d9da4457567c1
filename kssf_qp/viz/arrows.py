"""Evasive-displacement arrows: a unit arrow mesh along +z and its per-frame transform.

An arrow of length L [m] from base point b along unit direction u is the unit arrow
(shaft from z = 0 to 0.8, head to z = 1) transformed by ``[R diag(1, 1, L) | b]`` where R
maps +z onto u. The arrow length shows |dp0| (eq. 11) relative to a reference:
``L = max_len_m * min(1, |dp0| / ref)``; a zero or non-finite dp0 gives a vanishing
arrow (scale ``HIDDEN_SCALE``), never a singular or NaN matrix.
"""

from __future__ import annotations

import numpy as np

#: Length used for an arrow that should not be seen (a zero scale would be singular).
HIDDEN_SCALE = 1e-5


def unit_arrow_mesh(radius_m: float = 0.008, n_sides: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A closed arrow along +z from 0 to 1 [m]: vertices (V,3), faces (F,3)."""
    ang = np.linspace(0.0, 2.0 * np.pi, n_sides, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    shaft_top = 0.8
    rings = [
        np.column_stack([radius_m * ring, np.zeros(n_sides)]),
        np.column_stack([radius_m * ring, np.full(n_sides, shaft_top)]),
        np.column_stack([2.5 * radius_m * ring, np.full(n_sides, shaft_top)]),
    ]
    v = np.vstack([*rings, [[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]]])
    base_c, tip = 3 * n_sides, 3 * n_sides + 1
    faces = []
    for i in range(n_sides):
        j = (i + 1) % n_sides
        a0, a1, b0, b1, c0, c1 = i, j, n_sides + i, n_sides + j, 2 * n_sides + i, 2 * n_sides + j
        faces += [[base_c, a1, a0], [a0, a1, b1], [a0, b1, b0]]  # bottom cap, shaft
        faces += [[b0, b1, c1], [b0, c1, c0], [c0, c1, tip]]  # head ring, cone
    return v, np.asarray(faces, dtype=np.int64)


def rotation_z_to(u: np.ndarray) -> np.ndarray:
    """(3,3) rotation mapping +z onto the unit vector u (3,) (Rodrigues, stable at u = -z)."""
    u = np.asarray(u, dtype=float)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, u))
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(z, u)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def arrow_transforms(
    base_w: np.ndarray, vec_w: np.ndarray, ref: float, max_len_m: float
) -> np.ndarray:
    """(P,4,4) transforms of P arrows at base points (P,3) along vectors (P,3) [world].

    Length ``max_len_m * min(1, |vec| / ref)``; rows with non-finite input, zero vectors
    or ``ref <= 0`` give a hidden arrow at the origin or base.
    """
    base_w = np.asarray(base_w, dtype=float).reshape(-1, 3)
    vec_w = np.asarray(vec_w, dtype=float).reshape(-1, 3)
    out = np.tile(np.eye(4), (len(base_w), 1, 1))
    for i, (b, v) in enumerate(zip(base_w, vec_w, strict=True)):
        norm = float(np.linalg.norm(v)) if np.all(np.isfinite(v)) else 0.0
        if np.all(np.isfinite(b)):
            out[i, :3, 3] = b
        if norm <= 0.0 or not np.isfinite(ref) or ref <= 0.0 or not np.all(np.isfinite(b)):
            out[i, :3, :3] = HIDDEN_SCALE * np.eye(3)
            continue
        length = max_len_m * min(1.0, norm / ref)
        out[i, :3, :3] = rotation_z_to(v / norm) @ np.diag([1.0, 1.0, max(length, HIDDEN_SCALE)])
    return out
