"""Running a sweep: scenarios as dask.distributed tasks, rows streamed into the output.

``run_sweep`` executes the scenarios not yet in the output directory on

* an embedded ``LocalCluster`` (default): ``workers`` processes (default: one per core),
  one thread each, listening on 127.0.0.1 only (the scheduler's HTTP endpoints on a
  free port), no dashboard and no worker profiler;
* a running cluster: ``scheduler="tcp://HOST:PORT"`` (``dask scheduler`` and
  ``dask worker`` started elsewhere; the workers must import the same kssf_qp);
* in this process: ``workers=0`` (serial; what ``--only`` and the tests compare with).

Every worker first runs :func:`~kssf_qp.sweep.worker.warm_up` (robot model, field
libraries, numba kernels: once per process, timed as ``startup_s``); scenarios then go out
one per task and their rows come back as they finish (a progress bar on stderr) and
are appended to ``rows.jsonl`` at once, so an interrupted sweep loses only the scenarios in
flight. A later run with the same sweep skips every scenario whose rows are all there
(``resume``); an output directory of another sweep is refused. At the end ``rows.parquet``,
``rows.csv``, ``summary.json``, ``summary.md`` and the plots are written from all rows.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

from kssf_qp.errors import KssfError
from kssf_qp.sweep import results


def default_workers() -> int:
    """One worker process per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


def prepare_out(spec, out: Path) -> set[int]:
    """Create ``out`` (or check it holds this sweep) and return the indices already done."""
    out.mkdir(parents=True, exist_ok=True)
    ident = out / "sweep.json"
    mine = {"name": spec.name, "identity": spec.identity, "sweep_file": str(spec.path),
            "sweep_sha256": spec.file_sha256, "seed": spec.seed,
            "controllers": list(spec.controllers)}
    if ident.is_file():
        theirs = json.loads(ident.read_text())
        if theirs.get("identity") != spec.identity:
            differ = [f"{k} {theirs.get(k)!r} here, {v!r} now" for k, v in mine.items()
                      if k not in ("identity", "sweep_sha256") and theirs.get(k) != v]
            if theirs.get("sweep_sha256") != spec.file_sha256:
                differ.append("the sweep file's content")
            what = "; ".join(differ) or "the base task or the --set values"
            raise KssfError(f"{out} holds rows of another sweep ({theirs.get('name')}, "
                            f"identity {theirs.get('identity')}; this one is {spec.identity}; "
                            f"differs in: {what}); choose another --out")
    ident.write_text(json.dumps(mine, indent=2))
    return results.done_indices(results.read_rows(out), spec.controllers)


def run_sweep(spec, out: Path, *, workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int, int], None] | None = None,
              stop_after: int | None = None) -> dict:
    """Run the scenarios of ``spec`` missing from ``out``; returns the throughput record
    (also stored in ``summary.json``). ``stop_after``: stop after this many scenarios
    (an interruption on purpose, for tests)."""
    out = Path(out)
    done = prepare_out(spec, out)
    todo = [i for i in range(spec.total) if i not in done]
    if stop_after is not None:
        todo = todo[:stop_after]
    t0 = time.perf_counter()
    with results.RowLog(out) as log:
        if workers == 0:
            from kssf_qp.sweep import worker

            startup = worker.warm_up(spec)
            n_workers, t_start = 0, time.perf_counter()  # 0: serial, in this process
            for k, i in enumerate(todo):
                log.write(worker.run_scenario(spec, i))
                if progress:
                    progress(k + 1, len(todo))
        else:
            n_workers, startup, t_start = _run_dask(spec, todo, log, workers, scheduler,
                                                    progress)
    wall = time.perf_counter() - t0
    runs = len(todo) * len(spec.controllers)
    compute = time.perf_counter() - t_start
    throughput = {
        "scenarios": len(todo), "runs": runs, "skipped_as_done": len(done),
        "workers": n_workers, "scheduler": scheduler or ("serial" if workers == 0 else "local"),
        "wall_s": wall, "startup_s": startup, "compute_s": compute,
        "scenarios_per_s": len(todo) / compute if compute > 0 and todo else None,
        "runs_per_s": runs / compute if compute > 0 and todo else None,
    }
    results.finish(spec, out, throughput)
    return throughput


def local_cluster(n: int):
    """The embedded cluster of a sweep: ``n`` worker processes of one thread on 127.0.0.1.

    No dashboard; the scheduler's HTTP endpoints (health, metrics) on a free port of
    127.0.0.1, so that two sweeps at once do not compete for dask's default 8787. The
    workers' statistical profiler (a stack sample of the running task every 10 ms, for a
    dashboard nobody opens here) is off: each sample takes the GIL from the scenario. The
    scheduler hands a worker its next task only when it is free (worker saturation 1.0;
    dask's default 1.1 queues a second task on a one-thread worker, so at the end of a
    sweep one worker can still hold two while the other has none)."""
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set({"distributed.worker.profile.enabled": False,
                          "distributed.scheduler.worker-saturation": 1.0}):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address=None,
                            scheduler_kwargs={"dashboard": False,
                                              "dashboard_address": "127.0.0.1:0"},
                            silence_logs=40)  # logging.ERROR


def _run_dask(spec, todo, log, workers, scheduler, progress):
    from dask.distributed import Client, as_completed

    from kssf_qp.sweep import worker

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout="30s")
    else:
        n = default_workers() if workers is None else int(workers)
        if n < 1:
            raise KssfError(f"--workers must be >= 0, got {workers}")
        cluster = local_cluster(n)
        client = Client(cluster)
    futures = []
    try:
        n_workers = len(client.scheduler_info()["workers"])
        if n_workers == 0:
            raise KssfError(f"the dask scheduler {scheduler} has no workers")
        t = time.perf_counter()
        startups = client.run(worker.warm_up, spec)     # every worker, in parallel
        startup = max(startups.values()) if startups else 0.0
        startup = max(startup, time.perf_counter() - t)
        t_start = time.perf_counter()
        if not todo:
            return n_workers, startup, t_start
        spec_f = client.scatter(spec, broadcast=True)
        # one scenario per task: a scenario takes 0.1-2 s against the scheduler's few ms
        # per task, and single scenarios let the workers finish close together (two per
        # task: the 16-scenario benchmark's speed-up from 1 to 2 workers was 1.60-1.70 in
        # three rounds; one: 1.61-1.86)
        futures = [client.submit(worker.run_scenario, spec_f, i, pure=False) for i in todo]
        for finished, fut in enumerate(as_completed(futures), 1):
            log.write(fut.result())
            if progress:
                progress(finished, len(todo))
            fut.release()
        return n_workers, startup, t_start
    finally:
        for f in futures:
            f.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
