"""Cheap finiteness tests for the per-tick checks of the fail-safe and the references.

``all_finite(a)``, ``all_finite2(a, b)``, ``all_finite3(a, b, c)``: True when every
entry of the float arrays (any shape, any layout) is finite. One compiled call instead of
``np.isfinite(a).all()`` per array (each about 1 us of numpy overhead on tiny arrays);
without numba (``KSSF_QP_NO_NUMBA=1``) the numpy expressions. ``rows_defined(G, h)``:
every entry of ``G`` finite and none of ``h`` NaN (the check of a tick's constraint rows
``G qdot <= h``, where ``h`` may be infinite).
"""

from __future__ import annotations

import numpy as np

from kssf_qp._jit import enabled, njit


def _np_all_finite(*arrays) -> bool:
    return all(bool(np.isfinite(a).all()) for a in arrays)


def _np_rows_defined(G, h) -> bool:
    return bool(np.isfinite(G).all()) and not bool(np.isnan(h).any())


if enabled():

    @njit
    def _finite(a):  # pragma: no cover - compiled
        for x in a.flat:
            if not np.isfinite(x):
                return False
        return True

    @njit
    def _finite2(a, b):  # pragma: no cover - compiled
        return _finite(a) and _finite(b)

    @njit
    def _finite3(a, b, c):  # pragma: no cover - compiled
        return _finite(a) and _finite(b) and _finite(c)

    @njit
    def _defined(G, h):  # pragma: no cover - compiled
        if not _finite(G):
            return False
        for x in h.flat:
            if np.isnan(x):
                return False
        return True

    def all_finite(a) -> bool:
        a = np.asarray(a, dtype=float)
        return bool(_finite(a))

    def rows_defined(G, h) -> bool:
        return bool(_defined(np.asarray(G, dtype=float), np.asarray(h, dtype=float)))

    def all_finite2(a, b) -> bool:
        return bool(_finite2(np.asarray(a, dtype=float), np.asarray(b, dtype=float)))

    def all_finite3(a, b, c) -> bool:
        return bool(_finite3(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                             np.asarray(c, dtype=float)))

else:  # pragma: no cover - numba is a dependency

    def all_finite(a) -> bool:
        return _np_all_finite(a)

    def all_finite2(a, b) -> bool:
        return _np_all_finite(a, b)

    def all_finite3(a, b, c) -> bool:
        return _np_all_finite(a, b, c)

    def rows_defined(G, h) -> bool:
        return _np_rows_defined(G, h)
