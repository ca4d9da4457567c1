"""A sweep gives the same rows serially, on a LocalCluster and through a real
``dask scheduler`` + ``dask worker``; it resumes after an interruption."""

import json
import os
import socket
import subprocess
import sys
import time
import warnings

import pytest

from kssf_qp.errors import KssfError
from kssf_qp.sweep import results
from kssf_qp.sweep.runner import run_sweep
from kssf_qp.sweep.spec import load_sweep

from .helpers import ROOT, assert_same_rows, write_sweep


@pytest.fixture(scope="module")
def serial(tmp_path_factory, request):
    tmp = tmp_path_factory.mktemp("serial")
    spec = load_sweep(write_sweep(tmp), sets=[("tick_budget_s", 100.0)])
    run_sweep(spec, tmp / "out", workers=0)
    return spec, results.read_table(tmp / "out")


def test_serial_rows_and_files(serial):
    spec, rows = serial
    assert len(rows) == spec.total * len(spec.controllers) == 6
    assert [(r["index"], r["controller"]) for r in rows] == [
        (i, c) for i in range(3) for c in spec.controllers]
    assert all(r["error"] is None for r in rows)
    assert all(r["ticks"] == 100 for r in rows)            # duration_s 0.4 s at 250 Hz
    assert {"family.speed_mps", "family.link", "controllers.hqp.evasion.k_v",
            "min_distance_human_m", "ee_position_error_max_m"} <= set(rows[0])


def test_local_cluster_equals_serial(serial, tmp_path):
    spec, rows = serial
    # dask's default HTTP port taken (another sweep, a dashboard): no competition for it
    taken = socket.socket()
    try:
        taken.bind(("127.0.0.1", 8787))
        taken.listen()
    except OSError:  # already taken by someone else: the same situation
        pass
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = run_sweep(spec, tmp_path / "out", workers=2)
    taken.close()
    assert not [w for w in caught if "already in use" in str(w.message)]
    assert t["workers"] == 2 and t["scenarios"] == 3
    got = results.read_table(tmp_path / "out")
    assert_same_rows(got, rows)
    assert len({r["worker_pid"] for r in got}) >= 1
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert set(summary["controllers"]) == {"none", "hqp"}
    assert summary["controllers"]["none"]["runs"] == 3
    for f in ("rows.csv", "summary.md", "clearance.png", "ee_error_vs_clearance.png",
              "contact_rate_vs_speed.png"):
        assert (tmp_path / "out" / f).is_file(), f


def _worker_state(dask_worker):
    import dask

    return (sorted(dask_worker.periodic_callbacks), dask_worker.address,
            dask.config.get("distributed.scheduler.worker-saturation"))


def _saturation(dask_scheduler):
    return dask_scheduler.WORKER_SATURATION


def test_local_cluster_workers_run_no_profiler_and_stay_on_localhost():
    """The embedded cluster's workers keep dask's own periodic work (heartbeats, memory)
    but not its statistical profiler; they and the scheduler listen on 127.0.0.1; the
    scheduler gives a worker one task at a time."""
    from dask.distributed import Client

    from kssf_qp.sweep.runner import local_cluster

    with local_cluster(1) as cluster, Client(cluster) as client:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert client.run_on_scheduler(_saturation) == 1.0
        (callbacks, address, _), = client.run(_worker_state).values()
    assert "heartbeat" in callbacks
    assert not [c for c in callbacks if "profile" in c], callbacks
    assert address.startswith("tcp://127.0.0.1:")


def _wait_for(path, proc, timeout=180.0):
    t0 = time.monotonic()
    while not path.is_file():
        if proc.poll() is not None or time.monotonic() - t0 > timeout:
            raise RuntimeError(f"{path} did not appear (process exit {proc.poll()})")
        time.sleep(0.5)


def test_real_scheduler_and_worker_equal_serial(serial, tmp_path):
    spec, rows = serial
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    sfile = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", "0",
                              "--no-dashboard", "--scheduler-file", str(sfile)],
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    work = None
    try:
        _wait_for(sfile, sched)
        address = json.loads(sfile.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        work = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                 address, "--nworkers", "1", "--nthreads", "1",
                                 "--host", "127.0.0.1", "--no-dashboard"],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from dask.distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(1, timeout=180)
        t = run_sweep(spec, tmp_path / "out", scheduler=address)
        assert t["workers"] == 1 and t["scheduler"] == address
        assert_same_rows(results.read_table(tmp_path / "out"), rows)
    finally:
        for p in (work, sched):
            if p is not None:
                p.terminate()
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


def test_resume_after_interruption(serial, tmp_path):
    spec, rows = serial
    out = tmp_path / "out"
    first = run_sweep(spec, out, workers=0, stop_after=1)     # interrupted after 1 scenario
    assert first["scenarios"] == 1
    # serial: what ran is said as such, not as one worker
    assert first["workers"] == 0 and first["scheduler"] == "serial"
    assert "serially in this process" in (out / "summary.md").read_text()
    assert json.loads((out / "summary.json").read_text())["throughput"]["workers"] == 0
    with (out / "rows.jsonl").open("a") as f:                  # a row torn by the interruption
        f.write('{"index": 2, "contr')
    second = run_sweep(spec, out, workers=0)
    assert second["skipped_as_done"] == 1 and second["scenarios"] == 2
    assert_same_rows(results.read_table(out), rows)
    third = run_sweep(spec, out, workers=0)                    # nothing left to do
    assert third["scenarios"] == 0 and third["skipped_as_done"] == 3


def test_output_of_another_sweep_is_refused(serial, tmp_path):
    spec, _ = serial
    out = tmp_path / "out"
    run_sweep(spec, out, workers=0, stop_after=0)
    other = load_sweep(write_sweep(tmp_path, seed=6), sets=[("tick_budget_s", 100.0)])
    with pytest.raises(KssfError, match="holds rows of another sweep") as info:
        run_sweep(other, out, workers=0)
    assert f"seed {spec.seed!r} here, 6 now" in str(info.value)  # says what differs
    assert "the sweep file's content" in str(info.value)
    # the same file with another --set only: the message says so
    same = load_sweep(spec.path, sets=[("tick_budget_s", 50.0)])
    with pytest.raises(KssfError, match="differs in: the base task or the --set values"):
        run_sweep(same, out, workers=0)
