"""The run-file record: round trip, the simulator's meta forms, and rejected inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.sim.run_file import ARRAY_NAMES, RunData, as_run, load_run


def _arrays(run: RunData) -> dict:
    return {k: np.array(getattr(run, k)) for k in ARRAY_NAMES}


def test_save_load_round_trip(tmp_path, panda_run):
    path = panda_run.save(tmp_path / "run.npz")
    back = load_run(path)
    for k in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(back, k), getattr(panda_run, k), err_msg=k)
    assert back.meta == panda_run.meta
    assert [s.name for s in back.sources] == ["box", "forearm"]
    assert back.sources[0].geometry.kind == "box"
    np.testing.assert_allclose(back.sources[0].geometry.size, [0.2, 0.3, 0.25])
    assert [c.arm_index for c in back.control_points] == [0, 0, 0]
    assert back.arms[0].ee_frame == "panda_hand"
    np.testing.assert_allclose(back.qdot_max, 2.0)


def test_simulator_meta_forms_are_understood(panda_run, baxter_run):
    # the simulator writes arms and control points as names and geometry as a string
    meta = dict(baxter_run.meta)
    meta["arms"] = ["left", "right"]
    meta["control_points"] = [c["name"] for c in baxter_run.meta["control_points"]]
    meta["sources"] = [
        {"name": "box", "kind": "obstacle", "geometry": "box", "size": [0.2, 0.3, 0.25]},
        {"name": "scan", "kind": "obstacle", "geometry": "mesh"},
    ]
    d = _arrays(baxter_run)
    d["meta"] = meta
    run = as_run(d)
    assert [a.name for a in run.arms] == ["left", "right"]
    # control point names contain their arm's name -> coloured by that arm's m
    assert [c.arm_index for c in run.control_points] == [0, 0, 0, 1, 1, 1]
    assert run.sources[0].geometry.kind == "box"
    assert run.sources[1].geometry is None  # mesh data not in the file: a marker


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda a, m: a.pop("q"), "missing arrays"),
        (lambda a, m: a.__setitem__("q", a["q"][:-1]), r"run\.q"),
        (lambda a, m: a["q"].__setitem__((3, 1), np.nan), r"run\.q.*finite"),
        (lambda a, m: a["t"].__setitem__(2, a["t"][1]), r"run\.t.*increasing"),
        (lambda a, m: a["source_T"].__setitem__((0, 0, 0, 0), np.inf), r"run\.source_T"),
        (lambda a, m: a.__setitem__("ee_pos", a["ee_pos"][:, :, :2]), r"run\.ee_pos"),
        (lambda a, m: a["dp0"].__setitem__((0, 0, 0), np.inf), r"run\.dp0"),
        (lambda a, m: a.__setitem__("d_source", a["d_source"][:, :1]), r"run\.d_source.*S=2"),
        (lambda a, m: a["d_source"].__setitem__((0, 0), np.inf), r"run\.d_source.*inf"),
        (lambda a, m: a.pop("nonfinite"), "missing arrays.*nonfinite"),
        (lambda a, m: m.pop("sources"), "missing keys"),
        (lambda a, m: m["sources"].pop(), r"meta\.sources"),
        (lambda a, m: m["sources"][0].__setitem__("kind", "alien"), "obstacle|human|self"),
        (lambda a, m: m["sources"][0]["geometry"].__setitem__("size", [1, -1, 1]), "size"),
        (lambda a, m: m["control_points"][0].__setitem__("arm", "leg"), r"control_points\[0\]"),
        (lambda a, m: m.__setitem__("qdot_max", [1.0]), "qdot_max"),
    ],
)
def test_bad_runs_are_rejected(panda_run, mutate, match):
    arrays = _arrays(panda_run)
    meta = json.loads(json.dumps(panda_run.meta))
    mutate(arrays, meta)
    with pytest.raises(ConfigError, match=match):
        RunData.from_arrays(arrays, meta)


def test_nan_distances_and_arrows_are_allowed(panda_run):
    arrays = _arrays(panda_run)
    arrays["dp0"][5] = np.nan
    run = RunData.from_arrays(arrays, panda_run.meta)
    assert np.all(np.isnan(run.dp0[5]))
    assert np.all(np.isnan(run.d_self))  # single arm: no other-arm distance


def test_missing_or_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_run(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="cannot be read"):
        load_run(bad)
    with pytest.raises(ConfigError, match="JSON"):
        RunData.from_arrays({}, "{not json")
    with pytest.raises(ConfigError, match="RunData"):
        as_run(42)
