"""Zero-copy array views over Pinocchio's vectors of SE3 (``data.oMi``, ``geometry_data.oMg``).

Reading N placements element by element from Python costs about 1 us each (an SE3 wrapper
and two numpy arrays per element); the vectors' storage is one contiguous block of
``[R column-major (9), t (3)]`` rows that Pinocchio updates in place, so one strided view
made once reads them all for free. The layout is checked, never assumed: a vector that
does not have it gives None and the caller reads element by element.
"""

from __future__ import annotations

import numpy as np


def se3_block(vec, count: int) -> np.ndarray | None:
    """A read-only (count, 12) view ``[R column-major, t]`` over the storage of the
    pinocchio SE3 vector ``vec`` (e.g. ``data.oMi``), or None when its layout is not the
    contiguous one this relies on (the caller then reads element by element)."""
    items = vec.tolist()
    if count < 1 or len(items) != count:
        return None

    def addr(a: np.ndarray) -> int:
        return int(a.__array_interface__["data"][0])

    R0 = items[0].rotation
    if R0.dtype != np.float64 or R0.strides != (8, 24):
        return None
    base = addr(R0)
    for i, it in enumerate(items):
        R, t = it.rotation, it.translation
        if addr(R) != base + 96 * i or addr(t) != base + 96 * i + 72 or R.strides != (8, 24):
            return None
    view = np.lib.stride_tricks.as_strided(R0, shape=(count, 12), strides=(96, 8))
    view.setflags(write=False)
    return view
