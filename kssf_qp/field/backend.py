"""Choice between the numba-compiled and the plain numpy implementations.

``"auto"`` picks numba when it can be imported and the environment variable
``KSSF_QP_NO_NUMBA`` is not ``1``; ``"numpy"`` always works; ``"numba"`` raises
:class:`~kssf_qp.errors.FieldInputError` when numba is unavailable. Both implementations
compute the same formulas and are tested against each other.
"""

from __future__ import annotations

import importlib.util
import os

from kssf_qp.errors import FieldInputError

BACKENDS = ("auto", "numba", "numpy")
ENV_DISABLE = "KSSF_QP_NO_NUMBA"


def numba_enabled() -> bool:
    """True if numba is importable and not disabled by ``KSSF_QP_NO_NUMBA=1``."""
    if os.environ.get(ENV_DISABLE, "") == "1":
        return False
    return importlib.util.find_spec("numba") is not None


def resolve_backend(backend: str) -> str:
    """Map ``backend`` in :data:`BACKENDS` to ``"numba"`` or ``"numpy"``, or raise."""
    if backend not in BACKENDS:
        raise FieldInputError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if backend == "auto":
        return "numba" if numba_enabled() else "numpy"
    if backend == "numba" and not numba_enabled():
        raise FieldInputError(
            f"backend 'numba' is not available (numba not installed or {ENV_DISABLE}=1)"
        )
    return backend
