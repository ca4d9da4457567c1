"""Choice between the numba-compiled and the plain numpy implementations of the field.

``"auto"`` picks numba when :func:`kssf_qp._jit.enabled` (numba importable and the
environment variable ``KSSF_QP_NO_NUMBA`` not ``1``); ``"numpy"`` always works; ``"numba"`` raises
:class:`~kssf_qp.errors.FieldInputError` when numba is unavailable. Both implementations
compute the same formulas and are tested against each other.
"""

from __future__ import annotations

from kssf_qp._jit import ENV_DISABLE, enabled
from kssf_qp.errors import FieldInputError

BACKENDS = ("auto", "numba", "numpy")


def resolve_backend(backend: str) -> str:
    """Map ``backend`` in :data:`BACKENDS` to ``"numba"`` or ``"numpy"``, or raise."""
    if backend not in BACKENDS:
        raise FieldInputError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if backend == "auto":
        return "numba" if enabled() else "numpy"
    if backend == "numba" and not enabled():
        raise FieldInputError(
            f"backend 'numba' is not available (numba not installed or {ENV_DISABLE}=1)"
        )
    return backend
