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
                    ("hqp", "proxsuite", False), ("hqp-nocons", "proxsuite", True)}
    for r in res["cases"]:
        assert r["case"] == "panda_free" and r["protective_stops"] == 0, r
        assert 0 < r["median_us"] <= r["p99_us"] <= r["max_us"], r
    # pin-pink is a dev dependency: the comparison row is there and has its ratio
    assert res["pink"] is not None and res["pink"]["controller"] == "pink"
    hqp = next(r for r in res["cases"] if r["controller"] == "hqp" and r["shortcut"])
    assert abs(res["pink_over_hqp"] - res["pink"]["median_us"] / hqp["median_us"]) < 0.01
    none = next(r for r in res["cases"] if r["controller"] == "none")
    nocons = next(r for r in res["cases"] if r["controller"] == "hqp-nocons")
    assert res["ratios"] == {"panda_free": {
        "hqp_over_none": round(hqp["median_us"] / none["median_us"], 2),
        "hqp_over_nocons": round(hqp["median_us"] / nocons["median_us"], 2)}}
    before, after = res["host_reference"]["python_loop_1e5_us"]
    assert before > 0 and after > 0


def test_baxter_full_is_a_scene_with_active_constraint_rows():
    """The hard Baxter case: hqp builds distance rows on every tick (both arms near the
    human's boxes, arm-arm pairs), with DAQP and with ProxQP as the row solver; the row
    counts are reported; hqp-nocons builds none."""
    res = run_tick_bench(None, n_ticks=20, warmup=3, cases=("baxter_full",),
                         backends=("proxsuite",), verbose=False, loop=False)
    hqp = [r for r in res["cases"] if r["controller"] == "hqp"]
    assert {r["row_solver"] for r in hqp} == {"daqp", "proxsuite"}
    for r in hqp:
        assert r["ticks_with_rows"] == r["n_ticks"] and r["constraint_rows_median"] > 5, r
        assert r["protective_stops"] == 0, r
    nocons = next(r for r in res["cases"] if r["controller"] == "hqp-nocons")
    assert nocons["constraint_rows_max"] == 0
    # the ratios use the default hqp row (DAQP rows, shortcut), not the ProxQP-rows one
    main = next(r for r in hqp if r["row_solver"] == "daqp" and r["shortcut"])
    none = next(r for r in res["cases"] if r["controller"] == "none")
    assert res["ratios"]["baxter_full"] == {
        "hqp_over_none": round(main["median_us"] / none["median_us"], 2),
        "hqp_over_nocons": round(main["median_us"] / nocons["median_us"], 2)}


def test_panda_free_has_a_constraint_free_row_for_its_ratio():
    """Panda free (no source, so no row) also runs hqp without constraints, so that what
    the constraint machinery costs there is the run's own ratio."""
    res = run_tick_bench(None, n_ticks=20, warmup=3, cases=("panda_free",),
                         backends=("proxsuite",), verbose=False, loop=False)
    rows = {(r["controller"], r.get("shortcut")) for r in res["cases"]}
    assert ("hqp-nocons", True) in rows and ("hqp", True) in rows
    main = next(r for r in res["cases"] if r["controller"] == "hqp" and r["shortcut"])
    nocons = next(r for r in res["cases"] if r["controller"] == "hqp-nocons")
    assert main["constraint_rows_max"] == nocons["constraint_rows_max"] == 0
    assert res["ratios"]["panda_free"]["hqp_over_nocons"] == round(
        main["median_us"] / nocons["median_us"], 2)
