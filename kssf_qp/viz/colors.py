"""Colours of the viewer: the relaxation scalar m shown red (m = 0) <-> green (m = 1).

m is the weight of the primary task in eq. 13 (``qdot = m qdot_T + (I - m J^+ J) qdot0``):
m = 1 the task is fully active (safe situation, green), m = 0 the task is fully relaxed
(dangerous situation, red), yellow in between. NaN (no value) maps to grey.
"""

from __future__ import annotations

import numpy as np

#: RGB in [0, 1] at m = 0, 0.5, 1.
M_RED = np.array([0.86, 0.12, 0.10])
M_YELLOW = np.array([0.95, 0.80, 0.10])
M_GREEN = np.array([0.15, 0.72, 0.25])
NAN_GREY = np.array([0.55, 0.55, 0.55])

#: Default colours of sources by kind (RGB) and their opacity.
SOURCE_RGB = {
    "human": (0.96, 0.72, 0.55),
    "obstacle": (0.35, 0.45, 0.85),
    "self": (0.6, 0.6, 0.6),
}
SOURCE_OPACITY = 0.75


def m_to_rgb(m: float | np.ndarray) -> np.ndarray:
    """Map m (scalar or (N,)) to RGB in [0, 1]: (3,) or (N,3). m is clipped to [0, 1]."""
    m_arr = np.asarray(m, dtype=float)
    flat = m_arr.reshape(-1)
    mc = np.clip(np.nan_to_num(flat, nan=0.0), 0.0, 1.0)[:, None]
    low = M_RED + (M_YELLOW - M_RED) * (2.0 * mc)
    high = M_YELLOW + (M_GREEN - M_YELLOW) * (2.0 * mc - 1.0)
    rgb = np.where(mc <= 0.5, low, high)
    rgb[~np.isfinite(flat)] = NAN_GREY
    return rgb.reshape((*m_arr.shape, 3)) if m_arr.ndim else rgb[0]


def rgb_to_hex(rgb: np.ndarray | tuple[float, float, float]) -> int:
    """RGB in [0, 1] (3,) -> 0xRRGGBB integer (three.js colour)."""
    c = np.clip(np.round(np.asarray(rgb, dtype=float) * 255.0), 0, 255).astype(int)
    return int(c[0]) << 16 | int(c[1]) << 8 | int(c[2])
