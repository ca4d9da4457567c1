"""The offline HTML recording in a real browser (Debian chromium through Playwright).

Opens from file:// with no network request, the viewer starts, every robot mesh is
loaded with all its vertices, and at a seek time a link's world pose read from the
three.js scene equals Pinocchio's at that time; sources and m colours follow the run.
"""

from __future__ import annotations

import re
from urllib.parse import urlparse

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.viz.colors import m_to_rgb
from kssf_qp.viz.recording import frame_samples, write_recording

from .browser_helpers import node_matrix, require_playwright
from .run_fixture import make_run

ALLOWED_SCHEMES = {"file", "data", "blob"}
FPS = 25.0


@pytest.fixture(scope="module")
def baxter_recording(tmp_path_factory, baxter_urdf, baxter_run):
    path = tmp_path_factory.mktemp("rec") / "baxter.html"
    info = write_recording(path, baxter_urdf.model, baxter_urdf.visual, baxter_run, fps=FPS)
    return info


@pytest.fixture(scope="module")
def page_on_recording(baxter_recording):
    sync_playwright = require_playwright()
    from kssf_qp.viz.browser import launch_chromium

    requests, errors = [], []
    with sync_playwright() as p:
        browser = launch_chromium(p)
        page = browser.new_page(viewport={"width": 800, "height": 600})
        page.on("request", lambda r: requests.append(r.url))
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(baxter_recording.path.resolve().as_uri())
        page.wait_for_function(
            "() => window.kssfPlayer && (kssfPlayer.ready || kssfPlayer.error)", timeout=120_000
        )
        yield page, requests, errors
        browser.close()


def _geometry_pose(robot, q: np.ndarray, geom_name: str) -> np.ndarray:
    """World pose of a visual geometry: its parent joint placement times its placement."""
    model, data = robot.model, robot.model.createData()
    go = robot.visual.geometryObjects[robot.visual.getGeometryId(geom_name)]
    pin.framesForwardKinematics(model, data, q)
    return (data.oMi[go.parentJoint] * go.placement).homogeneous


def test_recording_opens_offline_and_viewer_starts(page_on_recording):
    page, requests, errors = page_on_recording
    assert page.evaluate("() => kssfPlayer.error") is None
    assert page.evaluate("() => kssfPlayer.ready") is True
    assert errors == [], errors
    bad = [u for u in requests if urlparse(u).scheme not in ALLOWED_SCHEMES]
    assert bad == [], f"network requests from an offline recording: {bad[:5]}"
    assert any(u.startswith("file:") for u in requests)
    # the WebGL canvas exists and has a size
    w, h, gl = page.evaluate(
        "() => [viewer.renderer.domElement.width, viewer.renderer.domElement.height,"
        " !!viewer.renderer.getContext()]"
    )
    assert w > 0 and h > 0 and gl


def test_every_robot_mesh_is_loaded(page_on_recording, baxter_recording):
    page, _, _ = page_on_recording
    info = baxter_recording
    got = page.evaluate(
        """(paths) => paths.map(p => {
             const n = viewer.scene_tree.find(p.split('/').filter(x => x).concat(['<object>']));
             const o = n.object;
             return [o.type, o.geometry ? o.geometry.attributes.position.count : -1,
                     o.geometry && o.geometry.index ? o.geometry.index.count : -1];
           })""",
        ["meshcat/" + p for p in info.robot_paths],
    )
    assert len(got) == len(info.robot_paths) > 30  # Baxter has 38 visual geometries
    for path, n_vert, (typ, count, _) in zip(
        info.robot_paths, info.robot_vertex_counts, got, strict=True
    ):
        assert typ == "Mesh", (path, typ)
        assert count == n_vert, (path, count, n_vert)


@pytest.mark.parametrize("t_seek", [2.0, 1.234, 0.0, 2.999])
def test_link_pose_at_seek_time_matches_pinocchio(page_on_recording, baxter_urdf, baxter_run,
                                                  t_seek):
    page, _, _ = page_on_recording
    run = baxter_run
    shown_t = page.evaluate("t => kssfPlayer.seek(t)", t_seek)
    assert abs(shown_t - t_seek) <= 0.5 / FPS + 1e-9, (t_seek, shown_t)
    i = int(np.argmin(np.abs(run.t - shown_t)))
    assert abs(run.t[i] - shown_t) < 1e-9
    for geom in ("right_lower_forearm_0", "left_wrist_0", "head_0"):
        expected = _geometry_pose(baxter_urdf, run.q[i], geom)
        got = node_matrix(page, f"meshcat/kssf/robot/{geom}")
        np.testing.assert_allclose(
            got, expected, atol=2e-5, err_msg=f"{geom} at t={shown_t} (seek {t_seek})"
        )
    # sources are where the run says, and the m colour of a control point is its arm's m
    got = node_matrix(page, "meshcat/kssf/sources/forearm")
    np.testing.assert_allclose(got, run.source_T[i, 1], atol=2e-5)
    rgb = page.evaluate(
        """() => { const o = viewer.scene_tree.find(
              ['meshcat','kssf','cp','cp_right_lower_forearm','<object>']).object;
              return [o.material.color.r, o.material.color.g, o.material.color.b]; }"""
    )
    np.testing.assert_allclose(rgb, m_to_rgb(run.m[i, 1]), atol=2e-3)
    # the right arm's links shift from their own colour toward red as m drops
    visual = baxter_urdf.visual
    go = visual.geometryObjects[visual.getGeometryId("right_lower_forearm_0")]
    base = np.asarray(go.meshColor[:3])
    want = base + 0.7 * (1.0 - run.m[i, 1]) * (m_to_rgb(0.0) - base)
    rgb = page.evaluate(
        """() => viewer.scene_tree.find(['meshcat','kssf','robot','right_lower_forearm_0',
              '<object>']).object.material.color.toArray()"""
    )
    np.testing.assert_allclose(rgb, want, atol=2e-3, err_msg=f"m = {run.m[i, 1]}")


def test_seek_lands_on_frames_of_the_run(baxter_recording, baxter_run):
    idx = baxter_recording.sample_idx
    want = baxter_run.t[0] + np.arange(len(idx)) / FPS
    assert np.all(np.abs(baxter_run.t[idx] - want) <= 0.5 * 0.004 + 1e-12)
    np.testing.assert_array_equal(frame_samples(np.array([0.0, 0.1, 0.2]), 10.0), [0, 1, 2])
    np.testing.assert_array_equal(frame_samples(np.array([0.0, 0.03, 0.06, 0.09]), 20.0), [0, 2])


def test_ten_second_baxter_recording_is_under_50_mb(tmp_path, baxter_urdf):
    run = make_run(baxter_urdf, duration_s=10.0, seed=3)
    info = write_recording(tmp_path / "b10.html", baxter_urdf.model, baxter_urdf.visual, run,
                           fps=FPS)
    assert info.n_frames == 251
    assert info.size_bytes < 50e6, info.size_bytes
    text = info.path.read_text()
    # self-contained: the viewer script is inlined, nothing is fetched from a URL
    assert "MeshCat.Viewer" in text
    assert re.search(r"<(script|link|img)[^>]*(src|href)\s*=", text) is None


def test_bad_inputs_are_rejected(tmp_path, baxter_urdf, panda_urdf, baxter_run):
    with pytest.raises(ConfigError, match="fps"):
        write_recording(tmp_path / "x.html", baxter_urdf.model, baxter_urdf.visual, baxter_run,
                        fps=0)
    with pytest.raises(ConfigError, match="nq"):
        write_recording(tmp_path / "x.html", panda_urdf.model, panda_urdf.visual, baxter_run)


def test_the_status_line_names_what_the_safety_layer_did(tmp_path, baxter_urdf, baxter_run,
                                                         page_on_recording):
    """On the frames of a protective stop, an escape motion or softened rows the status line
    says so (and on the others it shows t and m only)."""
    from kssf_qp.sim.run_file import RunData

    arrays = {k: np.array(v) for k, v in baxter_run.arrays.items()}
    t = arrays["t"]
    arrays["escape"] = (t >= 1.0) & (t < 1.4)
    arrays["slack"] = np.where((t >= 1.2) & (t < 1.6), 0.25, 0.0)
    arrays["stopped"] = (t >= 2.5) & (t < 2.7)
    run = RunData.from_arrays(arrays, dict(baxter_run.meta))
    info = write_recording(tmp_path / "flags.html", baxter_urdf.model, baxter_urdf.visual, run,
                           fps=FPS)
    # a second page in the module's browser (one Playwright session per process)
    page = page_on_recording[0].context.browser.new_page(viewport={"width": 800, "height": 600})
    try:
        page.goto(info.path.resolve().as_uri())
        page.wait_for_function(
            "() => window.kssfPlayer && (kssfPlayer.ready || kssfPlayer.error)", timeout=120_000
        )
        assert page.evaluate("() => kssfPlayer.error") is None

        widths = []

        def status(ts: float) -> str:
            page.evaluate("t => kssfPlayer.seek(t)", ts)
            widths.append(page.evaluate(
                "() => document.getElementById('kssf-slider').getBoundingClientRect().width"))
            return page.inner_text("#kssf-m")

        quiet, esc, both, stop = status(0.5), status(1.1), status(1.3), status(2.6)
        legend = page.inner_text("#kssf-legend")
    finally:
        page.close()
    assert max(widths) - min(widths) < 0.5 and min(widths) > 100  # the slider does not jump
    assert "bottom line" in legend and "escape motion" in legend
    assert "m = " in quiet and not any(w in quiet for w in ("stop", "escape", "softened"))
    assert "escape motion" in esc and "softened" not in esc
    assert "escape motion" in both and "rows softened by 0.250 m/s" in both
    assert "protective stop" in stop and "escape" not in stop
