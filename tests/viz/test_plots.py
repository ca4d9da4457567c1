"""Plots are written, are PNGs, are not blank, and show the data (different data ->
different pixels)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from kssf_qp.errors import ConfigError
from kssf_qp.plots import (
    RELAXED_RGBA,
    distance_figure,
    plot_compare,
    plot_exp2,
    plot_run,
    relaxed_intervals,
    tick_time_figure,
)
from kssf_qp.sim.run_file import RunData


def _assert_not_blank(path):
    assert path.is_file() and path.stat().st_size > 5000, path
    img = imread(path)[..., :3]
    assert img.shape[0] > 200 and img.shape[1] > 300
    # a blank (single-colour) figure has zero variance; a plot with lines and text has a
    # fair share of non-white pixels and several distinct colours
    assert float(img.var()) > 1e-3, path
    non_white = np.mean(np.any(img < 0.95, axis=-1))
    assert non_white > 0.02, (path, non_white)
    c8 = (img * 255).astype(np.uint32).reshape(-1, 3)
    colours = np.unique(c8[:, 0] << 16 | c8[:, 1] << 8 | c8[:, 2])
    assert len(colours) > 20, (path, len(colours))
    return img


def test_plot_run_writes_the_figures(tmp_path, baxter_run):
    paths = plot_run(baxter_run, tmp_path)
    names = sorted(p.name for p in paths)
    assert names == ["distances.png", "joint_velocities.png", "m_ee.png", "safety_index.png",
                     "tick_time.png"]
    for p in paths:
        _assert_not_blank(p)


def test_plot_run_shows_the_data(tmp_path, panda_run):
    a = plot_run(panda_run, tmp_path / "a")
    arrays = {k: np.array(v) for k, v in panda_run.arrays.items()}
    arrays["d_source"] = arrays["d_source"][::-1].copy()  # other curves
    arrays["m"] = 1.0 - arrays["m"]
    other = RunData.from_arrays(arrays, panda_run.meta)
    b = plot_run(other, tmp_path / "b")
    for pa, pb in zip(a, b, strict=True):
        if pa.name in ("distances.png", "m_ee.png"):
            ia, ib = imread(pa), imread(pb)
            assert ia.shape == ib.shape and np.mean(np.abs(ia - ib)) > 1e-3, pa.name


def test_plot_run_accepts_the_simulator_dict_and_a_path(tmp_path, panda_run):
    npz = panda_run.save(tmp_path / "run.npz")
    paths = plot_run(npz, tmp_path / "from_path")
    assert len(paths) == 5
    with np.load(npz) as z:
        d = {k: z[k] for k in z.files}
    import json

    d["meta"] = json.loads(str(d["meta"]))
    paths = plot_run(d, tmp_path / "from_dict")
    for p in paths:
        _assert_not_blank(p)


def test_plot_compare_overlays_controllers(tmp_path, baxter_run):
    runs = {"pinv": baxter_run, "hqp": baxter_run}
    paths = plot_compare(runs, tmp_path)
    assert sorted(p.name for p in paths) == [
        "compare_distances.png",
        "compare_ee_error.png",
        "compare_joint_speed.png",
        "compare_m.png",
        "compare_tick_time.png",
    ]
    for p in paths:
        _assert_not_blank(p)
    with pytest.raises(ConfigError, match="runs"):
        plot_compare({}, tmp_path)


def test_plot_exp2(tmp_path):
    p = plot_exp2([0.5, 1.0, 2.0], [1.0, 3.0, 6.0], [2.0, 9.0, 18.0], tmp_path / "exp2.png")
    _assert_not_blank(p)
    with pytest.raises(ConfigError, match="equal-length"):
        plot_exp2([0.5, 1.0], [1.0], [2.0, 3.0], tmp_path / "bad.png")
    with pytest.raises(ConfigError, match="finite"):
        plot_exp2([0.5, np.nan], [1.0, 2.0], [2.0, 3.0], tmp_path / "bad.png")


def test_bad_speed_limits_are_rejected(tmp_path, panda_run):
    with pytest.raises(ConfigError, match="qdot_max"):
        plot_run(panda_run, tmp_path, qdot_max=np.zeros(panda_run.q.shape[1]))


def _with(run: RunData, **arrays) -> RunData:
    a = {k: np.array(v) for k, v in run.arrays.items()}
    a.update(arrays)
    return RunData.from_arrays(a, run.meta)


def test_relaxed_intervals_are_the_runs_of_m_below_one(panda_run):
    T = panda_run.n_samples
    m = np.ones((T, 1))
    m[10:20] = 0.5
    m[30:31] = 0.99
    m[40:50] = 0.2
    stopped = np.zeros(T, dtype=bool)
    stopped[40:50] = True  # a protective stop's m is not the relaxation's
    run = _with(panda_run, m=m, stopped=stopped)
    t, dt = run.t, run.period_s
    assert relaxed_intervals(run) == [(t[10], t[19] + dt), (t[30], t[30] + dt)]
    assert relaxed_intervals(_with(panda_run, m=np.ones((T, 1)))) == []


def _shaded(ax) -> int:
    return sum(1 for p in ax.patches if np.allclose(p.get_facecolor(), RELAXED_RGBA))


def test_distance_plot_has_one_curve_per_source_and_shades_relaxation(tmp_path, baxter_run):
    spans = relaxed_intervals(baxter_run)
    assert spans  # the fixture relaxes at times
    fig = distance_figure(baxter_run, "t", spans)
    ax = fig.axes[0]
    labels = [x.get_text() for x in ax.get_legend().get_texts()]
    d_box = np.nanmin(baxter_run.d_source[:, 0])
    d_arm = np.nanmin(baxter_run.d_source[:, 1])
    assert labels == [
        "relaxed (m < 1)",
        f"box (obstacle): min {d_box:.3f} m",
        f"forearm (human): min {d_arm:.3f} m",
        f"other arm: min {np.nanmin(baxter_run.d_self):.3f} m",
    ]
    assert _shaded(ax) == len(spans)
    # the curves are the run's per-source arrays
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), baxter_run.d_source[:, 0])
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), baxter_run.d_source[:, 1])
    # shading shows in the written PNG: same run without relaxation -> other pixels
    a = plot_run(baxter_run, tmp_path / "a")[0]
    b = plot_run(_with(baxter_run, m=np.ones_like(baxter_run.m)), tmp_path / "b")[0]
    assert np.mean(np.abs(imread(a) - imread(b))) > 1e-3


def test_tick_time_plot_marks_the_period(panda_run):
    us = np.full(panda_run.n_samples, 300.0)
    us[7] = 5000.0  # one tick over the 4 ms period
    run = _with(panda_run, tick_us=us)
    fig = tick_time_figure(run, "t", [])
    ax, ax2 = fig.axes
    labels = [x.get_text() for x in ax.get_legend().get_texts()]
    assert "period 4000 us" in labels and "over the period: 1" in labels
    assert "median 300 us" in labels
    late = next(ln for ln in ax.lines if ln.get_label() == "over the period: 1")
    assert late.get_xdata().tolist() == [run.t[7]]
    assert sum(p.get_height() for p in ax2.patches) == run.n_samples  # histogram of all ticks
