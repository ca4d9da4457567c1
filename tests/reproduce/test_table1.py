"""Table 1 reproduction: the comparison machinery on cases with known answers."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import trimesh

from kssf_qp.errors import ConfigError
from kssf_qp.reproduce.table1 import (
    SETUPS,
    LinkMesh,
    Table1Config,
    joint_segment,
    line_points,
    run_setup,
    run_table1,
    segment_points,
)
from kssf_qp.robot.data import resolve_robot_file


def _rod(length, radius=0.03):
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=24)
    return np.asarray(m.vertices), np.asarray(m.faces)


def _seg(length):
    return np.array([[0.0, 0.0, -length / 2], [0.0, 0.0, length / 2]])


@pytest.mark.parametrize("line", ["joint", "axis"])
def test_tiny_link_has_no_error(line):
    """A link much smaller than its distance to the box: COM == resultant."""
    V, F = _rod(0.002, radius=0.0005)
    res = run_table1(V, F, np.zeros(3), Table1Config(n_draws=10, line=line), _seg(0.002))
    for rep in ("line", "mesh"):
        assert res["measured"][rep]["norm_err_max_pct"] < 0.1, res["measured"]
        assert res["measured"][rep]["angle_max_deg"] < 0.05, res["measured"]


def test_longer_link_has_larger_error():
    cfg = Table1Config(n_draws=20, n_line=50)
    V, F = _rod(0.10)
    short = run_table1(V, F, np.zeros(3), cfg, _seg(0.10))
    V, F = _rod(0.40)
    long = run_table1(V, F, np.zeros(3), cfg, _seg(0.40))
    for rep in ("line", "mesh"):
        assert long["measured"][rep]["norm_err_mean_pct"] > short["measured"][rep][
            "norm_err_mean_pct"]
        assert short["measured"][rep]["norm_err_mean_pct"] > 0
    assert long["gamma_margin_min"] > 0    # the region keeps gamma above eq. 2's bound


def test_joint_line_on_the_rod_axis_equals_the_principal_axis_line():
    """For a rod whose joint segment is its axis, both line kinds are the same points."""
    V, F = _rod(0.3)
    kw = {"n_draws": 8, "n_line": 15}
    a = run_table1(V, F, np.zeros(3), Table1Config(line="axis", **kw))
    j = run_table1(V, F, np.zeros(3), Table1Config(line="joint", **kw), _seg(0.3))
    for rep in ("line", "mesh"):
        for k, val in a["measured"][rep].items():
            assert j["measured"][rep][k] == pytest.approx(val, rel=1e-9, abs=1e-12), (rep, k)


def test_line_points_as_many_as_triangles_by_default():
    V, F = _rod(0.2)
    res = run_table1(V, F, np.zeros(3), Table1Config(n_draws=2), _seg(0.2))
    assert res["line_points"] == len(F) == res["link_triangles"]
    assert res["line_length_m"] == pytest.approx(0.2)
    assert res["line_mid_to_com_m"] == pytest.approx(0.0, abs=1e-12)


def test_line_points_span_the_principal_axis():
    V, _ = _rod(0.5)
    pts = line_points(V, 11)
    np.testing.assert_allclose(pts[:, :2], 0, atol=1e-9)       # cylinder axis is z
    np.testing.assert_allclose(sorted([pts[0, 2], pts[-1, 2]]), [-0.25, 0.25], atol=1e-9)
    seg = segment_points([[0, 0, 0], [1.0, 2.0, 2.0]], 5)
    np.testing.assert_allclose(seg[[0, 2, 4]], [[0, 0, 0], [0.5, 1, 1], [1, 2, 2]])


def test_joint_segment_of_baxter_forearm_is_the_urdf_w1_origin():
    """Against the URDF text itself: joint right_w1's <origin xyz> in right_upper_forearm."""
    urdf = resolve_robot_file("baxter_description/urdf/baxter.urdf")
    model = pin.buildModelFromUrdf(str(urdf))
    seg = joint_segment(model, "right_upper_forearm")
    joint = next(j for j in ET.parse(urdf).getroot().iter("joint")
                 if j.get("name") == "right_w1")
    assert joint.find("parent").get("link") == "right_upper_forearm"
    xyz = [float(x) for x in joint.find("origin").get("xyz").split()]
    np.testing.assert_allclose(seg, [[0, 0, 0], xyz], atol=1e-12)
    with pytest.raises(ConfigError, match="child joints"):
        joint_segment(model, "right_gripper")  # on w2's chain end (no single child)


@pytest.mark.parametrize("kw", [{"line": "curve"}, {"n_draws": 0}, {"n_line": 1},
                                {"distance_range_m": (0.0, 1.0)},
                                {"distance_range_m": (1.0, 0.5)}])
def test_bad_config_is_a_typed_error(kw):
    V, F = _rod(0.1)
    with pytest.raises(ConfigError):
        run_table1(V, F, np.zeros(3), Table1Config(**kw), _seg(0.1))


def test_joint_line_without_segment_and_bad_setup_are_typed_errors():
    V, F = _rod(0.1)
    with pytest.raises(ConfigError, match="segment"):
        run_table1(V, F, np.zeros(3), Table1Config())
    link = LinkMesh("rod", V, F, np.zeros(3), _seg(0.1))
    with pytest.raises(ConfigError, match="setup"):
        run_setup(link, "nope")
    with pytest.raises(ConfigError, match="seeds"):
        run_setup(link, "paper", seeds=0)


def test_setups_and_seed_range():
    assert SETUPS["paper"].line == "joint" and SETUPS["paper"].n_line is None
    assert SETUPS["paper"].distance_range_m == (0.5, 1.0)
    assert SETUPS["axis"].line == "axis" and SETUPS["axis"].distance_range_m == (0.3, 1.0)
    V, F = _rod(0.3)
    link = LinkMesh("rod", V, F, np.array([0.0, 0.0, 0.02]), _seg(0.3))
    res = run_setup(link, "paper", n_draws=5, seeds=3)
    assert res["setup"] == "paper" and res["seeds"] == 3
    for rep in ("line", "mesh"):
        for k, (lo, hi) in res["seed_range"][rep].items():
            assert lo <= res["measured"][rep][k] <= hi
            assert lo < hi  # three different draws, not one repeated
