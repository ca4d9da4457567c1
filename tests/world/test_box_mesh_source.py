"""Box and mesh sources: state from the motion, field built once from the right shape, config."""

import numpy as np
import pytest
import trimesh

from kssf_qp.errors import ConfigError, KssfError
from kssf_qp.field import SafetyField
from kssf_qp.world import (
    BoxSource,
    ConstantTwist,
    LinearTrapezoid,
    MeshSource,
    Source,
    SourceState,
    Static,
)

from .helpers import fd_twist, random_pose


def test_box_source_state_is_the_motion_with_the_box_field():
    rng = np.random.default_rng(0)
    m = ConstantTwist(random_pose(rng), [0.1, -0.2, 0.3], [0.0, 0.5, -0.4])
    src = BoxSource("forearm", "human", [0.08, 0.08, 0.3], m, gamma=2.75, kinetic=False)
    assert isinstance(src, Source)
    st = src.state(1.3)
    assert isinstance(st, SourceState)
    assert (st.name, st.kind, st.kinetic, st.valid) == ("forearm", "human", False, True)
    np.testing.assert_allclose(st.T_wl, m.sample(1.3).T_wl)
    v, w = fd_twist(lambda t: src.state(t).T_wl, 1.3)
    np.testing.assert_allclose(st.v_o, v, atol=1e-6)
    np.testing.assert_allclose(st.omega, w, atol=1e-6)
    # the field is the box of that size, built once
    assert src.state(2.0).field is st.field
    ref = SafetyField.box([0.08, 0.08, 0.3], 2.75)
    np.testing.assert_allclose(st.field.M2, ref.M2)
    np.testing.assert_allclose(np.ptp(st.field.vertices, axis=0), [0.08, 0.08, 0.3])
    kind, size = src.geometry()
    assert kind == "box" and np.allclose(size, [0.08, 0.08, 0.3])
    np.testing.assert_array_equal(src.true_pose(0.4), src.state(0.4).T_wl)


def test_box_source_field_is_centred_on_the_body_origin():
    """Static field gamma (|r - m1|^2 + tr Cov) with m1 = 0 for a box centred on l's origin."""
    src = BoxSource("b", "obstacle", [0.2, 0.4, 0.6], Static(np.eye(4)), gamma=2.0)
    f = src.state(0.0).field
    np.testing.assert_allclose(f.m1, 0.0, atol=1e-15)
    r = np.array([0.5, -0.3, 0.2])
    assert f.value(r) == pytest.approx(2.0 * (r @ r + np.trace(f.M2)))


@pytest.mark.parametrize(
    "kwargs, where",
    [
        ({"size": [0.1, 0.0, 0.1]}, "size"),
        ({"size": [0.1, -1, 0.1]}, "size"),
        ({"size": [0.1, 0.1]}, "size"),
        ({"size": [0.1, np.nan, 0.1]}, "size"),
        ({"gamma": 0.0}, "gamma"),
        ({"kind": "robot"}, "kind"),
        ({"weighting": "volume"}, "weighting"),
        ({"motion": np.eye(4)}, "motion"),
        ({"kinetic": 1}, "kinetic"),
        ({"name": ""}, "name"),
    ],
)
def test_box_source_bad_inputs(kwargs, where):
    args = {"name": "b", "kind": "obstacle", "size": [0.1, 0.1, 0.1],
            "motion": Static(np.eye(4)), "gamma": 1.0} | kwargs  # fmt: skip
    with pytest.raises(ConfigError) as info:
        BoxSource(**args)
    assert info.value.path == where, str(info.value)


def test_box_from_config():
    cfg = {
        "type": "box",
        "name": "virtual_forearm",
        "size": [0.08, 0.08, 0.3],
        "motion": {"type": "linear_trapezoid", "pose": {"position": [1.0, -0.3, 0.2]},
                   "direction": [-1, 0, 0], "distance": 0.5, "v_max": 0.5, "a_max": 1.0,
                   "t_start": 1.0},
    }  # fmt: skip
    src = BoxSource.from_config(cfg, "sources[0]", gamma=2.75)
    assert isinstance(src.motion, LinearTrapezoid) and src.kind == "obstacle" and src.kinetic
    np.testing.assert_allclose(src.state(10.0).T_wl[:3, 3], [0.5, -0.3, 0.2])
    assert not BoxSource.from_config(cfg, "s", 2.75, kinetic=False).kinetic
    assert BoxSource.from_config(cfg | {"kinetic": True}, "s", 2.75, kinetic=False).kinetic
    default = BoxSource.from_config({"name": "b", "size": [1, 1, 1]}, "s", 1.0)
    np.testing.assert_array_equal(default.state(0).T_wl, np.eye(4))


@pytest.mark.parametrize(
    "cfg, path, text",
    [
        ({"name": "b", "size": [0.1, 0.0, 0.1]}, "sources[3].size", "every entry must be > 0"),
        ({"name": "b"}, "sources[3].size", "missing"),
        ({"name": "b", "size": [1, 1, 1], "colour": "red"}, "sources[3].colour",
         "allowed: type, name, kind, size, motion, kinetic"),
        ({"name": "b", "size": [1, 1, 1], "kind": "wall"}, "sources[3].kind",
         "obstacle, human, self"),
        ({"name": "b", "size": [1, 1, 1], "motion": {"type": "static", "pose": {"rpy": [0, 0]}}},
         "sources[3].motion.pose.rpy", "shape (3,)"),
        ({"name": "b", "size": [1, 1, 1], "kinetic": "yes"}, "sources[3].kinetic", "true or false"),
        ({"type": "mesh", "name": "b", "size": [1, 1, 1]}, "sources[3].type", "'box'"),
    ],
)  # fmt: skip
def test_box_config_errors_name_the_key_path(cfg, path, text):
    with pytest.raises(ConfigError) as info:
        BoxSource.from_config(cfg, "sources[3]", gamma=1.0)
    assert info.value.path == path, str(info.value)
    assert text in str(info.value)


@pytest.fixture
def mesh_file(tmp_path):
    mesh = trimesh.creation.box(extents=[0.2, 0.3, 0.4])
    path = tmp_path / "part.stl"
    mesh.export(path)
    return path


def test_mesh_source_from_file_and_config(mesh_file):
    T = random_pose(np.random.default_rng(1))
    src = MeshSource.from_file("part", mesh_file, 2.0, Static(T), scale=2.0)
    kind, V, F = src.geometry()
    assert kind == "mesh" and F.shape == (12, 3)
    np.testing.assert_allclose(np.ptp(V, axis=0), [0.4, 0.6, 0.8], atol=1e-6)
    st = src.state(0.0)
    np.testing.assert_allclose(st.T_wl, T)
    ref = SafetyField.box([0.4, 0.6, 0.8], 2.0)
    np.testing.assert_allclose(st.field.M2, ref.M2, atol=1e-9)
    cfg = {"type": "mesh", "name": "part", "file": mesh_file.name, "kind": "self",
           "motion": {"type": "constant_twist", "v": [0, 0, 1]}}  # fmt: skip
    src2 = MeshSource.from_config(cfg, "sources[1]", 2.0, base_dir=mesh_file.parent)
    assert src2.kind == "self"
    np.testing.assert_allclose(src2.state(2.0).T_wl[:3, 3], [0, 0, 2])


def test_mesh_source_errors(mesh_file, tmp_path):
    with pytest.raises(ConfigError, match="no such mesh file") as info:
        MeshSource.from_config(
            {"name": "p", "file": "missing.stl"}, "sources[1]", 1.0, base_dir=tmp_path
        )
    assert info.value.path == "sources[1].file"
    with pytest.raises(ConfigError) as info:
        MeshSource.from_config({"name": "p", "file": str(mesh_file), "scale": 0}, "sources[1]", 1.0)
    assert info.value.path == "sources[1].scale"
    with pytest.raises(ConfigError, match="unknown key; allowed: "):
        MeshSource.from_config({"name": "p", "file": str(mesh_file), "size": 1}, "s", 1.0)
    with pytest.raises(ConfigError, match="SafetyField"):
        MeshSource("p", "obstacle", object(), Static(np.eye(4)))
    bad = tmp_path / "garbage.stl"
    bad.write_text("not a mesh")
    with pytest.raises(KssfError):
        MeshSource.from_file("p", bad, 1.0, Static(np.eye(4)))


def test_pose_convention_matches_a_field_built_in_the_world():
    """T_wl maps l to w: the box field evaluated at to_local(r_w) equals the field of the
    box mesh moved into the world and evaluated at r_w (static field)."""
    from kssf_qp.field import to_local

    rng = np.random.default_rng(11)
    T = random_pose(rng, 0.5)
    src = BoxSource("b", "obstacle", [0.3, 0.2, 0.5], Static(T), gamma=1.5)
    st = src.state(0.0)
    V_w = st.field.vertices @ T[:3, :3].T + T[:3, 3]
    world = SafetyField.from_mesh(V_w, st.field.faces, 1.5)
    r_w = rng.uniform(-1, 1, (20, 3))
    local = to_local(st.T_wl, st.v_o, st.omega, r_w, np.zeros((20, 3)))
    np.testing.assert_allclose(st.field.value(local.r), world.value(r_w), rtol=1e-10)


def test_box_state_memo_never_serves_another_instant():
    """state/true_pose are memoised per t; alternating instants still give each its own
    sample, equal to the motion's, and read-only."""
    rng = np.random.default_rng(51)
    T0 = random_pose(rng)
    m = LinearTrapezoid(T0, v_max=0.4, a_max=1.0, t_start=0.2, p_goal=T0[:3, 3] + [0.3, -0.1, 0.2])
    box = BoxSource("b", "obstacle", [0.1, 0.2, 0.3], m, 2.0)
    ts = rng.uniform(-0.5, m.t_end + 0.5, 60)
    for t in np.r_[ts, ts[::-1], ts[:5], ts[:5]]:
        t = float(t)
        s, ref = box.state(t), m.sample(t)
        np.testing.assert_array_equal(s.T_wl, ref.T_wl, err_msg=f"t={t}")
        np.testing.assert_array_equal(s.v_o, ref.v_o, err_msg=f"t={t}")
        np.testing.assert_array_equal(box.true_pose(t), ref.T_wl, err_msg=f"t={t}")
        for a in (s.T_wl, s.v_o, s.omega):
            with pytest.raises(ValueError):
                a[...] = 0.0
    assert box.state(m.t_end + 1.0) is box.state(m.t_end + 2.0)  # at rest: one state object
