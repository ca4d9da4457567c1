"""kssf-qp: the kinetostatic safety field (Parigi Polverini, Zanchettin, Rocco, RCIM 2017)
inside a task-priority QP controller for redundant robot arms."""

__version__ = "0.1.0"
