"""``kssf-qp bench sweep``: sweep throughput on 1 and 2 local workers (JSON).

The sweep file's values are checked first, as ``kssf-qp sweep`` checks them (a bad grid
or params value is a one-line error naming the file and key). Runs the same sweep
(default ``sweeps/panda_approach.yaml``, ``--n`` scenarios) into fresh
temporary directories once per worker count, each on its own ``LocalCluster``, and that
``--repeat`` times, the worker counts alternating within each round (1, 2, 1, 2, ...) so
that a slow minute of a shared machine falls on both. Per run: the wall time, the
start-up (once per worker: robot model, field libraries, numba), the compute time after
start-up, scenarios and runs per second (``rounds``). Per worker count (``runs``): the
median of those over the rounds, and the speed-ups relative to the first worker count as
the median over the rounds of the ratio *within* a round (``speedup_compute``: compute
times, ``speedup_wall``: wall times; ``speedup_compute_rounds`` lists them). Timings are
the machine's at that moment: on a shared machine they say what it delivered, not what
it can.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from kssf_qp.config_reader import comma_names
from kssf_qp.data import SWEEPS_DIR
from kssf_qp.errors import KssfError

BENCH_NAME = "sweep"
BENCH_HELP = "sweep throughput (scenarios/s) on 1 and 2 local dask workers"

#: the throughput fields whose median over the rounds ``runs`` reports
MEDIAN_FIELDS = ("wall_s", "startup_s", "compute_s", "scenarios_per_s", "runs_per_s")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spec", type=Path, default=SWEEPS_DIR / "panda_approach.yaml",
                        help="sweep file (default: the shipped sweeps/panda_approach.yaml)")
    parser.add_argument("--controllers", default=None, metavar="A,B,...",
                        help="comma-separated controllers of the sweep to run (default: all "
                             "of the sweep file's)")
    parser.add_argument("--n", type=int, default=40, metavar="N",
                        help="scenarios per measurement (default 40)")
    parser.add_argument("--workers", default="1,2", metavar="W1,W2,...",
                        help="comma-separated worker counts (default: 1,2); the speed-ups are "
                             "relative to the first")
    parser.add_argument("--repeat", type=int, default=3, metavar="R",
                        help="rounds over the worker counts, alternating within each (default "
                             "3); medians are reported")


def worker_counts(text: str) -> list[int]:
    """``--workers``: comma-separated positive integers."""
    try:
        counts = [int(w) for w in str(text).split(",") if w.strip()]
    except ValueError:
        counts = []
    if not counts or min(counts) < 1:
        raise KssfError(f"--workers must be comma-separated counts >= 1, got {text!r}")
    return counts


def summarize(rounds: list[dict[str, dict]], counts: list[int]) -> dict[str, dict]:
    """Per worker count, the median of each of :data:`MEDIAN_FIELDS` over the rounds and
    the median over the rounds of the speed-ups within a round against ``counts[0]``."""
    base = str(counts[0])
    out = {}
    for w in map(str, counts):
        runs = [r[w] for r in rounds]
        s = {k: statistics.median(r[k] for r in runs) for k in MEDIAN_FIELDS
             if all(r.get(k) is not None for r in runs)}
        s.update({k: runs[0][k] for k in ("scenarios", "runs", "workers", "scheduler")})
        ratios = [r[base]["compute_s"] / r[w]["compute_s"] for r in rounds]
        s["speedup_compute"] = statistics.median(ratios)
        s["speedup_compute_rounds"] = ratios
        s["speedup_wall"] = statistics.median(r[base]["wall_s"] / r[w]["wall_s"]
                                              for r in rounds)
        out[w] = s
    return out


def _refuse_errors(out: Path, spec) -> None:
    """A measurement in which scenarios failed is no throughput: raise with the first error
    (a value the up-front check cannot see, e.g. one inside a family's sources)."""
    err = json.loads((out / "summary.json").read_text()).get("errors") or {}
    if err.get("count"):
        raise KssfError(f"bench sweep: {err['count']} run(s) of {spec.name} failed, so there "
                        f"is no throughput to report; the first: {err.get('first')}")


def run(args: argparse.Namespace) -> dict:
    from kssf_qp.sweep import worker
    from kssf_qp.sweep.runner import run_sweep
    from kssf_qp.sweep.scenario import check_values
    from kssf_qp.sweep.spec import load_sweep

    spec = load_sweep(args.spec, n=args.n, controllers=comma_names(args.controllers))
    counts = worker_counts(args.workers)
    if args.repeat < 1:
        raise KssfError(f"--repeat must be >= 1, got {args.repeat}")
    # a bad grid or params value is one line naming the sweep file and key, before any
    # cluster starts (as `kssf-qp sweep` does), not an error row in every measurement
    check_values(spec, worker.robot_for, worker.frozen_for)
    rounds = []
    for _ in range(args.repeat):
        one = {}
        for w in counts:
            with tempfile.TemporaryDirectory() as tmp:
                one[str(w)] = run_sweep(spec, Path(tmp), workers=w)
                _refuse_errors(Path(tmp), spec)
        rounds.append(one)
    result = {"sweep": spec.name, "scenarios": spec.total,
              "controllers": list(spec.controllers), "repeat": args.repeat,
              "runs": summarize(rounds, counts), "rounds": rounds}
    print(json.dumps(result, indent=2))
    return result
