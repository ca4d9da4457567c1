"""`kssf-qp reproduce {gradient,fig5,table1,all}`: JSON keys, figures, the report.

Small draws and quick modes only; the numbers of the full reproductions are in
docs/results/ (`kssf-qp reproduce all --out docs/results/`).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from kssf_qp.cli.main import main
from kssf_qp.field import SafetyField
from kssf_qp.reproduce import fig5, gradient, report, table1


@pytest.fixture(scope="module")
def gradient_cli(tmp_path_factory):
    out = tmp_path_factory.mktemp("gradient")
    assert main(["reproduce", "gradient", "--quick", "--json", str(out / "g.json"),
                 "--out", str(out)]) == 0
    return json.loads((out / "g.json").read_text()), out


def test_gradient_cli_json_keys_and_figure(gradient_cli):
    res, out = gradient_cli
    for key in ("box_size_m", "gamma", "formula", "lines", "example", "max_rel_diff", "plot"):
        assert key in res, key
    assert "grids" not in res  # figure arrays stay out of the JSON
    assert res["max_rel_diff"] < 1e-6
    for ln in res["lines"].values():
        assert np.all(np.isfinite(ln["scan_mps"])) and np.all(np.isfinite(ln["closed_form_mps"]))
        np.testing.assert_allclose(ln["scan_mps"], ln["closed_form_mps"], rtol=1e-6)
    ex = res["example"]
    assert ex["csf"] > 0 and ex["eq2_bound"] < res["gamma"] and ex["radial_gradient"] < 0
    assert ex["evasive_displacement"][0] < 0  # eq. 11 toward the box
    assert (out / "gradient_reversal.png").stat().st_size > 10000


def test_gradient_cap_crossing_matches_its_closed_form():
    """On the line across the box the threshold drops below the cap gamma / (|u| + R)
    beyond the larger root of |u|^2 - 2 R |u| + tr C + 2 C_xx (from s* = cap)."""
    res = gradient.run_gradient(gradient.GradientConfig(n_distances=4, grid=(4, 4)))
    field = SafetyField.box(res["box_size_m"], res["gamma"])
    k = float(np.trace(field.cov) + 2 * field.cov[0, 0])
    big_r = field.bounding_radius
    assert big_r**2 > k
    expect = big_r + math.sqrt(big_r**2 - k)
    assert res["lines"]["across"]["reversal_within_cap_from_m"] == pytest.approx(expect, abs=1e-3)
    # along the forearm tr C + 2 C_zz > R^2: below the cap from the surface on
    along = res["lines"]["along"]
    assert float(np.trace(field.cov) + 2 * field.cov[2, 2]) > big_r**2
    assert along["reversal_within_cap_from_m"] == pytest.approx(0.14 + 1e-3)


def test_fig5_summary_recovers_a_known_line():
    rows = [{"triangles": n, "seconds": 2e-4 + 3e-8 * n, "online_value_us": 1.0 + 0.01 * i,
             "mesh": str(n), "triangles_per_s": 0.0}
            for i, n in enumerate((12, 48, 1000, 10_000, 100_000, 1_000_000))]
    res = fig5.summarize({"offline": rows, "machine": {"cpu_count": 2}})
    assert res["fit"]["b_s_per_triangle"] == pytest.approx(3e-8, rel=1e-9)
    assert res["fit"]["a_s"] == pytest.approx(2e-4, rel=1e-6)
    assert res["fit"]["min_triangles"] == 1000 and res["fit"]["r2"] == pytest.approx(1.0)
    assert 0.5 < res["fit"]["loglog_slope"] < 1.0  # the constant bends the small end
    assert res["online_us"]["max_over_min"] == pytest.approx(1.05)
    assert 0 < res["online_us"]["loglog_slope"] < 0.01  # +1 % per mesh over 5 decades
    flat = fig5.summarize({"offline": [dict(r, online_value_us=(2.0, 5.0)[i % 2])
                                       for i, r in enumerate(rows)]})
    assert abs(flat["online_us"]["loglog_slope"]) < 0.05  # scatter without a trend
    assert flat["online_us"]["max_over_min"] == 2.5


@pytest.fixture(scope="module")
def fig5_cli(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig5")
    assert main(["reproduce", "fig5", "--quick", "--json", str(out / "f.json"),
                 "--out", str(out)]) == 0
    return json.loads((out / "f.json").read_text()), out


def test_fig5_cli_json_keys_and_figure(fig5_cli):
    res, out = fig5_cli
    for key in ("offline", "fit", "online_us", "paper", "machine", "plot"):
        assert key in res, key
    assert res["paper"]["online_us"] == 0.9
    assert res["offline"][0]["triangles"] == 12
    assert (out / "fig5.png").stat().st_size > 10000


def test_table1_cli_both_setups(tmp_path):
    js = tmp_path / "t.json"
    assert main(["reproduce", "table1", "--setup", "both", "--draws", "3", "--json",
                 str(js)]) == 0
    res = json.loads(js.read_text())
    assert set(res) == {"paper", "axis"}
    assert res["paper"]["config"]["line"] == "joint"
    assert res["paper"]["line_points"] == res["paper"]["link_triangles"]
    assert res["paper"]["line_mid_to_com_m"] < 0.012     # joint segment: 0.9 cm
    assert res["axis"]["line_mid_to_com_m"] > 0.03       # principal axis: 3.35 cm
    for r in res.values():
        assert set(r["measured"]) == {"line", "mesh"} and r["draws"] == 3


@pytest.mark.parametrize("argv", [["table1", "--draws", "0"], ["table1", "--seeds", "0"],
                                  ["exp2", "--speeds", "fast"],
                                  ["exp2", "--task-accel", "--accel-fraction", "0.2"]])
def test_bad_arguments_exit_2(argv, capsys):
    assert main(["reproduce", *argv]) == 2
    assert "error" in capsys.readouterr().err


def _rod_link():
    m = trimesh.creation.cylinder(radius=0.03, height=0.3, sections=12)
    return table1.LinkMesh("rod", np.asarray(m.vertices), np.asarray(m.faces),
                           np.array([0.0, 0.0, 0.01]),
                           np.array([[0, 0, -0.15], [0, 0, 0.15]], float))


def test_all_writes_every_file_and_the_side_by_side_report(tmp_path, monkeypatch,
                                                           exp2_fast):
    """`all --quick` with the Baxter link replaced by a rod and exp. 2 by the quick CLI
    run of the fixture (both are exercised in their own tests)."""
    from kssf_qp.reproduce import exp2

    e2, _ = exp2_fast
    monkeypatch.setattr(table1, "baxter_forearm", _rod_link)
    monkeypatch.setattr(exp2, "run_exp2", lambda *a, **k: dict(e2))
    assert main(["reproduce", "all", "--quick", "--out", str(tmp_path)]) == 0
    for name in ("table1", "exp2", "gradient", "fig5"):
        assert (tmp_path / f"{name}.json").is_file() and (tmp_path / f"{name}.txt").is_file()
    for png in ("gradient_reversal.png", "fig5.png"):
        assert (tmp_path / png).stat().st_size > 10000
    md = (tmp_path / "REPRODUCTION.md").read_text()
    assert "| what | paper | ours | setup | verdict |" in md
    for what in ("Table 1, line: norm error", "Table 1, mesh: angle", "Exp. 2: static",
                 "Exp. 2: kinetostatic ahead", "repulsive motion", "closed form vs scan",
                 "Fig. 5b", "Fig. 5a"):
        assert what in md, what
    t1 = json.loads((tmp_path / "table1.json").read_text())
    assert set(t1) == {"paper", "axis"} and t1["paper"]["seeds"] == 2


def test_verdict_rules():
    assert report._versus(1.7, 1.68, 1.13).startswith("agrees")
    assert report._versus(5.5, 3.63, 0.41) == "larger by 4.6 of the paper's SDs"
    assert report._versus(0.9, 1.29, 0.22) == "smaller by 1.8 of the paper's SDs"
