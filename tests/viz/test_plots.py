"""Plots are written, are PNGs, are not blank, and show the data (different data ->
different pixels)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from kssf_qp.errors import ConfigError
from kssf_qp.plots import plot_compare, plot_exp2, plot_run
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
    assert names == ["distances.png", "joint_velocities.png", "m_ee.png", "safety_index.png"]
    for p in paths:
        _assert_not_blank(p)


def test_plot_run_shows_the_data(tmp_path, panda_run):
    a = plot_run(panda_run, tmp_path / "a")
    arrays = {k: np.array(v) for k, v in panda_run.arrays.items()}
    arrays["d_obstacle"] = arrays["d_obstacle"][::-1].copy()  # another curve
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
    assert len(paths) == 4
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
