"""``kssf-qp field build/eval`` and ``kssf-qp bench field`` through main(argv)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from kssf_qp.cli.main import main
from kssf_qp.field import SafetyField
from kssf_qp.field.shapes import box_mesh


def _parse(out: str) -> dict[str, list[float]]:
    rows = {}
    for line in out.splitlines():
        for key in ("CSF", "gradient dCSF/dr", "evasive displacement"):
            if line.startswith(key) and "undefined" not in line:
                rows[key] = [float(x) for x in line[len(key) :].split()]
    return rows


@pytest.fixture
def stl(tmp_path):
    v, f = box_mesh([0.2, 0.3, 0.4])
    path = tmp_path / "box.stl"
    trimesh.Trimesh(v + np.array([0.1, 0.0, 0.0]), f, process=False).export(path)
    return path


def test_build_then_eval_library(tmp_path, stl, capsys):
    lib = tmp_path / "box.kssf.npz"
    argv = ["field", "build", str(stl), "-o", str(lib), "--gamma", "2.5", "--weighting", "area"]
    assert main(argv) == 0
    assert "12 triangles" in capsys.readouterr().out
    field = SafetyField.load(lib)
    assert field.gamma == 2.5 and field.weighting == "area"
    r, v = np.array([1.0, 0.5, -0.2]), np.array([0.1, -0.3, 0.2])
    code = main(["field", "eval", str(lib), "--point", *map(str, r), "--velocity", *map(str, v)])
    assert code == 0
    rows = _parse(capsys.readouterr().out)
    assert math.isclose(rows["CSF"][0], field.value(r, v), rel_tol=1e-9)
    np.testing.assert_allclose(rows["gradient dCSF/dr"], field.gradient(r, v), rtol=1e-9)
    np.testing.assert_allclose(
        rows["evasive displacement"], field.evasive_displacement(r, v), rtol=1e-9
    )
    # --gamma overrides a library's gamma
    assert main(["field", "eval", str(lib), "--point", "1", "0", "0", "--gamma", "7"]) == 0
    rows = _parse(capsys.readouterr().out)
    assert math.isclose(rows["CSF"][0], field.with_gamma(7).value([1, 0, 0]), rel_tol=1e-9)


def test_eval_mesh_directly_with_scale(stl, capsys):
    argv = ["field", "eval", str(stl), "--point", "0", "0", "1", "--gamma", "3", "--scale", "2"]
    assert main(argv) == 0
    rows = _parse(capsys.readouterr().out)
    field = SafetyField.from_file(stl, 3.0, scale=2.0)
    assert math.isclose(rows["CSF"][0], field.value([0, 0, 1]), rel_tol=1e-9)


def test_eval_below_gamma_bound_reports_undefined(stl, capsys):
    argv = ["field", "eval", str(stl), "--point", "0.5", "0", "0"]
    argv += ["--velocity", "-5", "0", "0", "--gamma", "0.01"]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "evasive displacement   undefined" in out and "eq. 2" in out
    assert _parse(out)["CSF"][0] < 0


def test_bad_input_exit_code_2(tmp_path, capsys):
    assert main(["field", "build", str(tmp_path / "none.stl"), "-o", str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["field", "eval", str(tmp_path / "none.stl"), "--point", "0", "0", "0"]) == 2


def test_bench_field_quick_writes_json(tmp_path, capsys):
    out = tmp_path / "bench" / "field.json"
    assert main(["bench", "field", "--quick", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert [r["triangles"] for r in res["offline"]][:2] == [12, 48]
    for row in res["offline"]:
        assert row["seconds"] > 0 and math.isfinite(row["triangles_per_s"])
    assert res["online_single_us"] > 0 and res["online_batched_ns_per_eval"] > 0
    modes = {(r["pairs"], r["mode"]) for r in res["online_batched"]}
    assert (100, "value") in modes and (1000, "value+gradient") in modes
    assert res["per_tick"]["pairs"] == 300
    rows = res["safety_field_batched"]
    assert {(r["pairs"], r["mode"]) for r in rows} == {
        (k, m) for k in (100, 1000) for m in ("value", "gradient", "value_and_gradient")
    }
    for r in rows:
        assert r["ns_per_eval"] > 0 and r["fieldbank_ns_per_eval"] > 0
        ratio = r["ns_per_eval"] / r["fieldbank_ns_per_eval"]
        assert r["ratio_to_fieldbank"] == pytest.approx(ratio)
    assert res["safety_field_batched_ratio_max"] == max(
        r["ratio_to_fieldbank"] for r in rows if r["pairs"] >= 1000)
    assert "targets:" in capsys.readouterr().out


def test_broken_bench_module_does_not_break_cli(monkeypatch, capsys):
    import importlib

    from kssf_qp.cli import bench_cmd

    real = importlib.import_module

    def fake(name, *a, **k):
        if name == "kssf_qp.bench.field":
            raise ImportError("simulated")
        return real(name, *a, **k)

    monkeypatch.setattr(bench_cmd.importlib, "import_module", fake)
    found = bench_cmd.discover()
    assert "field" in found and "unavailable" in found["field"][2]
    with pytest.raises(SystemExit, match="simulated"):
        found["field"][1](None)
