"""Scene content without a browser: node transforms vs Pinocchio, arrows, decimation,
colours, and the meshcat server process handling."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import ConfigError, MeshError
from kssf_qp.viz.arrows import HIDDEN_SCALE, arrow_transforms, rotation_z_to, unit_arrow_mesh
from kssf_qp.viz.colors import M_GREEN, M_RED, m_to_rgb, rgb_to_hex
from kssf_qp.viz.robot_meshes import decimate, visual_meshes
from kssf_qp.viz.scene import SceneLayout


def test_robot_node_transforms_match_pinocchio(panda_urdf, panda_run):
    lay = SceneLayout(
        panda_urdf.model, panda_urdf.visual, panda_run.sources, panda_run.control_points,
        panda_run.arms,
    )
    rng = np.random.default_rng(11)
    data = panda_urdf.model.createData()
    lo, hi = panda_urdf.model.lowerPositionLimit, panda_urdf.model.upperPositionLimit
    for trial in range(5):
        q = lo + (hi - lo) * rng.uniform(size=panda_urdf.model.nq)
        i = int(rng.integers(panda_run.n_samples))
        T = lay.transforms(q, panda_run.source_T[i], panda_run.cp_pos[i], panda_run.dp0[i])
        assert T.shape == (len(lay.node_paths), 4, 4)
        pin.framesForwardKinematics(panda_urdf.model, data, q)
        gdata = pin.GeometryData(panda_urdf.visual)  # Pinocchio's own geometry placements
        pin.updateGeometryPlacements(panda_urdf.model, data, panda_urdf.visual, gdata)
        for k, mesh in enumerate(lay.meshes):
            want = gdata.oMg[mesh.geometry_id].homogeneous
            np.testing.assert_allclose(T[k], want, atol=1e-12, err_msg=f"trial {trial} q={q}")
        n_r = len(lay.robot_paths)
        np.testing.assert_allclose(T[n_r : n_r + 2], panda_run.source_T[i])
        cps = T[n_r + 2 : n_r + 5]
        np.testing.assert_allclose(cps[:, :3, 3], panda_run.cp_pos[i])
        ee = T[-1]
        np.testing.assert_allclose(
            ee[:3, 3], data.oMf[panda_urdf.model.getFrameId("panda_hand")].translation
        )


def test_robot_meshes_cover_every_geometry(baxter_urdf):
    meshes = visual_meshes(baxter_urdf.visual)
    assert len(meshes) == len(baxter_urdf.visual.geometryObjects)
    assert sum(m.n_triangles for m in meshes) > 300_000  # the DAE meshes, not boxes
    for m in meshes:
        assert m.faces.max() < len(m.vertices) and m.vertices.dtype == np.float32
    # primitives (Baxter has boxes, cylinders, spheres) are tessellated to their size
    box = next(m for m in meshes if m.name == "display_0")
    go = baxter_urdf.visual.geometryObjects[box.geometry_id]
    np.testing.assert_allclose(np.ptp(box.vertices, axis=0), 2 * go.geometry.halfSide, rtol=1e-6)


def test_rotation_z_to_maps_z_onto_u():
    rng = np.random.default_rng(3)
    dirs = [*rng.normal(size=(50, 3)), np.array([0, 0, -1.0]), np.array([0, 0, 1.0])]
    for u in dirs:
        u = u / np.linalg.norm(u)
        R = rotation_z_to(u)
        np.testing.assert_allclose(R @ [0, 0, 1], u, atol=1e-12, err_msg=str(u))
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)


def test_arrow_tip_is_at_base_plus_scaled_dp0():
    v, f = unit_arrow_mesh()
    assert f.max() < len(v) and v[:, 2].min() == 0.0 and v[:, 2].max() == 1.0
    base = np.array([[0.1, 0.2, 0.3], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.5, 0.5, 0.5]])
    vec = np.array([[2.0, 0.0, 0.0], [0.0, -0.5, 0.5], [0.0, 0.0, 0.0], [np.nan, 1.0, 0.0]])
    T = arrow_transforms(base, vec, ref=2.0, max_len_m=0.3)
    tip = T[:, :3, :3] @ np.array([0, 0, 1.0]) + T[:, :3, 3]
    np.testing.assert_allclose(tip[0], base[0] + [0.3, 0, 0], atol=1e-12)  # |v| = ref
    L = 0.3 * np.sqrt(0.5) / 2.0
    np.testing.assert_allclose(tip[1], base[1] + L * np.array([0, -1, 1]) / np.sqrt(2), atol=1e-12)
    for k in (2, 3):  # zero and NaN vectors: hidden, finite
        assert np.all(np.isfinite(T[k]))
        assert np.abs(T[k, :3, :3]).max() <= HIDDEN_SCALE
    # longer than ref saturates at max_len_m
    T = arrow_transforms(base[:1], 10 * vec[:1], ref=2.0, max_len_m=0.3)
    assert np.linalg.norm(T[0, :3, 2]) == pytest.approx(0.3)


def test_decimate_bounds_triangles_and_geometry():
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=5, radius=0.2)  # 20480 triangles
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    v2, f2 = decimate(v, f, 2000)
    assert 100 < len(f2) <= 2000
    assert f2.max() < len(v2)
    r = np.linalg.norm(v2, axis=1)
    # vertex clustering keeps the shape: every new vertex stays near the sphere
    assert np.all(np.abs(r - 0.2) < 0.02), (r.min(), r.max())
    assert decimate(v, f, len(f))[1] is f or len(decimate(v, f, len(f))[1]) == len(f)
    with pytest.raises(MeshError):
        decimate(v, f, 0)


def test_m_colours_go_red_to_green():
    np.testing.assert_allclose(m_to_rgb(0.0), M_RED)
    np.testing.assert_allclose(m_to_rgb(1.0), M_GREEN)
    np.testing.assert_allclose(m_to_rgb(-3.0), M_RED)
    g = m_to_rgb(np.linspace(0, 1, 11))[:, 1]
    assert np.all(np.diff(g[:6]) > 0)  # green rises as m rises to 0.5
    r = m_to_rgb(np.linspace(0, 1, 11))[:, 0]
    assert np.all(np.diff(r[5:]) < 0)  # red falls above 0.5
    assert np.all(np.isfinite(m_to_rgb(np.array([np.nan]))))
    assert rgb_to_hex((1.0, 0.0, 0.0)) == 0xFF0000
    assert rgb_to_hex((0.0, 1.0, 0.5)) == 0x00FF80


def test_bad_scene_inputs(panda_urdf, panda_run):
    with pytest.raises(ConfigError, match="arrow_max_len_m"):
        SceneLayout(panda_urdf.model, panda_urdf.visual, arrow_max_len_m=0.0)
    lay = SceneLayout(
        panda_urdf.model, panda_urdf.visual, panda_run.sources, panda_run.control_points,
        panda_run.arms,
    )
    with pytest.raises(ConfigError, match="q"):
        lay.transforms(np.zeros(3))
    with pytest.raises(ConfigError, match="source_T"):
        lay.transforms(pin.neutral(panda_urdf.model), np.eye(4)[None])
    with pytest.raises(ConfigError, match="cp_pos"):
        lay.transforms(pin.neutral(panda_urdf.model), panda_run.source_T[0], np.zeros((2, 3)))


def test_frame_slot_round_trip_and_torn_reads():
    from kssf_qp.viz.frame_slot import SEQ, FrameSlot, SlotShape

    rng = np.random.default_rng(8)
    slot = FrameSlot.create(SlotShape(nq=7, S=2, P=3, A=1))
    try:
        assert slot.read() is None and slot.seq() == 0
        q, T, cp, dp, m = (
            rng.normal(size=7),
            rng.normal(size=(2, 4, 4)),
            rng.normal(size=(3, 3)),
            rng.normal(size=(3, 3)),
            rng.uniform(size=1),
        )
        assert slot.write(q, T, cp, dp, m) == 1
        f = slot.read()
        assert f.seq == 1
        for got, want in ((f.q, q), (f.source_T, T), (f.cp_pos, cp), (f.dp0, dp), (f.m, m)):
            np.testing.assert_array_equal(got, want)
        # the reader in another process sees the same bytes
        other = FrameSlot(slot.path, slot.shape)
        np.testing.assert_array_equal(other.read().source_T, T)
        assert slot.write(2 * q) == 2
        f = other.read()
        np.testing.assert_array_equal(f.q, 2 * q)
        assert f.source_T is None and f.m is None
        slot.set(SEQ, slot.get(SEQ) + 1)  # a writer stopped half-way: no torn frame read
        assert other.read(retries=5) is None
    finally:
        slot.unlink()
    assert not slot.path.exists()


def test_legend_says_what_each_colour_and_arrow_means(tmp_path, panda_urdf, panda_run):
    """The recording's legend: the m colours, the arrows' scale (the run's largest |dp0| at
    the full length) and each kind of source present; written into the HTML."""
    from kssf_qp.viz.recording import write_recording

    lay = SceneLayout(panda_urdf.model, panda_urdf.visual, panda_run.sources,
                      panda_run.control_points, panda_run.arms, arrow_ref=0.5)
    texts = [t for _, t in lay.legend()]
    assert any("red as the task is relaxed" in t for t in texts)
    assert any("coloured by m (red 0, green 1)" in t for t in texts)
    assert any("0.3 m long at |dp0| = 0.5 m" in t for t in texts)
    assert "obstacle" in texts and "human (boxes)" in texts
    lay_free = SceneLayout(panda_urdf.model, panda_urdf.visual, (), (), panda_run.arms,
                           tint_robot=False)
    assert [t for _, t in lay_free.legend()] == [
        "large sphere: end effector, coloured by m (red 0, green 1)",
        "grid and axes at the origin: the world frame (x red, y green, z blue)"]
    html = tmp_path / "r.html"
    write_recording(html, panda_urdf.model, panda_urdf.visual, panda_run, fps=2)
    page = html.read_text()
    assert '<div id="kssf-legend">' in page and "evasive displacement dp0" in page
    largest = np.linalg.norm(panda_run.dp0, axis=-1).max()
    assert f"|dp0| = {largest:.3g} m, the run's largest" in page
