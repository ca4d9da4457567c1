"""What a viewer user sees, measured in a real browser (Debian chromium via Playwright):
the camera frames every robot vertex, every source and (in a recording) every evasion
arrow at every frame, the floor grid lies
under the robot, a recording opens at ``#t=SECONDS``, and the live view's server binds
127.0.0.1 only (the printed URL is the bound address)."""

from __future__ import annotations

from urllib.parse import urlparse

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.viz.live import LiveViewer
from kssf_qp.viz.recording import write_recording

from .browser_helpers import node_matrix, require_playwright

VIEWPORT = {"width": 800, "height": 600}

#: JS: NDC extent of every vertex of the node groups given (robot, sources, arrows; after
#: the current frame is drawn), the robot's lowest z in the /meshcat frame, and the
#: floor's z range there.
VIEW_JS = """(groups) => {
  viewer.render();
  viewer.scene.updateMatrixWorld(true);
  const cam = viewer.camera;
  cam.updateMatrixWorld(true);
  const root = viewer.scene_tree.find(["meshcat"]).object;
  const inv = root.matrixWorld.clone().invert();
  const kssf = viewer.scene_tree.find(["meshcat", "kssf"]);
  const out = {ndcMin: [1e9, 1e9], ndcMax: [-1e9, -1e9], behind: 0, n: 0,
               robotZMin: 1e9, floorZ: [1e9, -1e9], gridVisible: null};
  const v = new viewer.camera.position.constructor();
  function visit(obj, isRobot) {
    if (!obj.geometry || !obj.geometry.attributes || !obj.geometry.attributes.position) return;
    const pos = obj.geometry.attributes.position;
    for (let i = 0; i < pos.count; i++) {
      v.fromBufferAttribute(pos, i).applyMatrix4(obj.matrixWorld);
      const local = v.clone().applyMatrix4(inv);
      if (isRobot) out.robotZMin = Math.min(out.robotZMin, local.z);
      v.project(cam);
      if (v.z > 1 || v.z < -1) out.behind++;
      out.ndcMin[0] = Math.min(out.ndcMin[0], v.x); out.ndcMin[1] = Math.min(out.ndcMin[1], v.y);
      out.ndcMax[0] = Math.max(out.ndcMax[0], v.x); out.ndcMax[1] = Math.max(out.ndcMax[1], v.y);
      out.n++;
    }
  }
  for (const group of groups) {
    const g = kssf.children[group];
    if (!g) continue;
    for (const name of Object.keys(g.children)) {
      const node = g.children[name].children["<object>"];
      if (node && node.object) visit(node.object, group === "robot");
    }
  }
  const floor = kssf.children["floor"].children["<object>"].object;
  const fp = floor.geometry.attributes.position;
  for (let i = 0; i < fp.count; i++) {
    const z = v.fromBufferAttribute(fp, i).applyMatrix4(floor.matrixWorld).applyMatrix4(inv).z;
    out.floorZ[0] = Math.min(out.floorZ[0], z); out.floorZ[1] = Math.max(out.floorZ[1], z);
  }
  out.gridVisible = viewer.scene_tree.find(["Grid"]).object.visible;
  return out;
}"""


def _assert_framed(view: dict, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Every vertex inside the view; returns the NDC extent (lo (2,), hi (2,))."""
    lo, hi = np.array(view["ndcMin"]), np.array(view["ndcMax"])
    assert view["n"] > 1000, view
    assert view["behind"] == 0, (what, view)
    assert np.all(lo >= -1.0) and np.all(hi <= 1.0), (what, lo, hi)
    return lo, hi


def _assert_not_a_speck(lo: np.ndarray, hi: np.ndarray, what: str) -> None:
    """The framed content fills most of one screen dimension (NDC spans 2)."""
    assert np.max(hi - lo) > 1.2, (what, lo, hi)


def _assert_floor_below(view: dict, what: str) -> None:
    z0, z1 = view["floorZ"]
    assert z1 - z0 < 1e-6, (what, view["floorZ"])  # a horizontal plane
    assert z0 <= view["robotZMin"] + 1e-6, (what, z0, view["robotZMin"])
    assert view["gridVisible"] is False  # meshcat's own grid is hidden


@pytest.fixture(scope="module")
def browser():
    sync_playwright = require_playwright()
    from kssf_qp.viz.browser import launch_chromium

    with sync_playwright() as p:
        b = launch_chromium(p)
        yield b
        b.close()


def _open(browser, url: str):
    page = browser.new_page(viewport=VIEWPORT)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url, timeout=120_000)
    page.wait_for_function(
        "() => window.kssfPlayer && (kssfPlayer.ready || kssfPlayer.error)", timeout=120_000
    )
    assert page.evaluate("() => kssfPlayer.error") is None and errors == [], errors
    return page


@pytest.mark.parametrize("robot_name", ["panda", "baxter"])
def test_recording_frames_robot_and_sources_at_every_time(
    request, tmp_path, browser, robot_name
):
    robot = request.getfixturevalue(f"{robot_name}_urdf")
    run = request.getfixturevalue(f"{robot_name}_run")
    html = tmp_path / f"{robot_name}.html"
    write_recording(html, robot.model, robot.visual, run, fps=4)
    page = _open(browser, html.resolve().as_uri())
    lo_all, hi_all = np.full(2, np.inf), np.full(2, -np.inf)
    try:
        for t in np.linspace(0.0, float(run.t[-1]), 5):
            page.evaluate("t => kssfPlayer.seek(t)", float(t))
            # the dp0 arrows too: a recording frames their tips (evasion arrows used to run
            # off the view)
            _assert_framed(page.evaluate(VIEW_JS, ["robot", "sources", "arrows"]),
                           f"{robot_name} t={t:.2f} with arrows")
            view = page.evaluate(VIEW_JS, ["robot", "sources"])
            lo, hi = _assert_framed(view, f"{robot_name} t={t:.2f}")
            lo_all, hi_all = np.minimum(lo_all, lo), np.maximum(hi_all, hi)
            _assert_floor_below(view, f"{robot_name} t={t:.2f}")
        _assert_not_a_speck(lo_all, hi_all, robot_name)
    finally:
        page.close()


def test_recording_frames_long_evasion_arrows(tmp_path, browser, panda_urdf, panda_run):
    """Arrows drawn 1.5 m long at the run's largest |dp0| reach far outside the robot and
    the sources (they used to run off the view; on the old framing this fails at t = 1 s
    for Panda, as it did for Baxter): the framing holds their tips too."""
    html = tmp_path / "panda_arrows.html"
    write_recording(html, panda_urdf.model, panda_urdf.visual, panda_run, fps=4,
                    arrow_max_len_m=1.5)
    page = _open(browser, html.resolve().as_uri())
    try:
        for t in np.linspace(0.0, float(panda_run.t[-1]), 9):
            page.evaluate("t => kssfPlayer.seek(t)", float(t))
            _assert_framed(page.evaluate(VIEW_JS, ["robot", "sources", "arrows"]),
                           f"panda t={t:.2f}")
    finally:
        page.close()


def test_recording_opens_at_the_time_in_its_address(tmp_path, browser, panda_urdf, panda_run):
    html = tmp_path / "panda.html"
    info = write_recording(html, panda_urdf.model, panda_urdf.visual, panda_run, fps=10)
    times = panda_run.t[info.sample_idx]
    page = _open(browser, html.resolve().as_uri() + "#t=1.23")
    try:
        k = int(np.argmin(np.abs(times - 1.23)))
        assert page.evaluate("() => kssfPlayer.current") == k
        assert page.evaluate("() => kssfPlayer.startTime") == pytest.approx(1.23)
        # the scene is the run's state at that sample, not at t = 0
        q = panda_run.q[info.sample_idx[k]]
        data = panda_urdf.model.createData()
        go = panda_urdf.visual.geometryObjects[panda_urdf.visual.getGeometryId("panda_link7_0")]
        pin.framesForwardKinematics(panda_urdf.model, data, q)
        want = (data.oMi[go.parentJoint] * go.placement).homogeneous
        got = node_matrix(page, "meshcat/kssf/robot/panda_link7_0")
        np.testing.assert_allclose(got, want, atol=1e-5)
        # a later change of the fragment seeks; moving the slider writes the time back
        page.evaluate("() => { window.location.hash = '#t=0.5'; }")
        k2 = int(np.argmin(np.abs(times - 0.5)))
        page.wait_for_function(f"() => kssfPlayer.current === {k2}", timeout=10_000)
        page.evaluate(
            "() => { const s = document.getElementById('kssf-slider'); s.value = '3';"
            " s.dispatchEvent(new Event('input')); }"
        )
        assert page.evaluate("() => window.location.hash") == f"#t={times[3]:.3f}"
    finally:
        page.close()


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp) of the sockets listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.rsplit(":", 1)
            if state == "0A" and int(p, 16) == port:  # 0A: LISTEN
                out.append(addr)
    return out


def test_live_view_binds_loopback_and_frames_the_robot(browser, panda_urdf):
    T_box = np.eye(4)
    T_box[:3, 3] = (0.9, -0.6, 0.2)  # a source off to the side must be in view too
    sources = [{"name": "box", "kind": "obstacle",
                "geometry": {"type": "box", "size": [0.2, 0.2, 0.4]}}]
    viewer = LiveViewer(panda_urdf.model, panda_urdf.visual, sources, source_T0=T_box[None])
    try:
        assert viewer.wait_ready(60), viewer.error
        url = urlparse(viewer.web_url)
        assert url.hostname == "127.0.0.1"
        assert _listening(url.port) == ["0100007F"]  # 127.0.0.1 only, not 0.0.0.0
        zmq = urlparse(viewer.zmq_url)
        assert zmq.hostname == "127.0.0.1" and _listening(zmq.port) == ["0100007F"]
        page = browser.new_page(viewport=VIEWPORT)
        try:
            page.goto(viewer.web_url, timeout=120_000)
            page.wait_for_function(
                "() => window.viewer && viewer.scene_tree.find(['meshcat','kssf','floor',"
                "'<object>']).object.type === 'LineSegments'", timeout=60_000)
            viewer.update(pin.neutral(panda_urdf.model), T_box[None])
            assert viewer.wait_shown(10), viewer.error
            page.wait_for_timeout(500)
            view = page.evaluate(VIEW_JS, ["robot", "sources"])
            _assert_not_a_speck(*_assert_framed(view, "live panda"), "live panda")
            _assert_floor_below(view, "live panda")
        finally:
            page.close()
    finally:
        viewer.close()
