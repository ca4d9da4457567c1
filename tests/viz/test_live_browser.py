"""The live meshcat view in a real browser: it follows streamed configurations, drops
stale frames instead of blocking, and close() really stops the server process."""

from __future__ import annotations

import os
import socket
import time
from urllib.parse import urlparse

import numpy as np
import pinocchio as pin
import pytest

from kssf_qp.errors import ConfigError
from kssf_qp.viz.colors import m_to_rgb
from kssf_qp.viz.frame_slot import SHOWN
from kssf_qp.viz.live import LiveViewer

from .browser_helpers import node_matrix, require_playwright

SOURCES = [
    {"name": "box", "kind": "obstacle", "geometry": {"type": "box", "size": [0.1, 0.2, 0.3]}}
]
CPS = [{"name": "cp_hand", "arm": "arm"}]
ARMS = [{"name": "arm", "ee_frame": "panda_hand", "joint_idx": list(range(7))}]


def _oMg(robot, q, name):
    data = robot.model.createData()
    go = robot.visual.geometryObjects[robot.visual.getGeometryId(name)]
    pin.framesForwardKinematics(robot.model, data, q)
    return (data.oMi[go.parentJoint] * go.placement).homogeneous


def _port_open(url: str) -> bool:
    u = urlparse(url)
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex((u.hostname, u.port)) == 0


def _wait_for(page, js: str, timeout_ms: int = 30_000):
    page.wait_for_function(js, timeout=timeout_ms)


def test_live_view_follows_streamed_configuration(panda_urdf):
    sync_playwright = require_playwright()
    from kssf_qp.viz.browser import launch_chromium

    rng = np.random.default_rng(5)
    lo, hi = panda_urdf.model.lowerPositionLimit, panda_urdf.model.upperPositionLimit
    viewer = LiveViewer(panda_urdf.model, panda_urdf.visual, SOURCES, CPS, ARMS, fps=50)
    try:
        assert viewer.wait_ready(60), viewer.error
        with sync_playwright() as p:
            browser = launch_chromium(p)
            page = browser.new_page(viewport={"width": 640, "height": 480})
            page.goto(viewer.web_url)
            _wait_for(
                page,
                "() => window.viewer && viewer.scene_tree.find(['meshcat','kssf','robot',"
                "'panda_link7_0','<object>']).object.isMesh",
            )
            for trial in range(3):
                q = lo + (hi - lo) * rng.uniform(0.2, 0.8, panda_urdf.model.nq)
                T_box = np.eye(4)
                T_box[:3, 3] = rng.uniform(-0.5, 0.5, 3)
                m = np.array([rng.uniform(0.0, 1.0)])
                viewer.update(
                    q, T_box[None], np.array([[0.3, 0.1, 0.5]]), np.array([[1.0, 0, 0]]), m
                )
                assert viewer.wait_shown(10), viewer.error
                want = _oMg(panda_urdf, q, "panda_link7_0")
                js = (
                    "(w) => { const n = viewer.scene_tree.find(['meshcat','kssf','robot',"
                    "'panda_link7_0']).object; const p = n.position;"
                    " return Math.abs(p.x - w[0]) < 1e-6 && Math.abs(p.y - w[1]) < 1e-6"
                    " && Math.abs(p.z - w[2]) < 1e-6; }"
                )
                page.wait_for_function(js, arg=list(want[:3, 3]), timeout=10_000)
                got = node_matrix(page, "meshcat/kssf/robot/panda_link7_0")
                np.testing.assert_allclose(got, want, atol=1e-6, err_msg=f"trial {trial}, q={q}")
                got_box = node_matrix(page, "meshcat/kssf/sources/box")
                np.testing.assert_allclose(got_box, T_box, atol=1e-6)
                rgb = page.evaluate(
                    "() => { const o = viewer.scene_tree.find(['meshcat','kssf','cp','cp_hand',"
                    "'<object>']).object; return [o.material.color.r, o.material.color.g,"
                    " o.material.color.b]; }"
                )
                # colour is quantised to steps of 0.05 in m
                m_q = round(float(m[0]) * 20) / 20
                np.testing.assert_allclose(rgb, m_to_rgb(m_q), atol=3e-3, err_msg=f"m={m}")
            browser.close()
    finally:
        viewer.close()
    assert not viewer.server.running
    assert not viewer.running


def test_update_drops_stale_frames_and_shows_the_newest(panda_urdf):
    viewer = LiveViewer(panda_urdf.model, panda_urdf.visual, fps=5)
    try:
        assert viewer.wait_ready(60), viewer.error
        q_last = None
        for k in range(200):  # a burst far faster than 5 fps: stale frames are dropped
            q_last = pin.neutral(panda_urdf.model) + 0.001 * k
            viewer.update(q_last)
        assert viewer.wait_shown(10), viewer.error
        assert viewer.slot.get(SHOWN) == 200  # the newest frame is the one shown
        assert 1 <= viewer.frames_sent <= 10, viewer.frames_sent
        assert viewer.frames_dropped == 200 - viewer.frames_sent
        shown = viewer.slot.read()
        np.testing.assert_array_equal(shown.q, q_last)
        with pytest.raises(ConfigError, match="q"):
            viewer.update(np.full(panda_urdf.model.nq, np.nan))
        with pytest.raises(ConfigError, match="q"):
            viewer.update(np.zeros(3))
        with pytest.raises(ConfigError, match="source_T"):
            viewer.update(q_last, np.eye(4))
    finally:
        viewer.close()


def test_update_never_waits_on_a_dead_server(panda_urdf):
    viewer = LiveViewer(panda_urdf.model, panda_urdf.visual, fps=100)
    try:
        assert viewer.wait_ready(60), viewer.error
        viewer.server.close()  # the server is gone: sends fail, the sender reports it
        q = pin.neutral(panda_urdf.model)
        for _ in range(2000):  # would hang here if update() waited for the viewer
            viewer.update(q)
        deadline = time.monotonic() + 20
        while viewer.error is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert viewer.error is not None and "did not answer" in viewer.error, viewer.error
        viewer.update(q)  # still returns
    finally:
        viewer.close()


def test_close_stops_the_server_process(panda_urdf):
    viewer = LiveViewer(panda_urdf.model, panda_urdf.visual)
    pid, url, sender_pid = viewer.server.pid, viewer.web_url, viewer._proc.pid
    assert viewer.wait_ready(60), viewer.error
    assert viewer.server.running and viewer.running and _port_open(url)
    slot_file = viewer.slot.path
    viewer.close()
    assert not viewer.server.running and not viewer.running
    assert not slot_file.exists()
    with pytest.raises(ProcessLookupError):
        os.kill(sender_pid, 0)
    assert not viewer.running
    deadline = time.monotonic() + 5
    while _port_open(url) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _port_open(url)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    viewer.close()  # idempotent
