"""``kssf-qp bench sweep``: rounds over the worker counts, medians and paired speed-ups
(no timing asserts: only that it measures, summarises what it measured and validates)."""

from __future__ import annotations

import json
import re
import statistics
import subprocess
import sys

import pytest

from kssf_qp.bench.sweep import MEDIAN_FIELDS, summarize, worker_counts
from kssf_qp.errors import KssfError

from .helpers import write_sweep


def _run(compute, wall, workers):
    return {"scenarios": 4, "runs": 8, "workers": workers, "scheduler": "local",
            "wall_s": wall, "startup_s": 1.0, "compute_s": compute,
            "scenarios_per_s": 4 / compute, "runs_per_s": 8 / compute}


def test_speedup_is_the_median_of_the_ratios_within_a_round():
    # round 2 is slow for both counts: its ratio is still 2.0; a ratio of medians would
    # mix rounds (median compute 10 / 5 = 2.0 here too, but 1.6 with round 3's numbers)
    rounds = [{"1": _run(10.0, 12.0, 1), "2": _run(5.0, 7.0, 2)},
              {"1": _run(20.0, 22.0, 1), "2": _run(10.0, 12.0, 2)},
              {"1": _run(8.0, 10.0, 1), "2": _run(6.4, 8.4, 2)}]
    s = summarize(rounds, [1, 2])
    assert s["1"]["speedup_compute"] == 1.0 and s["1"]["speedup_wall"] == 1.0
    assert s["2"]["speedup_compute_rounds"] == [2.0, 2.0, 1.25]
    assert s["2"]["speedup_compute"] == 2.0
    assert s["2"]["speedup_wall"] == statistics.median([12 / 7, 22 / 12, 10 / 8.4])
    for k in MEDIAN_FIELDS:
        assert s["2"][k] == statistics.median(r["2"][k] for r in rounds), k
    assert s["2"]["workers"] == 2 and s["2"]["scenarios"] == 4


@pytest.mark.parametrize("text", ["", "0,2", "one", "1,-2"])
def test_bad_worker_counts_are_rejected(text):
    with pytest.raises(KssfError, match="--workers must be comma-separated counts >= 1"):
        worker_counts(text)


def test_bench_sweep_command_runs_rounds(tmp_path):
    spec = write_sweep(tmp_path, n=1, controllers=["none"], duration_s=0.1)
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "-m", "kssf_qp.cli.main", "bench", "sweep", "--spec", str(spec),
         "--n", "1", "--workers", "1", "--repeat", "2", "--json", str(out)],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(out.read_text())
    assert result["repeat"] == 2 and len(result["rounds"]) == 2
    assert result["scenarios"] == 1 and result["controllers"] == ["none"]
    one = result["runs"]["1"]
    assert one["speedup_compute"] == 1.0 and one["speedup_compute_rounds"] == [1.0, 1.0]
    assert one["compute_s"] == statistics.median(r["1"]["compute_s"]
                                                 for r in result["rounds"])
    assert all(r["1"]["runs"] == 1 and r["1"]["workers"] == 1 for r in result["rounds"])
    bad = subprocess.run(
        [sys.executable, "-m", "kssf_qp.cli.main", "bench", "sweep", "--spec", str(spec),
         "--repeat", "0"], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0
    assert "--repeat must be >= 1, got 0" in bad.stderr
    assert "Traceback" not in bad.stderr
    # a bad params value: one line naming the sweep file and key, before any cluster
    (tmp_path / "bad").mkdir()
    worse = write_sweep(tmp_path / "bad", n=1, controllers=["hqp"],
                        params={"controllers.hqp.evasion.k_v": {"uniform": [-0.1, 0.3]}})
    bad = subprocess.run(
        [sys.executable, "-m", "kssf_qp.cli.main", "bench", "sweep", "--spec", str(worse),
         "--n", "1", "--workers", "1", "--repeat", "1"], capture_output=True, text=True,
        timeout=300)
    assert bad.returncode != 0 and "Traceback" not in bad.stderr
    assert f"{worse}: params.controllers.hqp.evasion.k_v: must be > 0, got -0.1" in bad.stderr
    assert "LocalCluster" not in bad.stderr and "distributed" not in bad.stderr
    # a value the up-front check cannot see (inside the family's sources): the failed runs
    # make the measurement an error, not a throughput with the failures in it
    (tmp_path / "src").mkdir()
    inside = write_sweep(tmp_path / "src", n=2, seed=1, controllers=["none"], duration_s=0.1,
                         params={"sources[0].size": {"choice": [[0.1, 0.1], [0.1, 0.1, 0.1]]}})
    bad = subprocess.run(
        [sys.executable, "-m", "kssf_qp.cli.main", "bench", "sweep", "--spec", str(inside),
         "--n", "2", "--workers", "1", "--repeat", "1"], capture_output=True, text=True,
        timeout=300)
    assert bad.returncode != 0 and "Traceback" not in bad.stderr, bad.stderr[-2000:]
    assert re.search(r"bench sweep: [1-4] run\(s\) of tiny failed, so there is no throughput",
                     bad.stderr), bad.stderr[-2000:]
    assert "params.sources[0].size" in bad.stderr
