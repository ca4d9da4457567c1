"""Every demo in ``demos/`` runs with small arguments and produces the numbers it claims.

The demos are loaded from their files (their names start with digits, so they are not
importable modules) and their ``main(argv)`` is called; the tests check the returned
records against independent computations, not just that nothing raised. Closed-loop
demos get a generous fail-safe tick budget so that a loaded machine cannot turn ticks
into protective stops and change the trajectory.
"""

from __future__ import annotations

import importlib.util
import itertools
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kssf_qp.field import SafetyField
from kssf_qp.sim.metrics import METRIC_NAMES
from kssf_qp.sim.run_file import load_run

DEMOS = Path(__file__).resolve().parents[2] / "demos"
BUDGET = ["--tick-budget-s", "1.0"]  # [s]: no overrun stops, reproducible runs


def load_demo(stem: str):
    """Import ``demos/<stem>.py`` as a module (once per test session)."""
    name = f"kssf_demo_{stem}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, DEMOS / f"{stem}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_demo_files_are_numbered_and_listed_in_readme():
    files = sorted(p.name for p in DEMOS.glob("[0-9][0-9]_*.py"))
    assert [f[:2] for f in files] == [f"{i:02d}" for i in range(1, len(files) + 1)], files
    readme = (DEMOS / "README.md").read_text()
    missing = [f for f in files if f not in readme]
    assert not missing, f"demos not listed in demos/README.md: {missing}"
    for f in files:
        src = (DEMOS / f).read_text()
        assert src.startswith('"""'), f"{f}: no module docstring"
        assert 'if __name__ == "__main__":' in src and "def main(argv=None)" in src, f


def test_01_box_field_script_runs_as_main():
    out = subprocess.run([sys.executable, str(DEMOS / "01_box_field.py"), "--samples", "2000"],
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    rows = re.findall(r"^\s+(\d+\.\d+)\s+(-?\d+\.\d+)\s+(-?\d+\.\d+)\s+(-?\d+\.\d+)\s+"
                      r"(\d+\.\d+)$", out.stdout, flags=re.M)
    assert len(rows) == 5, out.stdout
    toward = [float(r[1]) for r in rows]
    assert all(a > b for a, b in itertools.pairwise(toward)), out.stdout


def test_01_box_field():
    res = load_demo("01_box_field").main(["--samples", "20000"])
    box = SafetyField.box([0.2, 0.2, 0.2], 2.75)
    bowl = 2.75 * (((res.points - box.m1) ** 2).sum(axis=1) + np.trace(box.cov))
    np.testing.assert_allclose(res.static_value, bowl, rtol=1e-12)
    assert np.all(res.static_value > 0), res.static_value
    u = res.points - box.m1
    cos = (res.displacement * u).sum(1) / np.linalg.norm(res.displacement, axis=1) / \
        np.linalg.norm(u, axis=1)
    assert np.all(cos > 1 - 1e-12), cos  # eq. 11 points straight away from the centroid
    np.testing.assert_allclose(np.linalg.norm(res.displacement, axis=1),
                               1.0 / res.static_value, rtol=1e-12)  # |dp0| = 1/CSF
    assert res.mc_rel_error < 5e-3, res.mc_rel_error
    assert res.gradient_fd_error < 1e-8, res.gradient_fd_error
    # condition (ii): moving toward the box the field drops with speed, moving away it grows
    assert np.all(np.diff(res.toward) < 0), res.toward
    assert np.all(np.diff(res.away) > 0), res.away
    assert np.all(res.dcsf_dspeed_toward < 0), res.dcsf_dspeed_toward
    assert res.toward[0] == pytest.approx(res.away[0], rel=1e-15)  # both static at speed 0


def test_02_mesh_field_and_library(tmp_path):
    res = load_demo("02_mesh_field_and_library").main(["--points", "2000",
                                                        "--out", str(tmp_path)])
    assert res.n_triangles > 1000, res.n_triangles  # a real link mesh, not a box
    lib = tmp_path / "panda_link4.kssf.npz"
    assert lib.is_file() and lib.stat().st_size == res.library_bytes
    assert res.roundtrip_max_abs_diff == 0.0  # the library round trip is bit-exact
    assert res.bank_vs_field_max_rel_diff < 1e-12
    assert res.values.shape == (2000,) and np.all(res.values > 0)
    loaded = SafetyField.load(lib)
    fresh = SafetyField.from_file(res.mesh_file, 2.75)
    for name in ("m1", "M2", "m3"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(fresh, name), err_msg=name)
    assert loaded.mesh_hash == fresh.mesh_hash


def test_03_moving_source_frames():
    res = load_demo("03_moving_source_frames").main(["--steps", "5"])
    assert res.fd_max_error < 1e-6, res.fd_max_error  # eq. 4 is d/dt of eq. 3
    # eq. 3 is a rigid change of frame: distances to the box origin are preserved
    np.testing.assert_allclose(np.linalg.norm(res.r, axis=1),
                               np.linalg.norm(res.point_w - res.box_center_w, axis=1),
                               rtol=1e-12)
    assert np.all(np.diff(np.linalg.norm(res.r, axis=1)) < 0)  # the box approaches...
    assert np.all(res.kinetic < res.static), (res.kinetic, res.static)  # ...cond. (ii)
    away = ((res.point_w - res.box_center_w) * res.dp0_w).sum(axis=1)
    assert np.all(away > 0), away


def test_04_panda_kinematics_and_evasion(panda):
    res = load_demo("04_panda_kinematics_and_evasion").main([])
    assert res.max_diff_dp0 < 1e-12 and res.max_diff_qdot0 < 1e-12
    assert len(res.cp_names) == 7 and np.all(np.isfinite(res.qdot0))
    u = res.cp_pos - res.box_center
    cos = (res.dp0 * u).sum(1) / np.linalg.norm(res.dp0, axis=1) / np.linalg.norm(u, axis=1)
    assert np.all(cos > 1 - 1e-9), cos  # robot at rest, static box: radial repulsion
    assert res.field_rate > 0 and res.ee_speed > 1e-3
    assert res.ee_speed_null < 1e-9  # eq. 13's projection leaves the hand still
    # the printed rate of sum_S CSF along qdot0 vs a central difference in q
    robot = panda
    box = SafetyField.box([0.2, 0.2, 0.2], 2.75)
    h = 1e-6

    def total(q):
        return box.value(robot.kinematics(q).cp_positions - res.box_center).sum()

    q0 = np.array(robot.q_neutral)
    fd = (total(q0 + h * res.qdot0) - total(q0 - h * res.qdot0)) / (2 * h)
    assert fd == pytest.approx(res.field_rate, rel=1e-5), (fd, res.field_rate)


def test_05_panda_moving_obstacle(tmp_path):
    out = tmp_path / "run.npz"
    res = load_demo("05_panda_moving_obstacle").main(["--duration", "2.0", *BUDGET,
                                                       "--out", str(out)])
    assert set(res.metrics) == set(METRIC_NAMES), set(METRIC_NAMES) ^ set(res.metrics)
    m = res.metrics
    assert m["ticks"] == 500 and m["duration_s"] == pytest.approx(2.0)
    assert m["joint_position_violations"] == 0 and m["joint_velocity_violations"] == 0
    assert m["protective_stops"] == 0 and m["nonfinite_commands"] == 0
    assert m["min_distance_obstacle_m"] > 0.1, m  # the box is still far at t = 2 s
    assert m["min_distance_human_m"] is None and m["relaxation_min_m"] is not None
    run = load_run(out)
    assert run.q.shape == (500, 7) and run.meta["controller"] == "hqp"
    assert np.nanmin(run.d_obstacle) == pytest.approx(m["min_distance_obstacle_m"])


def test_06_compare_controllers(capsys):
    table = load_demo("06_compare_controllers").main(["--duration", "3.5", *BUDGET])
    printed = capsys.readouterr().out
    assert list(table) == ["none", "pinv", "hqp"]
    for name, metrics in table.items():
        assert set(metrics) == set(METRIC_NAMES), name
        row = re.search(rf"^{name}\s+(-?[\d.e+-]+)\s", printed, flags=re.M)
        assert row, printed
        assert float(row.group(1)) == pytest.approx(metrics["min_distance_obstacle_m"] * 100,
                                                    rel=1e-3)
    none, pinv, hqp = table["none"], table["pinv"], table["hqp"]
    assert none["relaxation_min_m"] is None and none["ee_position_error_max_m"] < 1e-6
    assert none["min_distance_obstacle_m"] < 0.02, none  # CLIK alone lets the box hit
    for m in (pinv, hqp):  # the evasive controllers keep clear, trading hand accuracy
        assert m["min_distance_obstacle_m"] > none["min_distance_obstacle_m"] + 0.05, m
        assert m["relaxation_min_m"] < 1.0 and m["relaxed_time_s"] > 0
    assert hqp["joint_position_violations"] == 0


def test_07_recording(tmp_path):
    html = tmp_path / "sub" / "rec.html"
    res = load_demo("07_recording").main(["--out", str(html), "--duration", "1.0", *BUDGET])
    assert res.html == html and html.is_file()
    assert res.html_bytes == html.stat().st_size > 100_000
    text = html.read_text()
    assert "<html" in text.lower() and "<script src" not in text.lower()  # self-contained
    run = load_run(res.run_file)
    assert run.t.shape == (res.ticks,) == (250,)
    assert run.meta["task"] == "panda_moving_obstacle"
    assert res.metrics["protective_stops"] == 0 and res.metrics["ticks"] == 250
