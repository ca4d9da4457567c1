"""Single-threaded BLAS for the control loop.

The control loop's linear algebra is on 6..42-row matrices; OpenBLAS' worker threads
only add wake-up latency there, and on a shared 2-core machine they double the tick
time (measured: a 12 x 14 SVD 53 us threaded vs 18 us single-threaded). Setting
``OPENBLAS_NUM_THREADS=1`` before numpy is imported is the clean way;
:func:`limit_blas_threads` does it afterwards through OpenBLAS' own C entry point (the
copy bundled with numpy). Process-wide: call it from the program's entry point
(simulation / benchmark), not from library code.
"""

from __future__ import annotations

import ctypes
import glob
import os

_SYMBOLS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
            "openblas_set_num_threads64_", "openblas_set_num_threads")


def limit_blas_threads(n: int = 1) -> bool:
    """Ask numpy's OpenBLAS to use ``n`` threads; True if a library accepted the call."""
    import numpy as np

    os.environ.setdefault("OPENBLAS_NUM_THREADS", str(n))
    libdirs = [os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs"),
               os.path.join(os.path.dirname(np.__file__), ".dylibs")]
    ok = False
    for d in libdirs:
        for path in glob.glob(os.path.join(d, "*openblas*")):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for sym in _SYMBOLS:
                fn = getattr(lib, sym, None)
                if fn is not None:
                    fn(ctypes.c_int(n))
                    ok = True
                    break
    return ok
