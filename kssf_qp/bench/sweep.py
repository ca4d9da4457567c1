"""``kssf-qp bench sweep``: sweep throughput on 1 and 2 local workers (JSON).

Runs the same sweep (default ``sweeps/panda_approach.yaml``, ``--n`` scenarios) into fresh
temporary directories once per worker count, each on its own ``LocalCluster``, and reports
per run the wall time, the start-up (once per worker: robot model, field libraries, numba),
the compute time after start-up, scenarios and runs per second, and the speed-up of the
compute time relative to the first worker count. Timings are the machine's at that moment:
on a shared machine they say what it delivered, not what it can.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from kssf_qp.config_reader import comma_names
from kssf_qp.data import SWEEPS_DIR

BENCH_NAME = "sweep"
BENCH_HELP = "sweep throughput (scenarios/s) on 1 and 2 local dask workers"



def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spec", type=Path, default=SWEEPS_DIR / "panda_approach.yaml",
                        help="sweep file (default: the shipped sweeps/panda_approach.yaml)")
    parser.add_argument("--controllers", default=None,
                        help="comma-separated controllers of the sweep to run (default: all "
                             "of the sweep file's)")
    parser.add_argument("--n", type=int, default=40, help="scenarios per measurement")
    parser.add_argument("--workers", default="1,2",
                        help="comma-separated worker counts (default: 1,2)")


def run(args: argparse.Namespace) -> dict:
    from kssf_qp.sweep.runner import run_sweep
    from kssf_qp.sweep.spec import load_sweep

    spec = load_sweep(args.spec, n=args.n, controllers=comma_names(args.controllers))
    counts = [int(w) for w in str(args.workers).split(",") if w.strip()]
    result = {"sweep": spec.name, "scenarios": spec.total,
              "controllers": list(spec.controllers), "runs": {}}
    for w in counts:
        with tempfile.TemporaryDirectory() as tmp:
            result["runs"][str(w)] = run_sweep(spec, Path(tmp), workers=w)
    base = result["runs"][str(counts[0])]
    for w in counts:
        r = result["runs"][str(w)]
        r["speedup_compute"] = base["compute_s"] / r["compute_s"]
        r["speedup_wall"] = base["wall_s"] / r["wall_s"]
    print(json.dumps(result, indent=2))
    return result
