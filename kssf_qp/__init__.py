"""kssf-qp: the kinetostatic safety field (Parigi Polverini, Zanchettin, Rocco, RCIM 2017)
inside a task-priority QP controller for redundant robot arms.

``kssf_qp.TaskController.from_task(path, controller)`` is the entry point for one's own
control loop (:mod:`kssf_qp.scenario.embedded`); it is imported on first use, so that
``import kssf_qp`` stays light."""

# first: points numba's disk cache at the directory of the current kernel sources before
# any kernel is defined (kssf_qp/_jit.py)
from kssf_qp import _jit  # noqa: F401

__version__ = "0.1.0"

__all__ = ["TaskController", "__version__"]


def __getattr__(name: str):
    if name == "TaskController":
        from kssf_qp.scenario.embedded import TaskController

        return TaskController
    raise AttributeError(f"module 'kssf_qp' has no attribute {name!r}")


def __dir__() -> list[str]:  # the lazy TaskController shows in dir() and tab completion
    return sorted({*globals(), *__all__})
