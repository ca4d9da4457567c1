"""Link meshes baked into link frames, their fields, and the on-disk field cache."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.robot import RobotModel
from kssf_qp.robot.link_fields import LinkFieldCache, default_cache_dir
from kssf_qp.robot.link_meshes import geometry_mesh

from .conftest import PANDA_YAML


def _world_geometry_vertices(robot, names, q):
    """Vertices of the named visual geometries, placed in the world by pin's GeometryData."""
    model, gm = robot.pin_model, robot.visual_model
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(model, model.createData(), gm, gd, q)
    out = []
    for nm in names:
        gid = gm.getGeometryId(nm)
        V, _ = geometry_mesh(gm.geometryObjects[gid].geometry)
        M = gd.oMg[gid]
        out.append(V @ M.rotation.T + M.translation)
    return np.concatenate(out)


def test_link_meshes_map_to_the_placed_geometry(robot):
    """T_wl applied to the link-frame mesh = the geometry as Pinocchio places it at q."""
    q = robot.random_q(np.random.default_rng(21))
    kin = robot.kinematics(q)
    for i, (src, mesh) in enumerate(zip(robot.link_sources, robot.link_meshes, strict=True)):
        T = kin.link_poses[i]
        V_w = mesh.vertices @ T[:3, :3].T + T[:3, 3]
        expected = _world_geometry_vertices(robot, src.geometry_names, q)
        np.testing.assert_allclose(V_w, expected, atol=1e-9, err_msg=f"{src.name} q={q}")


def test_field_lives_in_the_link_frame(tmp_path):
    """The field's m1 (triangle weighting: mean of triangle centroids), mapped by T_wl, is the
    mean triangle centroid of the world-placed geometry computed here directly."""
    robot = RobotModel.from_yaml(PANDA_YAML, cache=LinkFieldCache(tmp_path))
    q = robot.random_q(np.random.default_rng(22))
    kin = robot.kinematics(q)
    model, gm = robot.pin_model, robot.visual_model
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(model, model.createData(), gm, gd, q)
    for i, src in enumerate(robot.link_sources):
        cents = []
        for nm in src.geometry_names:
            gid = gm.getGeometryId(nm)
            V, F = geometry_mesh(gm.geometryObjects[gid].geometry)
            M = gd.oMg[gid]
            Vw = V @ M.rotation.T + M.translation
            tri = Vw[F]
            e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
            area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
            cents.append(tri.mean(axis=1)[area > 1e-14])  # the field drops degenerate triangles
        c = np.concatenate(cents)
        assert src.field.n_triangles == len(c), src.name
        T = kin.link_poses[i]
        np.testing.assert_allclose(
            T[:3, :3] @ src.field.m1 + T[:3, 3], c.mean(axis=0), atol=1e-9, err_msg=src.name
        )
        assert src.field.gamma == robot.config.gamma


def test_second_start_loads_from_the_cache(tmp_path):
    c1 = LinkFieldCache(tmp_path)
    r1 = RobotModel.from_yaml(PANDA_YAML, cache=c1)
    files = sorted((tmp_path / "link_fields").glob("*.npz"))
    assert c1.builds == len(files) == 7 and c1.hits == 0
    mtimes = {f: f.stat().st_mtime_ns for f in files}

    c2 = LinkFieldCache(tmp_path)
    r2 = RobotModel.from_yaml(PANDA_YAML, cache=c2)
    assert c2.builds == 0 and c2.hits == 7
    assert {f: f.stat().st_mtime_ns for f in files} == mtimes  # nothing rewritten
    for a, b in zip(r1.link_sources, r2.link_sources, strict=True):
        np.testing.assert_array_equal(a.field.m1, b.field.m1)
        np.testing.assert_array_equal(a.field.M2, b.field.M2)
        np.testing.assert_array_equal(a.field.m3, b.field.m3)
        assert a.field.gamma == b.field.gamma and a.field.weighting == b.field.weighting


def test_other_gamma_or_weighting_is_another_entry(tmp_path):
    RobotModel.from_yaml(PANDA_YAML, cache=LinkFieldCache(tmp_path))
    c = LinkFieldCache(tmp_path)
    r = RobotModel.from_yaml(
        PANDA_YAML, {"link_sources": {"gamma": 4.0, "weighting": "area"}}, cache=c
    )
    assert c.builds == 7 and c.hits == 0
    assert all(s.field.gamma == 4.0 and s.field.weighting == "area" for s in r.link_sources)


def test_corrupt_entry_is_rebuilt(tmp_path):
    RobotModel.from_yaml(PANDA_YAML, cache=LinkFieldCache(tmp_path))
    victim = sorted((tmp_path / "link_fields").glob("*.npz"))[0]
    victim.write_bytes(b"not a library")
    c = LinkFieldCache(tmp_path)
    r = RobotModel.from_yaml(PANDA_YAML, cache=c)
    assert c.builds == 1 and c.hits == 6
    assert all(np.all(np.isfinite(s.field.m1)) for s in r.link_sources)
    assert victim.stat().st_size > 100


def test_default_cache_dir_honours_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("KSSF_QP_CACHE", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("KSSF_QP_CACHE")
    assert default_cache_dir().parts[-2:] == (".cache", "kssf-qp")


@pytest.mark.parametrize("geometry", ["collision"])
def test_collision_geometry_sources(tmp_path, geometry):
    """Panda's collision STLs also give fields (one per link)."""
    r = RobotModel.from_yaml(
        PANDA_YAML, {"link_sources": {"geometry": geometry}}, cache=LinkFieldCache(tmp_path)
    )
    assert [s.name for s in r.link_sources] == [f"panda_link{i}" for i in range(1, 8)]
    assert all(s.field.n_triangles > 100 for s in r.link_sources)


def test_mesh_scale_is_baked_in(tmp_path, panda):
    """A URDF ``scale="2 2 2"`` on panda_link1's visual doubles the link-frame mesh."""
    text = panda.urdf_path.read_text()
    tag = 'meshes/visual/link1.dae" />'
    assert text.count(tag) == 1
    urdf = tmp_path / "panda_scaled.urdf"
    urdf.write_text(text.replace(tag, 'meshes/visual/link1.dae" scale="2 2 2"/>'))
    scaled = RobotModel.from_yaml(PANDA_YAML, {"urdf": str(urdf)}, build_fields=False)
    np.testing.assert_allclose(
        scaled.link_meshes[0].vertices, 2.0 * panda.link_meshes[0].vertices, atol=1e-12
    )
    np.testing.assert_array_equal(scaled.link_meshes[1].vertices, panda.link_meshes[1].vertices)
