"""`kssf-qp bench tick` runs and reports what issue 4 asks for (no timing assertions:
the figures themselves are the benchmark's output, not a test's)."""

from __future__ import annotations

import json

from kssf_qp.bench.tick import run_tick_bench


def test_tick_bench_rows_and_pink_comparison(tmp_path):
    out = tmp_path / "tick.json"
    res = run_tick_bench(out, n_ticks=30, warmup=5, cases=("panda_free",),
                         backends=("proxsuite",), verbose=False)
    assert json.loads(out.read_text()) == res
    rows = {(r["controller"], r["backend"], r["shortcut"]) for r in res["cases"]}
    assert rows == {("none", "-", None), ("pinv", "-", None), ("hqp", "proxsuite", True),
                    ("hqp", "proxsuite", False)}
    for r in res["cases"]:
        assert r["case"] == "panda_free" and r["protective_stops"] == 0, r
        assert 0 < r["median_us"] <= r["p99_us"] <= r["max_us"], r
    # pin-pink is a dev dependency: the comparison row is there and has its ratio
    assert res["pink"] is not None and res["pink"]["controller"] == "pink"
    hqp = next(r for r in res["cases"] if r["controller"] == "hqp" and r["shortcut"])
    assert abs(res["pink_over_hqp"] - res["pink"]["median_us"] / hqp["median_us"]) < 0.01
