"""Safety sweeps: many randomized scenarios x controllers, on one machine or a Dask cluster.

A sweep file (:mod:`kssf_qp.sweep.spec`, reference in docs/SWEEPS.md) names a base task or
a scenario family (:mod:`kssf_qp.sweep.families`), the controllers, randomized parameters
and grid axes. :func:`~kssf_qp.sweep.runner.run_sweep` runs its scenarios as
dask.distributed tasks (:mod:`kssf_qp.sweep.worker`) and writes one row per (scenario,
controller) (:mod:`kssf_qp.sweep.results`), a summary (:mod:`kssf_qp.sweep.summary`) and
plots (:mod:`kssf_qp.sweep.plots`).
"""

from kssf_qp.sweep.runner import run_sweep
from kssf_qp.sweep.spec import SweepSpec, load_sweep

__all__ = ["SweepSpec", "load_sweep", "run_sweep"]
