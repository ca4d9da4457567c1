"""kssf-qp: the kinetostatic safety field (Parigi Polverini, Zanchettin, Rocco, RCIM 2017)
inside a task-priority QP controller for redundant robot arms."""

# first: points numba's disk cache at the directory of the current kernel sources before
# any kernel is defined (kssf_qp/_jit.py)
from kssf_qp import _jit  # noqa: F401

__version__ = "0.1.0"
